"""Whitening of the coloured output errors: the Cramer-Rao bound and a GLS estimator.

The output-error fit (:mod:`fprlog.model.joint`) weights every residual as if white;
the slow errors and the integrated IMU noise enter only its covariance, as a
sandwich (:mod:`fprlog.model.uncertainty`). Here the same error model becomes the
residuals' covariance ``Sigma``, all channels together, as a linear state-space
process, so that ``Sigma^-1/2`` is applied in O(rows) by a Kalman filter with fixed
gains (the innovations ``nu_i / sqrt(S_i)`` of a filter on the noise alone are
``L^-1 y`` with ``Sigma = L L^T`` the Cholesky factor in the filter's row order;
Kailath, Sayed & Hassibi, *Linear Estimation*, 2000, ch. 9). Applied to the
residuals and to every Jacobian column it gives

* the Cramer-Rao bound ``sqrt(diag((J_w^T J_w)^-1))`` of the coloured model
  (:func:`crlb`), and
* the generalised-least-squares estimator: :class:`GLSProblem`, the optimizer
  contract of :class:`fprlog.optimizers.base.Problem` with whitened residuals, which
  every registered optimizer minimises unchanged.

This is the filter-error method (Maine & Iliff, NASA RP-1168, 1986, ch. 5 and 7;
Jategaonkar, *Flight Vehicle System Identification*, 2nd ed., 2015, ch. 5) linearised
about the output-error trajectory: the noise states are tracked by a filter whose gains
are computed once, at the estimate, so the whitening is a fixed linear map ``W`` and the
whitened Jacobian is ``W J``; the model's state is still integrated open loop.

The noise of used row ``i`` (weighted-residual units) is

    y_i = n_i + h_i z_c(t_i) + M_i xi_k(t_i)

* ``n_i`` white, variance the white remainder ``s_w^2`` of the error model
  (:func:`fprlog.model.uncertainty.parameter_covariance`, ``white_var``);
* ``z_c`` a unit first-order Gauss-Markov process of the row's channel ``c``, ``h_i`` the
  slow error's level at the row (:class:`fprlog.model.uncertainty.MarkovError`: the
  attitude-estimate errors, GPS wander, air-data turbulence, at the level the residuals
  show, :func:`fprlog.model.uncertainty.markov_levels`), continuous across segments;
* ``xi_k`` the INS error state of the row's segment ``k``, shared by every channel:
  the gyro and accelerometer white noise integrated along the model's own trajectory,
  referred to the segment's initial state. With ``dx`` the error of the model's state
  (NED velocity, Euler angles, NED position) and ``Phi(t, s)`` its transition matrix,
  ``dx(t) = Phi(t, t0) xi(t)``, ``xi(t) = int_t0^t Phi(t0, s) G(s) w(s) ds``: a
  9-state random walk, zero at the segment's start (whose initial state is fitted).
  ``M_i = d r_i / d x0`` is the row's Jacobian column block of that initial state
  (:meth:`fprlog.model.joint.JointProblem.weighted_system`), so ``M_i xi`` is the
  residual the noise causes, whatever the channel (attitude, GPS with lever arm and
  latency, air data). ``Cov xi(t) = C(t)`` (:func:`ins_error_covariance`) from the
  psi-angle error equations (Titterton & Weston, *Strapdown Inertial Navigation
  Technology*, 2nd ed., 2004, sec. 12.3): ``psi' = C_b^n w_g``,
  ``dv' = -[f^n x] psi + C_b^n w_a``, ``dp' = dv`` (Earth rate and transport rate in the
  error terms neglected), with ``C_b^n`` and ``f^n`` along the model's trajectory.

The channels' white and Gauss-Markov parts stay independent of each other (one
receiver's wander is modelled per axis).
:func:`gls_covariance` gives the GLS estimate's sigma from the Monte-Carlo IMU replays
and draws of the modelled white and Gauss-Markov errors, which do not rely on this
model being right.
"""

from __future__ import annotations

import subprocess
from dataclasses import dataclass, replace

import numpy as np

from fprlog.jit import is_cached, njit, wait_until
from fprlog.model.joint import JointProblem, common_covariance, common_system
from fprlog.model.problem import BatchedMethods
from fprlog.model.uncertainty import ErrorModel

__all__ = ["ChannelNoise", "SegmentProcess", "Whitener", "noise_model", "ins_error_covariance",
           "GLSProblem", "crlb", "gls_covariance", "dense_covariance", "ESTIMATORS",
           "kernels_are_cached", "compile_kernels"]

