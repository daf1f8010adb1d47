"""Whitening of the coloured output errors: the Cramer-Rao bound and a GLS estimator.

The output-error fit (:mod:`fprlog.model.joint`) weights every residual as if white;
the slow errors and the integrated IMU noise enter only its covariance, as a
sandwich (:mod:`fprlog.model.uncertainty`). Here the same error model becomes the
residuals' covariance ``Sigma``, per output channel, as a linear state-space process,
so that ``Sigma^-1/2`` is applied in O(rows) by a Kalman filter with fixed gains
(the innovations ``nu_i / sqrt(S_i)`` of a filter on the noise alone are
``L^-1 y`` with ``Sigma = L L^T`` the Cholesky factor in time order; Kailath, Sayed &
Hassibi, *Linear Estimation*, 2000, ch. 9). Applied to the residuals and to every
Jacobian column it gives

* the Cramer-Rao bound ``sqrt(diag((J_w^T J_w)^-1))`` of the coloured model
  (:func:`crlb`), and
* the generalised-least-squares estimator: :class:`GLSProblem`, the optimizer
  contract of :class:`fprlog.optimizers.base.Problem` with whitened residuals, which
  every registered optimizer minimises unchanged. It is the filter-error method
  (Maine & Iliff, NASA RP-1168, 1986, ch. 5 and 7; Jategaonkar, *Flight Vehicle
  System Identification*, 2nd ed., 2015, ch. 5) in its linearised form: the noise
  states are tracked by a filter whose gains do not depend on the parameters, so
  the model's state is still integrated open loop (no state correction).

The noise of channel ``c`` (weighted-residual units, rows ``i`` in time order over
all segments) is

    y_i = n_i + h_i z(t_i) + g_i p(t_i)

* ``n_i`` white, variance the white remainder ``s_w^2`` of the error model
  (:func:`fprlog.model.uncertainty.parameter_covariance`, ``white_var``);
* ``z`` a unit first-order Gauss-Markov process, ``h_i`` the slow error's level at
  the row (:class:`fprlog.model.uncertainty.MarkovError`, at the level the residuals
  show, :func:`fprlog.model.uncertainty.markov_levels`), continuous across segments;
* ``p`` the process noise, in the channel's unit (``g_i`` the row's weight): the IMU's
  white noise integrated by the model, zero at each segment's start (whose initial
  state is fitted), modelled as a chain of integrators
  ``p = sqrt(q1) W1 + sqrt(q2) int W2 + sqrt(q3) int int W3`` (random walk,
  integrated and doubly integrated random walk: attitude, velocity and position
  outputs), ``Var p(s) = q1 s + q2 s^3 / 3 + q3 s^5 / 20`` (``s`` the time since the
  segment's start). The intensities are fitted per channel and segment to the
  variance of the error model's Monte-Carlo IMU replays (non-negative least squares).

Left out: the correlation *between* channels. The IMU noise moves attitude, velocity
and position together (an attitude error tilts the specific force, which the
velocity and position then integrate), and one GPS receiver's wander is common to
its axes; each channel is whitened as if its noise were independent of the others'.
The bound is that of this per-channel model: where channels share an error it counts
their information as independent, so it is optimistic (on the JSBSim 3-minute flights the
GLS errors are 1.3-1.5 times it, docs/model.md). :func:`gls_covariance` therefore does not
trust ``(J_w^T J_w)^-1`` for the GLS estimate's sigma: it replays the multi-channel IMU
noise (and draws of the modelled slow and white errors) through the GLS step.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.optimize

from fprlog.jit import njit
from fprlog.model.joint import JointProblem, common_system
from fprlog.model.problem import BatchedMethods
from fprlog.model.uncertainty import ErrorModel, parameter_covariance

__all__ = ["ChannelNoise", "Whitener", "noise_model", "GLSProblem", "crlb", "gls_covariance",
           "process_levels", "dense_covariance", "ESTIMATORS"]

#: the estimators ``fprlog calibrate --estimator`` offers
ESTIMATORS = ("output-error", "gls")


@dataclass
class ChannelNoise:
    """The noise of one output channel over all segments, as a state-space process.

    Attributes
    ----------
    name : str
    rows : ndarray of int (k,)
        Rows of the system it covers, in time order.
    time : ndarray (k,)
        Their measurement times (s), non-decreasing.
    white_var : ndarray (k,)
        White-noise variance (weighted-residual units squared).
    gm_sigma : ndarray (k,)
        Level of the Gauss-Markov error at each row (weighted units; 0: none).
    gm_tau : float
        Its correlation time (s).
    gain : ndarray (k,)
        Weighted residual per channel unit at each row (the process part's ``g_i``).
    q : ndarray (k, 3)
        Process-noise intensities ``q1, q2, q3`` (channel unit squared per s, s^3, s^5)
        of each row's segment.
    start : ndarray (k,)
        Time (s) at which each row's process part is zero: its segment's start.
    """

    name: str
    rows: np.ndarray
    time: np.ndarray
    white_var: np.ndarray
    gm_sigma: np.ndarray
    gm_tau: float
    gain: np.ndarray
    q: np.ndarray
    start: np.ndarray


@njit(nogil=True, error_model="numpy")
def _gains(time, white_var, h, tau, g, q, start):
    """Fixed gains of the noise filter: ``K`` (k, 4), ``1 / sqrt(S)`` (k,), the Gauss-Markov
    factor ``a`` (k,), the process step ``dt`` (k,) and the reset flags (k,)."""
    k = time.size
    K = np.zeros((k, 4))
    sinv = np.zeros(k)
    a_out = np.zeros(k)
    dt_out = np.zeros(k)
    reset = np.zeros(k, np.bool_)
    P = np.zeros((4, 4))
    F = np.eye(4)
    Q = np.zeros((4, 4))
    for i in range(k):
        if i == 0:
            a = 0.0
        else:
            a = np.exp(-(time[i] - time[i - 1]) / tau) if tau > 0 else 0.0
        rs = i == 0 or start[i] != start[i - 1]
        if rs:
            for r in range(1, 4):
                for c in range(4):
                    P[r, c] = 0.0
                    P[c, r] = 0.0
            dt = time[i] - start[i]
        else:
            dt = time[i] - time[i - 1]
        dt = max(dt, 0.0)
        F[:, :] = 0.0
        F[0, 0] = a
        F[1, 1] = 1.0
        F[1, 2] = dt
        F[1, 3] = 0.5 * dt * dt
        F[2, 2] = 1.0
        F[2, 3] = dt
        F[3, 3] = 1.0
        q1, q2, q3 = q[i, 0], q[i, 1], q[i, 2]
        d2, d3 = dt * dt, dt * dt * dt
        d4, d5 = d3 * dt, d3 * d2
        Q[:, :] = 0.0
        Q[0, 0] = 1.0 - a * a
        Q[1, 1] = q1 * dt + q2 * d3 / 3.0 + q3 * d5 / 20.0
        Q[1, 2] = q2 * d2 / 2.0 + q3 * d4 / 8.0
        Q[1, 3] = q3 * d3 / 6.0
        Q[2, 2] = q2 * dt + q3 * d3 / 3.0
        Q[2, 3] = q3 * d2 / 2.0
        Q[3, 3] = q3 * dt
        Q[2, 1] = Q[1, 2]
        Q[3, 1] = Q[1, 3]
        Q[3, 2] = Q[2, 3]
        P = F @ P @ F.T + Q
        Hv = np.array([h[i], g[i], 0.0, 0.0])
        PH = P @ Hv
        S = Hv @ PH + max(white_var[i], 1e-300)
        Kv = PH / S
        P = P - np.outer(Kv, PH)
        P = 0.5 * (P + P.T)
        K[i] = Kv
        sinv[i] = 1.0 / np.sqrt(S)
        a_out[i] = a
        dt_out[i] = dt
        reset[i] = rs
    return K, sinv, a_out, dt_out, reset


@njit(nogil=True, error_model="numpy")
def _apply(Y, K, sinv, a, dt, reset, h, g):
    """The normalised innovations of every column of ``Y`` (k, p) under fixed gains."""
    k, p = Y.shape
    out = np.empty((k, p))
    x = np.zeros((4, p))
    for i in range(k):
        d = dt[i]
        for j in range(p):
            if reset[i]:
                x[1, j] = 0.0
                x[2, j] = 0.0
                x[3, j] = 0.0
            x[0, j] *= a[i]
            x[1, j] += d * x[2, j] + 0.5 * d * d * x[3, j]
            x[2, j] += d * x[3, j]
            nu = Y[i, j] - h[i] * x[0, j] - g[i] * x[1, j]
            for r in range(4):
                x[r, j] += K[i, r] * nu
            out[i, j] = nu * sinv[i]
    return out


class Whitener:
    """``Sigma^-1/2`` of the residual rows, channel by channel (module docstring).

    Rows in no channel (priors) pass through unchanged: their variance is one.

    Parameters
    ----------
    channels : list of ChannelNoise
    m : int
        Rows of the system.
    """

    def __init__(self, channels: list[ChannelNoise], m: int) -> None:
        self.channels = list(channels)
        self.m = int(m)
        self._gains = []
        for c in self.channels:
            q = np.ascontiguousarray(np.clip(c.q, 0.0, None), float)
            self._gains.append(_gains(np.asarray(c.time, float), np.asarray(c.white_var, float),
                                      np.asarray(c.gm_sigma, float), float(c.gm_tau),
                                      np.asarray(c.gain, float), q,
                                      np.asarray(c.start, float)))

    def apply(self, M: np.ndarray) -> np.ndarray:
        """``Sigma^-1/2 M`` for ``M`` (m,) or (m, p): rows whitened along axis 0."""
        M = np.asarray(M, float)
        flat = M.ndim == 1
        M2 = M[:, None] if flat else M
        out = M2.copy()
        for c, (K, sinv, a, dt, reset) in zip(self.channels, self._gains):
            out[c.rows] = _apply(np.ascontiguousarray(M2[c.rows]), K, sinv, a, dt, reset,
                                 np.asarray(c.gm_sigma, float), np.asarray(c.gain, float))
        return out[:, 0] if flat else out

    def log_det(self) -> float:
        """``log det Sigma`` (the Gaussian likelihood's normaliser)."""
        return float(sum(-2.0 * np.log(g[1]).sum() for g in self._gains))


def dense_covariance(c: ChannelNoise) -> np.ndarray:
    """The channel's covariance ``Sigma`` (k, k) written out from the autocovariances.

    ``delta_ij s_w,i^2 + h_i h_j exp(-|t_i - t_j| / tau)`` plus, within one segment,
    ``g_i g_j [q1 s + q2 (s^2 t / 2 - s^3 / 6) + q3 s^3 (10 t^2 - 5 s t + s^2) / 120]``
    with ``s <= t`` the two rows' times since the segment's start (the covariances of
    Brownian motion and its first two integrals). O(k^2): for tests and small cases.
    """
    t = np.asarray(c.time, float)
    out = np.diag(np.asarray(c.white_var, float))
    if c.gm_tau > 0:
        out += np.outer(c.gm_sigma, c.gm_sigma) * np.exp(-np.abs(t[:, None] - t[None, :])
                                                         / c.gm_tau)
    el = t - np.asarray(c.start, float)
    s = np.minimum(el[:, None], el[None, :])
    u = np.maximum(el[:, None], el[None, :])
    q = np.asarray(c.q, float)
    same = np.asarray(c.start)[:, None] == np.asarray(c.start)[None, :]
    q1, q2, q3 = q[:, 0], q[:, 1], q[:, 2]
    k = (q1[:, None] * s + q2[:, None] * (s * s * u / 2 - s ** 3 / 6)
         + q3[:, None] * s ** 3 * (10 * u * u - 5 * s * u + s * s) / 120)
    out += np.where(same, np.outer(c.gain, c.gain) * k, 0.0)
    return out


def process_levels(var: np.ndarray, elapsed: np.ndarray) -> np.ndarray:
    """Intensities ``q1, q2, q3 >= 0`` with ``q1 s + q2 s^3 / 3 + q3 s^5 / 20 ~ var``.

    Non-negative least squares on the relative misfit (each row divided by its
    variance, floored at 1e-3 of the mean), so that the start of a segment, where the
    process noise is small, counts as much as its end.

    Parameters
    ----------
    var : ndarray (k,)
        Variance of the process part at each row (channel unit squared).
    elapsed : ndarray (k,)
        Time since the segment's start (s).
    """
    var = np.asarray(var, float)
    s = np.maximum(np.asarray(elapsed, float), 0.0)
    if var.size == 0 or not np.any(var > 0):
        return np.zeros(3)
    basis = np.column_stack([s, s ** 3 / 3.0, s ** 5 / 20.0])
    w = 1.0 / np.maximum(var, 1e-3 * float(var.mean()))
    col = np.linalg.norm(basis * w[:, None], axis=0)
    col[col == 0] = 1.0
    coef, _ = scipy.optimize.nnls(basis * w[:, None] / col, var * w)
    return coef / col


def _used_layout(problem: JointProblem) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per used row: time (s), its segment's start (s) and weight (1 / channel unit)."""
    use, _ = problem.used_rows()
    t = np.zeros(problem.n_residuals)
    start = np.zeros(problem.n_residuals)
    for k, p in enumerate(problem.problems):
        rows = problem._rows[k]
        t[rows.start:rows.start + p.n_residuals] = p.row_times()
        start[rows] = float(p.segments[0].t[0])
    with np.errstate(divide="ignore"):
        gain = problem.row_weight / problem.sigmas()
    return t[use], start[use], gain[use]


def noise_model(problem: JointProblem, theta: np.ndarray, errors: ErrorModel, *,
                seed: int = 0) -> Whitener:
    """The whitener of ``problem``'s used rows (:meth:`JointProblem.used_rows`) at ``theta``.

    The levels are the error model's (module docstring): the white remainder and the
    slow errors' levels as :func:`fprlog.model.uncertainty.parameter_covariance` finds
    them in the residuals (on the common parameters' system, every local parameter
    projected out), the process part from the replays in ``errors``.

    Parameters
    ----------
    problem : JointProblem
    theta : ndarray (n_params,)
    errors : ErrorModel
        :meth:`JointProblem.error_model` at ``theta`` (used rows, robust weights).
    seed : int
        Of the level estimate's Monte-Carlo draws.
    """
    J, r, slices, local = common_system(problem, theta)
    norms = np.linalg.norm(J, axis=0)
    norms[norms == 0] = 1.0
    cov = parameter_covariance(J / norms, r, slices, errors=errors, seed=seed, local=local)
    scale = {lv.name: lv.scale for lv in cov.markov_levels}
    t, start, gain = _used_layout(problem)
    m = t.size
    white = np.ones(m)
    wv = iter(cov.white_var if cov.white_var is not None else [])
    for s in slices:
        if s.stop > s.start:
            white[s] = next(wv)
    rows_of: dict[str, list[np.ndarray]] = {}
    for name, s in zip(problem.channels, slices):
        rows_of.setdefault(name, []).append(np.arange(s.start, s.stop))
    gm = {mk.name: mk for mk in errors.markov}
    proc_var = (np.mean(errors.process ** 2, axis=0) if errors.process is not None
                else np.zeros(m))
    channels = []
    for name, parts in rows_of.items():
        rows = np.concatenate(parts)
        rows = rows[np.argsort(t[rows], kind="stable")]
        h = np.zeros(m)
        tau = 1.0
        if name in gm:
            mk = gm[name]
            h[mk.rows] = np.asarray(mk.sigma, float) * scale.get(name, 1.0)
            tau = float(mk.tau)
        q = np.zeros((rows.size, 3))
        for s0 in np.unique(start[rows]):
            sel = start[rows] == s0
            rr = rows[sel]
            ok = gain[rr] > 0
            if ok.any():
                q[sel] = process_levels(proc_var[rr][ok] / gain[rr][ok] ** 2, t[rr][ok] - s0)
        channels.append(ChannelNoise(name, rows, t[rows], white[rows], h[rows], tau,
                                     gain[rows], q, start[rows]))
    return Whitener(channels, m)


class GLSProblem(BatchedMethods):
    """Generalised least squares: ``problem``'s residuals whitened (module docstring).

    The cost ``0.5 ||Sigma^-1/2 r(theta)||^2`` on the used rows of a
    :class:`fprlog.model.joint.JointProblem` (robust weights as they stand), with
    ``Sigma`` fixed (:func:`noise_model` at the output-error estimate): the optimizer
    contract of :class:`fprlog.optimizers.base.Problem`, so any registered optimizer
    minimises it. The whitening couples the segments (the slow errors span them), so
    the Jacobian is dense (no ``jacobian_blocks``).

    Parameters
    ----------
    problem : JointProblem
    whitener : Whitener
        Of ``problem``'s used rows.
    """

    def __init__(self, problem: JointProblem, whitener: Whitener) -> None:
        self.problem = problem
        self.whitener = whitener
        self.use, _ = problem.used_rows()
        if int(self.use.sum()) != whitener.m:
            raise ValueError(f"the whitener has {whitener.m} rows, the problem "
                             f"{int(self.use.sum())} used ones")
        self.n_params = problem.n_params
        self.bounds = problem.bounds
        self.x_nominal = problem.x_nominal
        self.scale = problem.scale
        self.param_names = problem.param_names
        self.output_names = [c.name for c in whitener.channels]

    @property
    def nfev(self) -> int:
        """Simulations of the flight so far (the wrapped problem's count)."""
        return self.problem.nfev

    @nfev.setter
    def nfev(self, value: int) -> None:
        self.problem.nfev = int(value)

    @property
    def n_objectives(self) -> int:
        """One objective per whitened channel."""
        return len(self.whitener.channels)

    def residuals_batch(self, thetas: np.ndarray) -> np.ndarray:
        """Whitened residuals of many vectors, shape (B, m_used); counts B simulations."""
        R = self.problem.residuals_batch(thetas)[:, self.use]
        return self.whitener.apply(R.T).T

    def _rmse(self, R: np.ndarray) -> np.ndarray:
        return np.column_stack([np.sqrt(np.mean(R[:, c.rows] ** 2, axis=1))
                                for c in self.whitener.channels])

    def jacobian(self, theta: np.ndarray) -> np.ndarray:
        """d whitened residuals / d theta, dense (m_used, n)."""
        return self.whitener.apply(self.problem.jacobian(theta)[self.use])

    def residuals_and_jacobian(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Whitened residuals and Jacobian (central differences), dense."""
        r, J = self.problem.raw_residuals_and_jacobian(theta)
        w = self.problem.row_weight[self.use]
        return (self.whitener.apply(r[self.use] * w),
                self.whitener.apply(J[self.use] * w[:, None]))


def _scaled_inverse(J: np.ndarray) -> np.ndarray:
    norms = np.linalg.norm(J, axis=0)
    norms[norms == 0] = 1.0
    Js = J / norms
    inv = np.linalg.pinv(Js.T @ Js, rcond=1e-15, hermitian=True)
    return inv / np.outer(norms, norms)


def crlb(Jw: np.ndarray, keep: np.ndarray | None = None) -> np.ndarray:
    """Cramer-Rao bound ``sqrt(diag((J_w^T J_w)^-1))`` of the whitened Jacobian's columns.

    Parameters
    ----------
    Jw : ndarray (m, n)
        Whitened Jacobian (:meth:`Whitener.apply` of the weighted one).
    keep : ndarray of int, optional
        Columns to return (every column stays free in the inverse).
    """
    d = np.sqrt(np.clip(np.diag(_scaled_inverse(Jw)), 0.0, None))
    return d if keep is None else d[keep]


def _gm_white_draws(w: Whitener, k: int, rng: np.random.Generator) -> np.ndarray:
    """``k`` draws (k, m) of each channel's modelled white and Gauss-Markov errors."""
    out = np.zeros((k, w.m))
    for c in w.channels:
        n = c.rows.size
        e = rng.standard_normal((k, n)) * np.sqrt(c.white_var)
        z = np.empty((k, n))
        z[:, 0] = rng.standard_normal(k)
        a = np.exp(-np.diff(c.time) / c.gm_tau) if c.gm_tau > 0 else np.zeros(n - 1)
        drive = rng.standard_normal((k, n - 1)) * np.sqrt(1.0 - a * a)
        for i in range(1, n):
            z[:, i] = a[i - 1] * z[:, i - 1] + drive[:, i - 1]
        out[:, c.rows] = e + z * c.gm_sigma
    return out


def gls_covariance(Jw: np.ndarray, whitener: Whitener, errors: ErrorModel, *,
                   seed: int = 0) -> dict[str, np.ndarray]:
    """Covariance of the GLS estimate under the error model, by Monte-Carlo steps.

    The GLS estimate's first-order error is ``-(J_w^T J_w)^-1 J_w^T Sigma^-1/2 e``. Its
    covariance is the sample covariance of that step over the error model's IMU
    replays (``process``: the multi-channel process noise, with the cross-channel
    correlation the whitener leaves out) and over as many draws of the modelled white
    and Gauss-Markov errors (``output``); 100 replays give each sigma to about 7 %.

    Returns
    -------
    dict
        ``process`` and ``output`` covariances (n, n) of the columns of ``Jw``.
    """
    Ainv = _scaled_inverse(Jw)
    out = {}
    P = errors.process
    k = P.shape[0] if P is not None else 100
    if P is not None:
        S = (whitener.apply(P.T).T @ Jw) @ Ainv
        out["process"] = S.T @ S / k
    else:
        out["process"] = np.zeros_like(Ainv)
    D = _gm_white_draws(whitener, k, np.random.default_rng(seed))
    S = (whitener.apply(D.T).T @ Jw) @ Ainv
    out["output"] = S.T @ S / k
    return out
