"""Parameter covariance and identifiability for output-error estimates.

Output-error residuals of a flight are rarely white: model error, GPS wander and
the integrated IMU noise make them coloured, and the textbook covariance
``(J^T W J)^-1`` then understates the error several-fold. Flight-test practice
(Morelli & Klein, "Accuracy of aircraft dynamic model parameter estimates from
flight test data", J. Guidance, Control, and Dynamics 20(1), 1997; Klein &
Morelli, *Aircraft System Identification*, AIAA 2006, sec. 6.6 eq. 6.55) uses the
sandwich form with the residual autocorrelation instead:

    Cov = A^-1 [ sum_g sum_i sum_j S_gi R_g(i - j) S_gj^T ] A^-1,   A = J^T J

where ``S_gi`` is row ``i`` of output channel ``g``'s weighted sensitivities and
``R_g`` that channel's residual autocorrelation. The full double sum with the
sample autocorrelation nearly vanishes at a least-squares optimum (residuals are
orthogonal to the sensitivities) and a truncated one underestimates long
correlations, so each channel is first prewhitened with an AR(1) model and the
short remaining correlation handled with Bartlett-tapered lags (Newey & West,
Econometrica 55(3), 1987; Andrews & Monahan, Econometrica 60(4), 1992). Residual
variances get the degrees-of-freedom factor ``N_eff / (N_eff - n)`` on the
effective sample count. The white-noise version (``R_g(k) = 0`` for ``k != 0``)
is returned beside it so users can see the difference.

Residuals and Jacobian rows are assumed grouped in ``output_slices``: each slice
holds one output channel of one segment, in time order at a uniform rate. Rows in no
slice are prior pseudo-measurements (:class:`fprlog.model.joint.JointProblem`'s
``priors``): weighted by their known sigma, so of unit variance.

Residual autocorrelation cannot see two error sources of output-error flight path
reconstruction, because the fit absorbs what they do (section "Honest sigmas" of
docs/model.md shows both on simulated flights):

* process noise: the IMU's white noise drives the model, so it is integrated into
  random-walk attitude and velocity errors which gyro biases, accelerometer
  biases and initial states largely fit away (Maine & Iliff, NASA RP-1168, 1986,
  ch. 5 and 7: the reason for the filter-error method). Its covariance
  contribution is computed by Monte-Carlo replays: K copies of the IMU inputs
  with white noise of the data's own level, simulated at the estimate; each
  replay's residual change ``dr_k`` moves the estimate by the Gauss-Newton step
  ``-A^-1 J^T dr_k``, and the steps' sample covariance is the contribution;
* slow measurement errors: an EKF's attitude output and GPS positions carry
  first-order Gauss-Markov errors with time constants of tens of seconds to
  minutes, correlated across segments. Their covariance enters the sandwich
  directly, ``A^-1 J_g^T C_g J_g A^-1`` with ``C_g(i, j) = s_i s_j
  exp(-|t_i - t_j| / tau)`` over all rows of a channel (Brown & Hwang,
  *Introduction to Random Signals and Applied Kalman Filtering*, sec. 2.9).

With such an :class:`ErrorModel` the residuals only set the level of the
remaining white measurement noise, net of what the modelled errors are
expected to leave in them (so nothing is counted twice):
``s_w^2 = (||r_g||^2 - E||(I - H) e_g||^2) / (N_g - tr H_gg)`` per slice,
``H = J A^-1 J^T`` (the hat matrix), ``e`` the modelled errors.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.fft

from fprlog.jit import njit

__all__ = [
    "Covariance",
    "ErrorModel",
    "MarkovError",
    "Identifiability",
    "parameter_covariance",
    "identifiability",
    "bias_gain_pairs",
    "centred_correlation",
    "correlation_length",
    "ar1_coefficient",
    "exp_correlation_apply",
    "MarkovLevel",
    "markov_levels",
    "LocalSpace",
    "sensitivity_covariance",
]


@dataclass
class Covariance:
    """Parameter covariance of an estimate (units: the parameters' own, squared).

    Attributes
    ----------
    cov : ndarray (n, n)
        Reported covariance: coloured-residual corrected when requested, else white.
    cov_white : ndarray (n, n)
        Plain white-noise covariance ``A^-1 (sum_g s_g^2 J_g^T J_g) A^-1``.
    fisher : ndarray (n, n)
        Fisher information ``sum_g J_g^T J_g / s_g^2`` (white-noise model).
    sigma, sigma_white : ndarray (n,)
        Square roots of the diagonals.
    correlation : ndarray (n, n)
        Correlation matrix of ``cov``.
    lags : list of int
        Autocorrelation lags used per output slice (0 for the white version).
    residual_var : ndarray (n_slices,)
        Residual variance per slice.
    components : dict of str -> ndarray (n, n)
        With an :class:`ErrorModel`: the parts of ``cov`` (``process``, ``markov``,
        ``white``); empty otherwise.
    white_var : ndarray (n_slices,) or None
        With an :class:`ErrorModel`: the white measurement-noise variance left per
        slice (weighted-residual units, 1 = the residual's own weight).
    markov_levels : list of MarkovLevel
        With an :class:`ErrorModel`: the level of each slow error found in the
        residuals (:func:`markov_levels`).
    """

    cov: np.ndarray
    cov_white: np.ndarray
    fisher: np.ndarray
    sigma: np.ndarray
    sigma_white: np.ndarray
    correlation: np.ndarray
    lags: list[int]
    residual_var: np.ndarray
    components: dict[str, np.ndarray] = field(default_factory=dict)
    white_var: np.ndarray | None = None
    markov_levels: list["MarkovLevel"] = field(default_factory=list)


@dataclass
class MarkovError:
    """A first-order Gauss-Markov error shared by some residual rows (one channel).

    Its covariance is ``C(i, j) = sigma_i sigma_j exp(-|t_i - t_j| / tau)``.

    Attributes
    ----------
    rows : ndarray of int (k,)
        Indices of the residual rows (of the ``J`` and ``r`` passed on) it affects.
    time : ndarray (k,)
        Their measurement times (s).
    sigma : ndarray (k,)
        Stationary standard deviation of the error at each row, in weighted-residual
        units (the channel-unit sigma times the row's weight).
    tau : float
        Correlation time (s).
    name : str
        For reports.
    """

    rows: np.ndarray
    time: np.ndarray
    sigma: np.ndarray
    tau: float
    name: str = ""


@dataclass
class ErrorModel:
    """Errors the residuals cannot show, for :func:`parameter_covariance`.

    Attributes
    ----------
    process : ndarray (K, m) or None
        Weighted-residual change of each of K independent Monte-Carlo replays of
        the IMU noise, simulated at the estimate (rows as ``J`` and ``r``).
    markov : list of MarkovError
        Slow measurement errors.
    """

    process: np.ndarray | None = None
    markov: list[MarkovError] = field(default_factory=list)


@dataclass
class LocalSpace:
    """Columns eliminated from a Jacobian block by block: the segments' own parameters.

    A multi-segment problem's initial states belong to one segment each. Projecting
    them out of the common parameters' columns (the Schur complement) leaves the
    common parameters' covariance exact; what the hat matrix ``H = J A^-1 J^T`` of the
    whole system needs besides is ``H_L``, block diagonal with blocks ``Q_k Q_k^T``
    (``Q_k`` an orthonormal basis of block ``k``'s eliminated columns), so that
    ``H = H_L + J_p A_p^-1 J_p^T``.

    Attributes
    ----------
    rows : list of slice
        Row range of each block (disjoint, in time order).
    basis : list of ndarray (m_k, r_k)
        Orthonormal basis of each block's eliminated columns.
    extra_rank : int
        Further columns projected out of the whole Jacobian (common nuisance
        parameters); counted in the degrees of freedom only.
    """

    rows: list[slice]
    basis: list[np.ndarray]
    extra_rank: int = 0

    @property
    def rank(self) -> int:
        """Columns eliminated in all."""
        return int(sum(q.shape[1] for q in self.basis)) + int(self.extra_rank)

    def leverage(self, m: int) -> np.ndarray:
        """The diagonal of ``H_L`` (m,)."""
        out = np.zeros(m)
        for r, q in zip(self.rows, self.basis):
            out[r] = np.einsum("ij,ij->i", q, q)
        return out

    def residual(self, V: np.ndarray) -> np.ndarray:
        """``(I - H_L)`` applied to each row of ``V`` (p, m)."""
        out = np.array(V, float, copy=True)
        for r, q in zip(self.rows, self.basis):
            out[:, r] -= (out[:, r] @ q) @ q.T
        return out


def _full_residual(V: np.ndarray, J: np.ndarray, Ainv: np.ndarray,
                   local: LocalSpace | None) -> np.ndarray:
    """``(I - H) V^T`` row by row: the part of each row of ``V`` (p, m) a fit leaves."""
    out = V - (V @ J) @ Ainv @ J.T
    return local.residual(out) if local is not None else out


@dataclass
class Identifiability:
    """Which parameters a flight determines.

    Attributes
    ----------
    identifiable : ndarray of bool (n,)
        True where the parameter is determined by the data.
    relative_sigma : ndarray (n,)
        1-sigma (of the full covariance, all parameters free) divided by the
        parameter's scale (its instrument range by default).
    max_correlation : ndarray (n,)
        Largest absolute correlation with another parameter, bias / gain pairs
        centred (:func:`centred_correlation`).
    correlated_with : list of str
        Name of that other parameter.
    condition_number : float
        Condition number of the identifiable set's information ``J^T J`` with
        unit-length columns.
    reasons : dict of str -> str
        Why each non-identifiable parameter was rejected.
    """

    identifiable: np.ndarray
    relative_sigma: np.ndarray
    max_correlation: np.ndarray
    correlated_with: list[str]
    condition_number: float
    reasons: dict[str, str]


def _slices(m: int, output_slices: list[slice] | None) -> list[slice]:
    return list(output_slices) if output_slices else [slice(0, m)]


def _prior_information(J: np.ndarray, groups: list[slice]) -> np.ndarray:
    """``J_o^T J_o`` of the rows in no group (priors, unit variance by construction)."""
    other = np.ones(J.shape[0], bool)
    for g in groups:
        other[g] = False
    Jo = J[other]
    return Jo.T @ Jo


def _convolve_full(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Full linear convolution along axis 0 by real FFTs (``b`` 1-D, ``a`` 1-D or 2-D).

    The same numbers as ``scipy.signal.fftconvolve(a, b[:, None], mode="full", axes=0)``
    to rounding; ``scipy.fft`` alone, because importing ``scipy.signal`` costs a second.
    """
    n = a.shape[0] + b.shape[0] - 1
    nfft = scipy.fft.next_fast_len(n, real=True)
    fb = scipy.fft.rfft(b, nfft)
    fa = scipy.fft.rfft(a, nfft, axis=0)
    return scipy.fft.irfft(fa * (fb if a.ndim == 1 else fb[:, None]), nfft, axis=0)[:n]


def _ar1_anticausal(J: np.ndarray, phi: float) -> np.ndarray:
    """``G[t] = J[t] + phi G[t + 1]`` along axis 0 (``G[N-1] = J[N-1]``): the anti-causal
    AR(1) filter, as the FFT convolution with its impulse response ``phi^k``, cut where
    ``phi^k`` falls below 1e-17 (exact to rounding)."""
    n = J.shape[0]
    if phi <= 0.0:
        return J.copy()
    k = int(min(n, np.ceil(np.log(1e-17) / np.log(phi)) + 1))
    h = phi ** np.arange(k)
    return _convolve_full(J[::-1], h)[:n][::-1]


def correlation_length(v: np.ndarray, *, threshold: float = 0.05, max_frac: float = 0.25) -> int:
    """Lag (samples) at which the residual autocorrelation first falls below ``threshold``.

    Parameters
    ----------
    v : ndarray (N,)
        Residuals of one channel, in time order.
    threshold : float
        Normalised autocorrelation level taken as "uncorrelated".
    max_frac : float
        Upper bound as a fraction of ``N`` (long lags are estimated poorly).

    Returns
    -------
    int
        The truncation lag ``L >= 0``.
    """
    n = v.size
    if n < 4:
        return 0
    v = v - v.mean()
    acf = _convolve_full(v, v[::-1])[n - 1:]
    if acf[0] <= 0:
        return 0
    rho = acf / acf[0]
    below = np.flatnonzero(rho < threshold)
    lag = int(below[0]) if below.size else n
    return int(min(lag, max(1, int(max_frac * n))))


def ar1_coefficient(v: np.ndarray) -> float:
    """Lag-one autoregression coefficient of ``v``, with Kendall's small-sample bias correction.

    ``phi = sum v_t v_(t-1) / sum v_(t-1)^2 + (1 + 3 phi) / N`` (Kendall 1954), clipped to
    [0, 0.999]: negative values are rare for output-error residuals and would only
    shrink the sigmas.
    """
    n = v.size
    if n < 4:
        return 0.0
    den = float(v[:-1] @ v[:-1])
    phi = float(v[1:] @ v[:-1]) / den if den > 0 else 0.0
    phi += (1.0 + 3.0 * phi) / n
    return float(np.clip(phi, 0.0, 0.999))


def _hac_middle(Jg: np.ndarray, v: np.ndarray, lag: int | None,
                threshold: float) -> tuple[np.ndarray, float, int]:
    """``sum_i sum_j S_i R(i-j) S_j^T`` for one channel, AR(1)-prewhitened HAC.

    The residuals are modelled as ``v = A e`` with ``A = (I - phi L)^-1`` (an AR(1)
    filter, ``L`` the lag operator), so ``J^T Cov(v) J = G^T Cov(e) G`` with
    ``G = A^T J`` (the anti-causal AR(1) filter applied to the sensitivities); the
    remaining short correlation of ``e`` is handled by Bartlett-tapered lags
    (prewhitened HAC: Andrews & Monahan, Econometrica 60(4), 1992).

    Returns the matrix, the integrated autocorrelation time ``tau`` (samples;
    ``N / tau`` is the channel's effective number of samples) and the lag used.
    """
    n = v.size
    phi = ar1_coefficient(v)
    e = v.copy()
    e[1:] = v[1:] - phi * v[:-1]
    e[0] = v[0] * np.sqrt(max(1.0 - phi * phi, 1e-6))
    G = _ar1_anticausal(Jg, phi)
    L = correlation_length(e, threshold=threshold) if lag is None else int(min(lag, n - 1))
    r0 = float(e @ e) / n
    if L == 0 or r0 <= 0:
        mid, rho_sum = r0 * (G.T @ G), 1.0
    else:
        full = _convolve_full(e, e[::-1])[n - 1: n + L] / n
        h_half = full * (1.0 - np.arange(L + 1) / (L + 1.0))
        kernel = np.concatenate([h_half[:0:-1], h_half])
        mid = G.T @ _convolve_full(G, kernel)[L:L + n]   # the "same" part (kernel 2L + 1)
        rho_sum = max(float(kernel.sum()) / r0, 1.0)
    tau = rho_sum * (1.0 + phi) / (1.0 - phi)
    return 0.5 * (mid + mid.T), tau, L


def exp_correlation_apply(G: np.ndarray, time: np.ndarray, tau: float) -> np.ndarray:
    """``E @ G`` with ``E(i, j) = exp(-|t_i - t_j| / tau)``, for times in increasing order.

    The exponential kernel splits into a causal and an anti-causal first-order
    recursion, ``f_i = G_i + a_i f_(i-1)`` and ``b_i = G_i + a_(i+1) b_(i+1)`` with
    ``a_i = exp(-(t_i - t_(i-1)) / tau)``, so ``E G = f + b - G`` costs O(k) for any
    (irregular) sampling, gaps between segments included.

    Parameters
    ----------
    G : ndarray (k,) or (k, p)
    time : ndarray (k,)
        Non-decreasing times (s).
    tau : float
        Correlation time (s), > 0.
    """
    G = np.asarray(G, float)
    a = np.exp(-np.diff(np.asarray(time, float)) / float(tau))
    G2 = np.ascontiguousarray(G.reshape(G.shape[0], -1))
    f = G2.copy()
    b = G2.copy()
    _first_order(f, a, True)
    _first_order(b, a, False)
    return (f + b - G2).reshape(G.shape)


@njit(nogil=True, error_model="numpy")
def _first_order(x, a, forward):
    """In place along axis 0 of ``x`` (k, p): ``x_i += a_(i-1) x_(i-1)`` (forward) or
    ``x_i += a_i x_(i+1)`` (backward), ``a`` (k - 1,)."""
    k, p = x.shape
    if forward:
        for i in range(1, k):
            for j in range(p):
                x[i, j] += a[i - 1] * x[i - 1, j]
    else:
        for i in range(k - 2, -1, -1):
            for j in range(p):
                x[i, j] += a[i] * x[i + 1, j]


#: moving-average window (s) of the low band in which :func:`markov_levels` compares
#: the residuals with what each slow error would leave in them
LOW_BAND_S = 2.0
#: Monte-Carlo draws per slow error in :func:`markov_levels`
LEVEL_DRAWS = 24


def _low_band(x: np.ndarray, time: np.ndarray, window_s: float) -> np.ndarray:
    """Moving average of ``x`` over ``window_s`` seconds, restarted at every time gap
    longer than the window (a new segment), so nothing is averaged across segments."""
    out = np.empty_like(x)
    cuts = np.flatnonzero(np.diff(time) > window_s) + 1
    for a, b in zip(np.r_[0, cuts], np.r_[cuts, x.shape[-1]]):
        seg = x[..., a:b]
        if b - a < 2:
            out[..., a:b] = seg
            continue
        dt = float(np.median(np.diff(time[a:b])))
        w = int(min(max(round(window_s / dt), 1), b - a))
        c = np.cumsum(np.concatenate([np.zeros(seg.shape[:-1] + (1,)), seg], axis=-1), axis=-1)
        mean = (c[..., w:] - c[..., :-w]) / w
        out[..., a:b] = np.concatenate(
            [np.repeat(mean[..., :1], w // 2, axis=-1), mean,
             np.repeat(mean[..., -1:], b - a - mean.shape[-1] - w // 2, axis=-1)], axis=-1)
    return out


def _gauss_markov_draws(time: np.ndarray, tau: float, k: int, rng: np.random.Generator
                        ) -> np.ndarray:
    """``k`` unit-variance first-order Gauss-Markov paths at increasing ``time`` (s)."""
    a = np.exp(-np.diff(time) / tau)
    w = rng.standard_normal((k, time.size))
    w[:, 1:] *= np.sqrt(1.0 - a * a)
    wt = np.ascontiguousarray(w.T)
    _first_order(wt, a, True)
    return wt.T


@dataclass
class MarkovLevel:
    """The level of one slow error measured from the residuals (:func:`markov_levels`).

    Attributes
    ----------
    name : str
        The channel.
    scale : float
        Factor applied to the prior sigma (1: the prior was right).
    estimate, sd : float
        Method-of-moments estimate of the variance factor and its standard deviation.
    """

    name: str
    scale: float
    estimate: float
    sd: float


def markov_levels(J: np.ndarray, r: np.ndarray, errors: ErrorModel, *,
                  window_s: float = LOW_BAND_S, draws: int = LEVEL_DRAWS, seed: int = 0,
                  local: LocalSpace | None = None) -> tuple[ErrorModel, list[MarkovLevel]]:
    """Scale each slow error of ``errors`` to the level the residuals show.

    The Gauss-Markov attitude and GPS errors of an :class:`ErrorModel` come with
    prior levels (an EKF's attitude error, a receiver's wander). A flight whose
    residuals are quieter than that prior, or noisier, says so in its low band:
    after the fit, an error ``e`` of channel ``c`` leaves ``(I - H) e`` in the
    residuals (``H`` the hat matrix), and its moving average over ``window_s``
    keeps the slow part while averaging the white noise down. Per channel the
    method of moments (Rao's MINQUE idea, in the two-band form of Allan-variance
    noise identification: IEEE Std 952-1997, annex C) solves

        ||L r||^2 - E||L (I - H) p||^2 = lambda E||L (I - H) e||^2 + omega E||L (I - H) n||^2
        ||r||^2   - E||(I - H) p||^2   = lambda E||(I - H) e||^2   + omega E||(I - H) n||^2

    for the variance factor ``lambda`` of the slow error and ``omega`` of the white
    noise, with the expectations from ``draws`` Monte-Carlo paths of the prior
    error ``e``, of unit white noise ``n`` and of the IMU process-noise replays
    ``p`` (already in ``errors``). The error is then scaled by
    ``sqrt(lambda + sd(lambda))``: one standard deviation of the moment estimate
    above it, so that a flight too short to show its slow errors keeps a margin
    for them instead of being declared free of them.

    Parameters
    ----------
    J : ndarray (m, n)
        Weighted Jacobian of every free parameter (any column scaling).
    r : ndarray (m,)
        Weighted residuals at the estimate.
    errors : ErrorModel
        With the prior Markov errors.
    window_s : float
        Low-band moving-average window (s).
    draws : int
        Monte-Carlo paths per error.
    seed : int
    local : LocalSpace, optional
        Columns already projected out of ``J`` (they belong to the hat matrix too).

    Returns
    -------
    (ErrorModel, list of MarkovLevel)
        The model with each Markov error's sigma scaled, and the levels found.
    """
    if not errors.markov:
        return errors, []
    rng = np.random.default_rng(seed)
    norms = np.linalg.norm(J, axis=0)
    norms[norms == 0] = 1.0
    Jn = J / norms
    Ainv = np.linalg.pinv(Jn.T @ Jn, rcond=1e-12, hermitian=True)

    blocks = list(zip(local.rows, local.basis)) if local is not None else []

    def residual_on(Vr: np.ndarray, rows: np.ndarray, PJ: np.ndarray | None = None,
                    QtP: list[np.ndarray] | None = None) -> np.ndarray:
        """``((I - H) V)[:, rows]`` for ``V`` zero outside ``rows`` (``Vr = V[:, rows]``),
        or, given ``PJ = V @ Jn`` and the blocks' ``Q^T V``, for any ``V``."""
        Jr = Jn[rows]
        out = Vr - ((Vr @ Jr) if PJ is None else PJ) @ Ainv @ Jr.T
        for b, (rb, q) in enumerate(blocks):
            sel = (rows >= rb.start) & (rows < rb.stop)
            if not sel.any() or q.shape[1] == 0:
                continue
            qs = q[rows[sel] - rb.start]
            out[:, sel] -= ((Vr[:, sel] @ qs) if QtP is None else QtP[b]) @ qs.T
        return out

    P = PJ = QtP = None
    if errors.process is not None and errors.process.size:
        P = np.asarray(errors.process, float)
        PJ = P @ Jn
        QtP = [P[:, rb] @ q for rb, q in blocks]
    scaled, levels = [], []
    for mk in errors.markov:
        order = np.argsort(mk.time, kind="stable")
        rows = np.asarray(mk.rows)[order]
        t = np.asarray(mk.time, float)[order]
        sig = np.asarray(mk.sigma, float)[order]
        if rows.size < 8 or not np.any(sig > 0):
            scaled.append(mk)
            continue
        pe = residual_on(_gauss_markov_draws(t, mk.tau, draws, rng) * sig, rows)
        pn = residual_on(rng.standard_normal((draws, rows.size)), rows)

        def bands(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            return (np.sum(_low_band(x, t, window_s) ** 2, axis=-1), np.sum(x * x, axis=-1))

        (le, ae), (ln, an) = bands(pe), bands(pn)
        lo, al = bands(r[rows])
        if P is not None:
            lp, ap = bands(residual_on(P[:, rows], rows, PJ, QtP))
            lo, al = lo - float(np.mean(lp)), al - float(np.mean(ap))
        A = np.array([[np.mean(le), np.mean(ln)], [np.mean(ae), np.mean(an)]])
        try:
            lam, omega = np.linalg.solve(A, [float(lo), float(al)])
        except np.linalg.LinAlgError:
            scaled.append(mk)
            continue
        # spread of the low-band statistic under the model at the estimated levels
        spread = np.std(max(lam, 0.0) * le + max(omega, 0.0) * ln) if draws > 1 else 0.0
        sd = float(spread / A[0, 0]) if A[0, 0] > 0 else 0.0
        factor = max(lam, 0.0) + sd
        levels.append(MarkovLevel(mk.name, float(np.sqrt(factor)), float(lam), sd))
        scaled.append(MarkovError(mk.rows, mk.time, np.asarray(mk.sigma, float) * np.sqrt(factor),
                                  mk.tau, mk.name))
    return ErrorModel(errors.process, scaled), levels


def _difference_variance(v: np.ndarray, process_d2: np.ndarray | None = None) -> float:
    """White-noise variance of a residual series in time order from its first differences,
    ``sum (v_i - v_{i-1})^2 / (2 (n - 1))`` (von Neumann, *Ann. Math. Statist.* 12, 1941),
    net of the modelled process noise's share ``process_d2`` (its replays' mean squared
    difference per pair, so that nothing is counted twice). A slow (Gauss-Markov) error
    adds ``s^2 (1 - exp(-dt / tau))`` per pair, nearly nothing at the outputs' sample
    rates, so this is the white level even where the slow errors' modelled share exceeds
    the residuals' (0 for n < 2).
    """
    if v.size < 2:
        return 0.0
    d = np.diff(v)
    ss = float(d @ d) - (float(process_d2.sum()) if process_d2 is not None else 0.0)
    return max(ss, 0.0) / (2.0 * (v.size - 1))


def _modeled_parts(J: np.ndarray, r: np.ndarray, groups: list[slice], Ainv: np.ndarray,
                   errors: ErrorModel, local: LocalSpace | None = None
                   ) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """The process, Markov and white-remainder covariances of an :class:`ErrorModel`.

    ``visible`` is the expected squared post-fit residual of the modelled errors per
    row, ``diag((I - H) C (I - H))``. With ``local`` the hat matrix is
    ``H = H_L + H_p`` (:class:`LocalSpace`); ``H_L`` is block diagonal, so its terms
    need the errors' correlation within a block only, and the cross term
    ``diag(H_L C H_p)`` the product ``C J`` the common part forms anyway.

    Returns the three (n, n) parts and the white variance left per slice.
    """
    m, n = J.shape
    JA = J @ Ainv
    leverage = np.einsum("ij,ij->i", JA, J)
    if local is not None:
        leverage += local.leverage(m)
    visible = np.zeros(m)
    process_d2 = None
    cov_proc = np.zeros((n, n))
    if errors.process is not None and errors.process.size:
        P = np.asarray(errors.process, float)
        steps = -(P @ JA)                       # Gauss-Newton step of each replay
        cov_proc = steps.T @ steps / P.shape[0]  # the replays have zero mean by construction
        visible += np.mean(_full_residual(P, J, Ainv, local) ** 2, axis=0)
        process_d2 = np.mean(np.diff(P, axis=1) ** 2, axis=0)
    mid_mk = np.zeros((n, n))
    CJ = np.zeros((m, n)) if local is not None and errors.markov else None
    within = [np.zeros((q.shape[1], q.shape[1])) for q in local.basis] if CJ is not None else []
    for mk in errors.markov:
        order = np.argsort(mk.time, kind="stable")
        rows, s = np.asarray(mk.rows)[order], np.asarray(mk.sigma, float)[order]
        t = np.asarray(mk.time, float)[order]
        G = s[:, None] * J[rows]
        EG = exp_correlation_apply(G, t, mk.tau)
        mid_mk += G.T @ EG
        # expected squared post-fit residual: diag of (I - H) C (I - H), the H C H
        # term added once for all Markov errors below
        visible[rows] += s * s - 2.0 * s * np.einsum("ij,ij->i", JA[rows], EG)
        if CJ is None:
            continue
        CJ[rows] += s[:, None] * EG
        for b, (rb, q) in enumerate(zip(local.rows, local.basis)):
            sel = (rows >= rb.start) & (rows < rb.stop)
            if not sel.any() or q.shape[1] == 0:
                continue
            sq = s[sel, None] * q[rows[sel] - rb.start]
            EQ = exp_correlation_apply(sq, t[sel], mk.tau)
            visible[rows[sel]] -= 2.0 * np.einsum("ij,ij->i", sq, EQ)
            within[b] += sq.T @ EQ
    mid_mk = 0.5 * (mid_mk + mid_mk.T)
    visible += np.einsum("ij,ij->i", JA @ mid_mk, JA)
    if CJ is not None:
        for rb, q, M in zip(local.rows, local.basis, within):
            if q.shape[1] == 0:
                continue
            visible[rb] += np.einsum("ij,ij->i", q @ (0.5 * (M + M.T)), q)
            visible[rb] += 2.0 * np.einsum("ij,ij->i", q @ (q.T @ CJ[rb]), JA[rb])
    mid_white = _prior_information(J, groups)
    white_var = []
    for g in groups:
        v = r[g]
        if v.size == 0:
            continue
        ss = float(v @ v)
        dof = max(v.size - float(leverage[g].sum()), 1.0)
        # the white remainder: residual sum of squares net of what the modelled
        # errors leave in it, floored so that a too-large model cannot make it vanish:
        # at least the slice's high-frequency level, which the slow errors do not reach
        d2 = process_d2[g.start:g.stop - 1] if process_d2 is not None else None
        var = max((ss - float(visible[g].sum())) / dof, _difference_variance(v, d2),
                  0.01 * ss / dof)
        white_var.append(var)
        mid_white += var * (J[g].T @ J[g])
    parts = {"process": 0.5 * (cov_proc + cov_proc.T), "markov": Ainv @ mid_mk @ Ainv,
             "white": Ainv @ mid_white @ Ainv}
    return parts, np.array(white_var)


def sensitivity_covariance(S: np.ndarray, markov: list[MarkovError], white_var: np.ndarray
                           ) -> np.ndarray:
    """Covariance ``S^T C S`` of a linear function ``S^T e`` of the residual errors ``e``.

    ``C`` is the sum of the first-order Gauss-Markov errors (``C(i, j) = s_i s_j
    exp(-|t_i - t_j| / tau)`` per error, applied in O(k) by :func:`exp_correlation_apply`)
    and of white noise of variance ``white_var`` per row.

    Parameters
    ----------
    S : ndarray (m, p)
        Sensitivity of the ``p`` quantities to each residual row.
    markov : list of MarkovError
        Their rows index the rows of ``S``; sigma in the residuals' units.
    white_var : ndarray (m,)

    Returns
    -------
    ndarray (p, p)
    """
    S = np.asarray(S, float)
    out = S.T @ (np.asarray(white_var, float)[:, None] * S)
    for mk in markov:
        order = np.argsort(mk.time, kind="stable")
        rows = np.asarray(mk.rows)[order]
        G = np.asarray(mk.sigma, float)[order][:, None] * S[rows]
        out += G.T @ exp_correlation_apply(G, np.asarray(mk.time, float)[order], mk.tau)
    return 0.5 * (out + out.T)


def parameter_covariance(J: np.ndarray, r: np.ndarray, output_slices: list[slice] | None = None,
                         *, colored: bool = True, lag: int | None = None,
                         threshold: float = 0.05, errors: ErrorModel | None = None,
                         adapt_levels: bool = True, seed: int = 0,
                         local: LocalSpace | None = None) -> Covariance:
    """Covariance of an output-error estimate from its Jacobian and residuals.

    Parameters
    ----------
    J : ndarray (m, n)
        Jacobian of the weighted residuals at the estimate.
    r : ndarray (m,)
        Weighted residuals at the estimate.
    output_slices : list of slice, optional
        Row groups, one per output channel and segment, each in time order.
    colored : bool
        Apply the coloured-residual (Morelli-Klein / Newey-West) correction.
    lag : int, optional
        Fixed Bartlett truncation lag (samples) for the prewhitened residuals of
        every slice; by default each slice's :func:`correlation_length`.
    threshold : float
        Autocorrelation level passed to :func:`correlation_length`.
    errors : ErrorModel, optional
        Process noise and slow measurement errors (module docstring). With it and
        ``colored``, ``cov`` is their covariance plus that of the white noise left in
        the residuals, instead of the residual-autocorrelation correction.
    adapt_levels : bool
        Scale the slow errors of ``errors`` to the level the residuals show
        (:func:`markov_levels`) instead of taking their priors as they are.
    seed : int
        Of the Monte-Carlo draws of :func:`markov_levels`.
    local : LocalSpace, optional
        Columns projected out of ``J`` beforehand (``J`` is then the Schur-complement
        Jacobian of the parameters kept): they count in the degrees of freedom and the
        hat matrix.

    Returns
    -------
    Covariance
        Of the columns of ``J``.
    """
    J = np.asarray(J, float)
    r = np.asarray(r, float)
    m, n = J.shape
    n_fit = n + (local.rank if local is not None else 0)
    groups = _slices(m, output_slices)
    A = J.T @ J
    Ainv = np.linalg.pinv(A, rcond=1e-15, hermitian=True)
    prior = _prior_information(J, groups)
    mid_white = prior.copy()
    mid_col = prior.copy()
    fisher = prior.copy()
    lags, variances = [], []
    n_eff = 0.0
    for s in groups:
        Jg, v = J[s], r[s]
        if v.size == 0:
            continue
        var = max(float(v @ v) / v.size, np.finfo(float).tiny)
        variances.append(var)
        mid_white += var * (Jg.T @ Jg)
        fisher += (Jg.T @ Jg) / var
        L, tau = 0, 1.0
        if colored and errors is None:
            mid, tau, L = _hac_middle(Jg, v, lag, threshold)
            mid_col += mid
        n_eff += v.size / tau
        lags.append(L)
    # residual variances estimated after fitting n parameters: the usual N / (N - n)
    # degrees-of-freedom factor, on the effective sample count when residuals are coloured
    dof = n_eff / max(n_eff - n_fit, 1.0) if n_eff > n_fit else float(n_fit)
    cov_white = (Ainv @ mid_white @ Ainv) * (m / max(m - n_fit, 1))
    parts, white_var, levels = {}, None, []
    if not colored:
        cov = cov_white
    elif errors is None:
        cov = (Ainv @ mid_col @ Ainv) * dof
    else:
        if adapt_levels:
            errors, levels = markov_levels(J, r, errors, seed=seed, local=local)
        parts, white_var = _modeled_parts(J, r, groups, Ainv, errors, local)
        cov = parts["process"] + parts["markov"] + parts["white"]
    cov = 0.5 * (cov + cov.T)
    sigma = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    sigma_white = np.sqrt(np.clip(np.diag(cov_white), 0.0, None))
    with np.errstate(divide="ignore", invalid="ignore"):
        corr = cov / np.outer(sigma, sigma)
    corr = np.nan_to_num(corr)
    np.fill_diagonal(corr, 1.0)
    return Covariance(cov, cov_white, fisher, sigma, sigma_white, corr, lags, np.array(variances),
                      parts, white_var, levels)


def bias_gain_pairs(names: list[str]) -> list[tuple[int, int]]:
    """(bias index, gain index) of each ``<sensor>_bias_<axis>`` / ``<sensor>_gain_<axis>`` pair.

    For ``measured = gain * true + bias`` the gain's regressor is the sensed
    quantity itself (the z specific force, about -g on most flights), so the two
    are structurally correlated by its mean.
    """
    where = {n: i for i, n in enumerate(names)}
    return [(i, where[n.replace("_bias_", "_gain_", 1)]) for n, i in where.items()
            if "_bias_" in n and n.replace("_bias_", "_gain_", 1) in where]


def centred_correlation(cov: np.ndarray, J: np.ndarray, names: list[str]) -> np.ndarray:
    """Correlation of ``cov`` with every gain centred about its mean regressor.

    The regression ``y = b + k x`` correlates the estimates of ``b`` and ``k`` by
    ``-mean(x) / rms(x)``: nearly 1 when ``x`` (gravity on an accelerometer's z axis)
    hardly varies, however well both are determined. Collinearity is judged on
    centred regressors (Klein & Morelli, *Aircraft System Identification*, 2006,
    sec. 5.1.5 and 5.5): ``x - mean(x)``, that is, with the bias taken at the mean
    regressor, ``b' = b + c k``. Here ``c = <J_k, J_b> / <J_b, J_b>`` (the Jacobian
    columns of gain and bias), the regressor's sensitivity-weighted mean (the mean
    specific force, m/s^2, for an accelerometer), so that the centred gain column
    ``J_k - c J_b`` is orthogonal to the bias's. The sigmas are unchanged: only the
    correlations are of ``T cov T^T``, ``T = I + c e_b e_k^T``.

    Parameters
    ----------
    cov : ndarray (n, n)
        Covariance of the parameters ``names``.
    J : ndarray (m, n)
        Their Jacobian columns.
    names : list of str

    Returns
    -------
    ndarray (n, n)
        Correlation matrix, unit diagonal.
    """
    n = len(names)
    T = np.eye(n)
    for b, k in bias_gain_pairs(names):
        jb = float(J[:, b] @ J[:, b])
        if jb > 0.0:
            T[b, k] = float(J[:, k] @ J[:, b]) / jb
    c = T @ cov @ T.T
    s = np.sqrt(np.clip(np.diag(c), 0.0, None))
    with np.errstate(divide="ignore", invalid="ignore"):
        corr = np.clip(np.nan_to_num(c / np.outer(s, s)), -1.0, 1.0)
    np.fill_diagonal(corr, 1.0)
    return corr


def _condition_number(J: np.ndarray) -> float:
    """Condition number of ``J^T J`` with unit-length columns (Klein & Morelli sec. 5.5)."""
    norms = np.linalg.norm(J, axis=0)
    if J.shape[1] == 0 or not np.all(norms > 0):
        return float("inf")
    sv = np.linalg.svd(J / norms, compute_uv=False)
    return float((sv[0] / sv[-1]) ** 2) if sv[-1] > 0 else float("inf")


def identifiability(J: np.ndarray, r: np.ndarray, names: list[str], scale: np.ndarray,
                    output_slices: list[slice] | None = None, *, rel_sigma_max: float = 0.25,
                    corr_max: float = 0.999, cond_max: float = 1e10, colored: bool = True,
                    errors: ErrorModel | None = None,
                    adapt_levels: bool = True,
                    local: LocalSpace | None = None) -> Identifiability:
    """Decide which parameters the data determine, removing the worst one at a time.

    A parameter is not identifiable when (in this order)

    1. the outputs do not depend on it;
    2. its 1-sigma, with the others that remain free, exceeds ``rel_sigma_max``
       times its scale. This marginal sigma already contains every correlation:
       ``sigma_i = sigma_i|rest / sqrt(1 - R_i^2)``, ``R_i`` its multiple correlation
       with the others, so a pair correlated 0.9999 whose sigmas are still small
       *is* determined by the data;
    3. it is correlated beyond ``corr_max`` with another parameter after centring
       (:func:`centred_correlation`): a bias and gain of one sensor axis are
       judged with the gain about its mean regressor, since their raw correlation
       is structural (``mean(x) / rms(x)``, about 0.99998 on an accelerometer's z
       axis in hover) and says nothing the sigmas do not. The less informed
       parameter of the pair goes;
    4. the unit-column condition number of the free set's information exceeds
       ``cond_max``: the covariance, and so tests 2 and 3, can no longer be trusted
       numerically (its inverse loses ``log10(cond)`` of the 16 digits). The less
       informed member of the most correlated pair goes.

    Removal is greedy: the worst offender is fixed, the covariance of the rest
    recomputed, until every remaining parameter passes. This is the collinearity
    screening of Klein & Morelli (*Aircraft System Identification*, 2006, sec. 5.5
    on centred and scaled regressors, sec. 6.6) on the coloured-residual covariance.

    Parameters
    ----------
    J : ndarray (m, n)
        Jacobian of the weighted residuals.
    r : ndarray (m,)
        Weighted residuals (their level and colour set the sigmas).
    names : list of str
        Parameter names; ``<sensor>_bias_<axis>`` / ``<sensor>_gain_<axis>`` pairs
        are centred for the correlation test.
    scale : ndarray (n,)
        The size of a meaningful change of each parameter (its instrument range).
    output_slices : list of slice, optional
        As in :func:`parameter_covariance`.
    rel_sigma_max : float
        Largest acceptable sigma / scale.
    corr_max : float
        Largest acceptable absolute (centred) correlation.
    cond_max : float
        Largest acceptable condition number of the unit-column information.
    colored : bool
        Use the coloured-residual covariance.
    errors : ErrorModel, optional
        Passed to :func:`parameter_covariance` (the replays do not depend on which
        parameters are free, so one model serves every subset).
    adapt_levels : bool
        Scale the slow errors of ``errors`` once, with every parameter free, to the
        level the residuals show (:func:`markov_levels`), for every subset.
    local : LocalSpace, optional
        Columns projected out of ``J`` beforehand (:func:`parameter_covariance`).

    Returns
    -------
    Identifiability
    """
    J = np.asarray(J, float)
    if errors is not None and adapt_levels:
        errors, _ = markov_levels(J, r, errors, local=local)
    scale = np.asarray(scale, float)
    n = J.shape[1]
    free = np.ones(n, bool)
    reasons: dict[str, str] = {}
    first = parameter_covariance(J, r, output_slices, colored=colored, errors=errors,
                                 adapt_levels=False, local=local)
    rel0 = first.sigma / scale
    corr0 = np.abs(centred_correlation(first.cov, J, names) - np.eye(n))
    while free.any():
        idx = np.flatnonzero(free)
        sub = [names[i] for i in idx]
        # every column still free: the covariance is ``first``
        cov = first if idx.size == n else parameter_covariance(
            J[:, idx], r, output_slices, colored=colored, errors=errors, adapt_levels=False,
            local=local)
        rel = cov.sigma / scale[idx]
        col_norm = np.linalg.norm(J[:, idx] * scale[idx], axis=0)
        corr = np.abs(centred_correlation(cov.cov, J[:, idx], sub) - np.eye(idx.size))
        cond = _condition_number(J[:, idx])
        worst = int(np.argmax(rel))
        if not np.isfinite(rel).all() or col_norm.min() == 0.0:
            worst = int(np.argmin(np.where(np.isfinite(rel), col_norm, -1.0)))
            reasons[sub[worst]] = "no sensitivity: the outputs do not depend on it"
        elif rel[worst] > rel_sigma_max:
            reasons[sub[worst]] = (f"1-sigma is {rel[worst]:.2g} x its range "
                                   f"(limit {rel_sigma_max:g})")
        elif idx.size > 1 and (corr.max() > corr_max or cond > cond_max):
            a, b = np.unravel_index(int(np.argmax(corr)), corr.shape)
            worst = a if col_norm[a] < col_norm[b] else b
            other = b if worst == a else a
            why = (f"information numerically singular (condition number {cond:.2g} > "
                   f"{cond_max:g}; most correlated with {sub[other]})" if cond > cond_max
                   else f"correlated {corr[a, b]:.4f} with {sub[other]}")
            reasons[sub[worst]] = why
        else:
            break
        free[idx[worst]] = False
    idx = np.flatnonzero(free)
    cond = _condition_number(J[:, idx]) if idx.size else float("inf")
    partner = [names[int(np.argmax(corr0[i]))] if n > 1 else "" for i in range(n)]
    return Identifiability(free, rel0, corr0.max(axis=1) if n > 1 else np.zeros(n), partner,
                           cond, reasons)