#: the estimators ``fprlog calibrate --estimator`` offers
ESTIMATORS = ("output-error", "gls")

#: the INS error state: the model's initial-state order (:func:`fprlog.model.parameters.state_names`)
N_INS = 9


@dataclass
class ChannelNoise:
    """The white and Gauss-Markov noise of one output channel over all segments.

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
    """

    name: str
    rows: np.ndarray
    time: np.ndarray
    white_var: np.ndarray
    gm_sigma: np.ndarray
    gm_tau: float


@dataclass
class SegmentProcess:
    """The INS error state of one segment, as its rows see it (module docstring).

    Attributes
    ----------
    rows : ndarray of int (k,)
        Rows of the system in the segment, in time order.
    time : ndarray (k,)
        Their times (s).
    sens : ndarray (k, 9)
        ``M_i``: weighted residual per unit of the segment's initial state (NED velocity
        m/s, Euler angles rad, NED position m).
    cov : ndarray (k, 9, 9)
        ``C(t_i)``, the covariance of ``xi`` at each row (initial-state units squared),
        non-decreasing.
    """

    rows: np.ndarray
    time: np.ndarray
    sens: np.ndarray
    cov: np.ndarray


@njit(nogil=True, error_model="numpy")
def _ins_cov_kernel(t, gyro, accel, euler0, earth_rate, var):
    """Cumulative ``C(t_j)`` (n, 9, 9) at the IMU times (see :func:`ins_error_covariance`)."""
    n = t.size
    out = np.zeros((n, 9, 9))
    cr, sr = np.cos(euler0[0]), np.sin(euler0[0])
    cp, sp = np.cos(euler0[1]), np.sin(euler0[1])
    cy, sy = np.cos(euler0[2]), np.sin(euler0[2])
    C = np.array([[cp * cy, sr * sp * cy - cr * sy, cr * sp * cy + sr * sy],
                  [cp * sy, sr * sp * sy + cr * cy, cr * sp * sy - sr * cy],
                  [-sp, sr * cp, cr * cp]])
    # Euler-angle error of a psi-angle error at t0: E(roll, pitch) C0^T
    E = np.array([[1.0, sr * sp / cp, cr * sp / cp], [0.0, cr, -sr], [0.0, sr / cp, cr / cp]])
    T0 = np.zeros((9, 9))
    T0[0:3, 3:6] = np.eye(3)
    T0[3:6, 0:3] = E @ C.T
    T0[6:9, 6:9] = np.eye(3)
    Psi = T0.copy()                       # T0 Phi(t0, t) in the internal (psi, dv, dp) order
    acc = np.zeros((9, 9))
    G = np.zeros((9, 6))
    F = np.zeros((9, 9))
    for j in range(n):
        h_prev = t[j] - t[j - 1] if j > 0 else 0.0
        h_next = t[j + 1] - t[j] if j + 1 < n else 0.0
        w = 0.5 * (h_prev + h_next)          # the sample's integration weight
        G[0:3, 0:3] = C
        G[3:6, 3:6] = C
        A = Psi @ G
        for r in range(9):
            for c in range(9):
                s = 0.0
                for q in range(6):
                    s += A[r, q] * A[c, q] * var[q]
                acc[r, c] += w * w * s
        out[j] = acc
        if j + 1 == n:
            break
        h = h_next
        om = gyro[j] - C.T @ earth_rate
        fn = C @ accel[j]
        # Phi(t0, t + h) = Phi(t0, t) exp(-F h); F nilpotent (F^3 = 0)
        F[3, 1], F[3, 2] = fn[2], -fn[1]
        F[4, 0], F[4, 2] = -fn[2], fn[0]
        F[5, 0], F[5, 1] = fn[1], -fn[0]
        for r in range(3):
            F[6 + r, 3 + r] = 1.0
        step = np.eye(9) - F * h + (F @ F) * (0.5 * h * h)
        Psi = Psi @ step
        # C(t + h) = C(t) exp([om h x]) (Rodrigues)
        a = om * h
        th = np.sqrt(a[0] ** 2 + a[1] ** 2 + a[2] ** 2)
        K = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
        if th > 1e-12:
            R = np.eye(3) + (np.sin(th) / th) * K + ((1.0 - np.cos(th)) / (th * th)) * (K @ K)
        else:
            R = np.eye(3) + K
        C = C @ R
    return out


def ins_error_covariance(t: np.ndarray, gyro: np.ndarray, accel: np.ndarray,
                         euler0: np.ndarray, imu_sigma: np.ndarray, *,
                         earth_rate: np.ndarray | None = None) -> np.ndarray:
    """Covariance ``C(t_j)`` of the INS error state ``xi`` at the IMU sample times.

    ``xi(t) = int_t0^t T0 Phi(t0, s) G(s) w(s) ds`` (module docstring) with ``Phi`` the
    psi-angle error equations' transition matrix along the trajectory that the gyro
    integrates from ``euler0`` (exact for the piecewise-constant specific force:
    ``Phi(t0, s + h) = Phi(t0, s) exp(-F h)``, ``F^3 = 0``), ``T0`` the map from
    (psi, dv, dp) to the initial state's (velocity, Euler angles, position), and each
    IMU sample's noise (``imu_sigma`` per sample, as
    :meth:`fprlog.model.problem.OutputErrorProblem.imu_replays` adds it) entering over
    its trapezoid weight ``w_j``: ``C(t_j) = sum_{l <= j} w_l^2 A_l diag(sigma^2) A_l^T``.

    Parameters
    ----------
    t : ndarray (n,)
        IMU sample times (s), increasing.
    gyro, accel : ndarray (n, 3)
        Body rates (rad/s) and specific force (m/s^2), corrected as the model corrects
        them.
    euler0 : ndarray (3,)
        Roll, pitch, yaw (rad) at ``t[0]``.
    imu_sigma : ndarray (6,)
        Gyro (rad/s) and accelerometer (m/s^2) white-noise sigma per sample.
    earth_rate : ndarray (3,), optional
        Earth rate in NED (rad/s), removed from the gyro for the attitude; default 0.

    Returns
    -------
    ndarray (n, 9, 9)
        In the order NED velocity (m/s), Euler angles (rad), NED position (m).
    """
    er = np.zeros(3) if earth_rate is None else np.asarray(earth_rate, float)
    return _ins_cov_kernel(np.ascontiguousarray(t, float), np.ascontiguousarray(gyro, float),
                           np.ascontiguousarray(accel, float),
                           np.ascontiguousarray(euler0, float), er,
                           np.ascontiguousarray(np.asarray(imu_sigma, float) ** 2))


@njit(nogil=True, error_model="numpy")
def _gains(time, reset, M, dQ, gm, h, taus, white_var):
    """Fixed gains over the filter's row order: ``K`` (k, 9 + G), ``1 / sqrt(S)`` (k,) and the
    Gauss-Markov factors ``a`` (k, G)."""
    k = time.size
    ng = taus.size
    n = N_INS + ng
    K = np.zeros((k, n))
    sinv = np.zeros(k)
    a_out = np.ones((k, ng))
    P = np.zeros((n, n))
    a = np.ones(n)
    Hv = np.zeros(n)
    for i in range(k):
        dt = abs(time[i] - time[i - 1]) if i > 0 else np.inf
        for g in range(ng):
            a[N_INS + g] = np.exp(-dt / taus[g]) if taus[g] > 0 else 0.0
            a_out[i, g] = a[N_INS + g]
        if reset[i]:
            P[:N_INS, :] = 0.0
            P[:, :N_INS] = 0.0
        for r in range(n):
            for c in range(n):
                P[r, c] *= a[r] * a[c]
        for g in range(ng):
            P[N_INS + g, N_INS + g] += 1.0 - a[N_INS + g] ** 2
        P[:N_INS, :N_INS] += dQ[i]
        Hv[:] = 0.0
        Hv[:N_INS] = M[i]
        if gm[i] >= 0:
            Hv[N_INS + gm[i]] = h[i]
        PH = P @ Hv
        S = Hv @ PH + max(white_var[i], 1e-300)
        Kv = PH / S
        P = P - np.outer(Kv, PH)
        P = 0.5 * (P + P.T)
        K[i] = Kv
        sinv[i] = 1.0 / np.sqrt(S)
    return K, sinv, a_out


@njit(nogil=True, error_model="numpy")
def _apply(Y, K, sinv, a, reset, M, gm, h):
    """The normalised innovations of every column of ``Y`` (k, p) under fixed gains."""
    k, p = Y.shape
    n = K.shape[1]
    out = np.empty((k, p))
    x = np.zeros((n, p))
    for i in range(k):
        if reset[i]:
            x[:N_INS, :] = 0.0
        for g in range(n - N_INS):
            x[N_INS + g, :] *= a[i, g]
        for j in range(p):
            pred = 0.0
            for r in range(N_INS):
                pred += M[i, r] * x[r, j]
            if gm[i] >= 0:
                pred += h[i] * x[N_INS + gm[i], j]
            nu = Y[i, j] - pred
            for r in range(n):
                x[r, j] += K[i, r] * nu
            out[i, j] = nu * sinv[i]
    return out


class Whitener:
    """``Sigma^-1/2`` of the residual rows, all channels in one filter (module docstring).

    The filter runs over the segments in turn (each segment's rows in time order), so
    ``Sigma = L L^T`` is factored in that order. Rows in no channel (priors) pass
    through unchanged: their variance is one.

    Parameters
    ----------
    channels : list of ChannelNoise
    segments : list of SegmentProcess
        Disjoint, together the rows of the channels; in the order the filter takes them.
    m : int
        Rows of the system.
    """

    def __init__(self, channels: list[ChannelNoise], segments: list[SegmentProcess],
                 m: int) -> None:
        self.channels = list(channels)
        self.segments = list(segments)
        self.m = int(m)
        order = (np.concatenate([s.rows for s in self.segments]).astype(np.int64)
                 if self.segments else np.zeros(0, np.int64))
        in_ch = np.zeros(self.m, bool)
        for c in self.channels:
            in_ch[c.rows] = True
        if order.size != np.count_nonzero(in_ch) or not np.all(in_ch[order]):
            raise ValueError("the segments' rows are not the channels' rows")
        k = order.size
        pos = np.empty(self.m, np.int64)
        pos[order] = np.arange(k)
        self.order = order
        self._time = np.concatenate([s.time for s in self.segments]) if k else np.zeros(0)
        self._reset = np.zeros(k, np.bool_)
        self._M = np.zeros((k, N_INS))
        dQ = np.zeros((k, N_INS, N_INS))
        i0 = 0
        for s in self.segments:
            n = s.rows.size
            if n:
                self._reset[i0] = True
                self._M[i0:i0 + n] = s.sens
                dQ[i0:i0 + n] = np.diff(s.cov, axis=0, prepend=np.zeros((1, N_INS, N_INS)))
            i0 += n
        self._gm = np.full(k, -1, np.int64)
        self._h = np.zeros(k)
        self._white = np.ones(k)
        taus = []
        for c in self.channels:
            p = pos[c.rows]
            self._white[p] = c.white_var
            if c.gm_tau > 0 and np.any(np.asarray(c.gm_sigma) != 0):
                self._gm[p] = len(taus)
                self._h[p] = c.gm_sigma
                taus.append(float(c.gm_tau))
        self._taus = np.array(taus, float)
        self._K, self._sinv, self._a = _gains(self._time, self._reset, self._M, dQ, self._gm,
                                              self._h, self._taus, self._white)

    def apply(self, M: np.ndarray, *, overwrite: bool = False) -> np.ndarray:
        """``Sigma^-1/2 M`` for ``M`` (m,) or (m, p): rows whitened along axis 0.

        ``overwrite``: whiten a float ``M`` in place (no copy of it; the filtered rows
        are gathered before they are written back).
        """
        M = np.asarray(M, float)
        flat = M.ndim == 1
        M2 = M[:, None] if flat else M
        out = M2 if overwrite else M2.copy()
        if self.order.size:
            out[self.order] = _apply(np.ascontiguousarray(M2[self.order]), self._K, self._sinv,
                                     self._a, self._reset, self._M, self._gm, self._h)
        return out[:, 0] if flat else out

    def log_det(self) -> float:
        """``log det Sigma`` (the Gaussian likelihood's normaliser)."""
        return float(-2.0 * np.log(self._sinv).sum())

    def process_draws(self, k: int, rng: np.random.Generator) -> np.ndarray:
        """``k`` draws (k, m) of the modelled process part ``M_i xi(t_i)``."""
        out = np.zeros((k, self.m))
        for s in self.segments:
            xi = np.zeros((k, N_INS))
            prev = np.zeros((N_INS, N_INS))
            for i in range(s.rows.size):
                vals, vecs = np.linalg.eigh(s.cov[i] - prev)
                xi += rng.standard_normal((k, N_INS)) @ (vecs * np.sqrt(np.clip(vals, 0, None))).T
                prev = s.cov[i]
                out[:, s.rows[i]] = xi @ s.sens[i]
        return out


def dense_covariance(w: Whitener) -> np.ndarray:
    """The covariance ``Sigma`` (m, m) of ``w``'s model written out, O(m^2): for tests.

    ``delta_ij s_w,i^2 + [same channel] h_i h_j exp(-|t_i - t_j| / tau)
    + [same segment] M_i C(min(t_i, t_j)) M_j^T`` (``xi`` a random walk), one on the
    diagonal of rows in no channel.
    """
    out = np.eye(w.m)
    for c in w.channels:
        out[c.rows, c.rows] = c.white_var
        if c.gm_tau > 0:
            t = np.asarray(c.time, float)
            out[np.ix_(c.rows, c.rows)] += (np.outer(c.gm_sigma, c.gm_sigma)
                                            * np.exp(-np.abs(t[:, None] - t[None, :]) / c.gm_tau))
    for s in w.segments:
        n = s.rows.size
        i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
        first = np.where(s.time[i] <= s.time[j], i, j)   # the earlier row: C(min(t_i, t_j))
        block = np.einsum("ia,ijab,jb->ij", s.sens, s.cov[first], s.sens)
        out[np.ix_(s.rows, s.rows)] += block
    return out


def _used_times(problem: JointProblem) -> np.ndarray:
    """Time (s) of each used row."""
    use, _ = problem.used_rows()
    t = np.zeros(problem.n_residuals)
    for k, p in enumerate(problem.problems):
        rows = problem._rows[k]
        t[rows.start:rows.start + p.n_residuals] = p.row_times()
    return t[use]


def _corrected_imu(seg, values: dict[str, float]) -> tuple[np.ndarray, np.ndarray]:
    """The segment's gyro and accelerometer as the model uses them, ``(u - bias) / gain``
    per axis at the parameter ``values`` (:mod:`fprlog.model.parameters`): the trajectory
    the error state is linearised about (an uncorrected 0.01 rad/s bias turns the attitude
    by 0.3 rad in 30 s)."""
    out = []
    for kind, u in (("gyro", seg.gyro), ("accel", seg.accel)):
        b = np.array([values.get(f"{kind}_bias_{a}", 0.0) for a in "xyz"])
        g = np.array([values.get(f"{kind}_gain_{a}", 1.0) for a in "xyz"])
        out.append((np.asarray(u, float) - b) / g)
    return out[0], out[1]


def noise_model(problem: JointProblem, theta: np.ndarray, errors: ErrorModel, *,
                imu_sigma: np.ndarray | None = None, seed: int = 0,
                level_rounds: int = 3) -> Whitener:
    """The whitener of ``problem``'s used rows (:meth:`JointProblem.used_rows`) at ``theta``.

    The levels are the error model's (module docstring): the white remainder and the
    slow errors' levels as :func:`fprlog.model.uncertainty.parameter_covariance` finds
    them in the residuals (on the common parameters' system, every local parameter
    projected out); the INS error state from the IMU noise ``imu_sigma`` along each
    segment's trajectory at ``theta`` (:func:`ins_error_covariance`, the IMU corrected by
    ``theta``'s biases and gains), seen through the weighted Jacobian of the segment's
    initial state. Then, ``level_rounds`` times, each channel's own variances (white and
    Gauss-Markov) are scaled by the mean square of its normalised innovations of the
    residuals at ``theta`` (the filter-error method's estimate of the measurement noise
    from the innovations, Jategaonkar 2015, sec. 5.6; factor clipped to 1e-3..1e3), so
    that the whitened residuals approach unit mean square per channel; the INS error
    state, shared by the channels, keeps the IMU's level.

    Parameters
    ----------
    problem : JointProblem
        Navigation form (its local states are NED velocity, Euler angles, NED position).
    theta : ndarray (n_params,)
    errors : ErrorModel
        :meth:`JointProblem.error_model` at ``theta`` (used rows, robust weights).
    imu_sigma : ndarray (6,), optional
        Gyro (rad/s) and accelerometer (m/s^2) white-noise sigma per sample, as the
        replays in ``errors`` used; default each segment's own
        (:meth:`fprlog.model.problem.OutputErrorProblem.imu_noise_sigma`).
    seed : int
        Of the level estimate's Monte-Carlo draws.
    level_rounds : int
        Rounds of the channels' levels from the innovations (0: the error model's levels).
    """
    if problem.local[:N_INS] != ["seg0.vel_n", "seg0.vel_e", "seg0.vel_d", "seg0.roll",
                                 "seg0.pitch", "seg0.yaw", "seg0.pos_n", "seg0.pos_e",
                                 "seg0.pos_d"]:
        raise ValueError("the filter-error noise model needs the navigation form's states")
    _, r, slices, _ = common_system(problem, theta)
    # the identifiability stage's last covariance when it had the same system and errors
    cov, _, _ = common_covariance(problem, theta, errors, seed=seed)
    scale = {lv.name: lv.scale for lv in cov.markov_levels}
    t = _used_times(problem)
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
        channels.append(ChannelNoise(name, rows, t[rows], white[rows], h[rows], tau))
    Jw, _, _ = problem.weighted_system(theta)
    nc = problem.n_common
    x = np.asarray(theta, float)
    in_ch = np.zeros(m, bool)
    for c in channels:
        in_ch[c.rows] = True
    segments = []
    for k, (p, rs, block) in enumerate(zip(problem.problems, Jw.rows, Jw.blocks)):
        rows = np.arange(rs.start, rs.stop)
        keep = in_ch[rows]
        rows, sens = rows[keep], block[keep, nc:nc + N_INS]
        order = np.argsort(t[rows], kind="stable")
        rows, sens = rows[order], sens[order]
        seg = p.segments[0]
        i0 = nc + k * problem.n_local
        sig = p.imu_noise_sigma() if imu_sigma is None else np.asarray(imu_sigma, float)
        gyro, accel = _corrected_imu(seg, p.full_parameters(problem.segment_theta(x[None], k)[0]))
        C = ins_error_covariance(seg.t, gyro, accel, x[i0 + 3:i0 + 6], sig,
                                 earth_rate=seg.earth_rate_ned)
        # C at each row: the samples up to the row's time
        j = np.clip(np.searchsorted(seg.t, t[rows], side="right") - 1, 0, seg.t.size - 1)
        segments.append(SegmentProcess(rows, t[rows], np.ascontiguousarray(sens), C[j]))
    w = Whitener(channels, segments, m)
    for _ in range(level_rounds):
        # the channel's levels from the innovations (Jategaonkar 2015, sec. 5.6): its
        # normalised innovations should have unit mean square
        z = w.apply(r)
        f = [float(np.clip(np.mean(z[c.rows] ** 2), 1e-3, 1e3)) for c in channels]
        channels = [replace(c, white_var=c.white_var * fc, gm_sigma=c.gm_sigma * np.sqrt(fc))
                    for c, fc in zip(channels, f)]
        w = Whitener(channels, segments, m)
    return w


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
        # the used rows taken from the blocks: one dense (m_used, n) matrix, whitened in place
        J = self.problem.jacobian_blocks(theta).take_rows(self.use).toarray()
        return self.whitener.apply(J, overwrite=True)

    def residuals_and_jacobian(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Whitened residuals and Jacobian (central differences), dense."""
        r, J = self.problem.raw_residuals_and_blocks(theta)
        w = self.problem.row_weight
        Jw = J.scale_rows(w).take_rows(self.use).toarray()
        return (self.whitener.apply(r[self.use] * w[self.use]),
                self.whitener.apply(Jw, overwrite=True))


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
    replays (``process``: the IMU noise through the nonlinear model, which does not
    rely on the whitener's linearised INS error state) and over as many draws of the
    modelled white and Gauss-Markov errors (``output``); 100 replays give each sigma to
    about 7 %.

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


def kernels_are_cached() -> bool:
    """Whether the whitening's loops (the INS error covariance, the filter's gains and its
    innovations) are compiled here or in the on-disk cache."""
    return all(bool(f.signatures) or is_cached(f) for f in (_ins_cov_kernel, _gains, _apply))


def compile_kernels(elsewhere: list[subprocess.Popen] | None = None) -> None:
    """Compile (or load) the whitening's loops for the argument types
    :func:`ins_error_covariance` and :class:`Whitener` pass them, by whitening a channel of
    four rows; with ``elsewhere`` (children
    compiling them: :func:`fprlog.jit.compile_elsewhere`), wait until they are in the
    cache first, so that a first run compiles them on the other core during the fit."""
    wait_until(elsewhere, kernels_are_cached)
    if _ins_cov_kernel.signatures and _gains.signatures and _apply.signatures:
        return
    n = 4
    t = np.arange(n, dtype=float)
    ins_error_covariance(t, np.zeros((n, 3)), np.zeros((n, 3)), np.zeros(3), np.ones(6))
    c = ChannelNoise("c", np.arange(n), t, np.ones(n), np.ones(n), 1.0)
    s = SegmentProcess(np.arange(n), t, np.ones((n, N_INS)),
                       np.arange(1.0, n + 1)[:, None, None] * np.eye(N_INS))
    Whitener([c], [s], n).apply(np.ones(n))
