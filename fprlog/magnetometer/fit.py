"""The attitude-aided compass fit: soft iron, hard iron and motor interference.

Model, per compass and sample ``i`` (mGauss, body FRD axes)::

    y_i = A h_i + b + c u_i + G_i psi_i + e_i,        h_i = C_bn(attitude_i) m_n

with ``m_n`` the reference field (:mod:`fprlog.magnetometer.reference`), ``A`` symmetric
(soft iron and scale, 6 parameters), ``b`` the hard iron (3), ``c`` the motor
interference per unit of the load ``u`` (throttle 0..1 or current in A, 3), ``e_i`` the
compass's white noise, and ``G_i psi_i`` what the attitude's error makes of the field: the
true attitude is the given one turned by a small rotation ``psi`` of the NED frame (north,
east, down: two tilts and the heading), ``C_true = (I - [psi x]) C_given`` body to NED, so
``h_true = h_i + G_i psi_i`` with ``G_i = -A C_bn [m_n x]`` (:func:`attitude_jacobian`).
Given the attitude, the model is linear in ``theta = (A, b, c)``: MagFit's WMM fit
(pymavlink ``tools/magfit_WMM.py``, an optimiser over the same error with the field's yaw
from the compass itself) in linear form, with the attitude's error modelled instead of
ignored.

The attitude is a reconstruction, one per segment: the output-error model integrates the
IMU from each segment's fitted initial state, so its error is the initial one, constant in
the NED frame, plus what the gyro's residual error integrates to, which grows with time.
It is modelled so: ``psi`` drawn afresh at each segment's start (1-sigma ``s_k`` per
axis), then a random walk (its growth over 30 s, ``w``). Then ``theta`` and ``psi`` form one
linear state-space model, and a Kalman filter over the samples (``theta`` constant)
gives at the last sample the generalised least-squares estimate of ``theta`` under that
error and its covariance (for constant states the filtered estimate at the end uses every
sample: Maybeck 1979, ch. 5). The samples are first averaged in blocks of :data:`BLOCK_S`
(exact for a linear model; the attitude error hardly moves within a block), the blocks'
white noise taken from their residuals (:func:`fprlog.noise.white_noise_sigma`, third
differences). The levels are those that maximise the filter's likelihood (the innovations'
Gaussian log-likelihood), axis by axis over the grids :data:`TILT_LEVELS` and
:data:`HEADING_LEVELS` (factors of the prior, ``fprlog.model.problem.ATTITUDE_ERROR``)
and :data:`WALK_DEG_30S`.

Uncertainty. The filter's covariance trusts that error model; the reported 1-sigma is the
larger of it and the delete-one-segment jackknife over the segments (Efron 1982), which
trusts nothing but the segments' independence (:attr:`CompassFit.sigma_segments`), plus the
share of the IMU calibration's gyro uncertainty, which every segment's reconstruction
carries alike (a consider parameter, :func:`_consider`).

Identifiability, the project's rule (:data:`fprlog.calibrate.identify.REL_SIGMA_MAX`): a
parameter is identifiable when its 1-sigma is at most 0.1 of its range
(:data:`RANGES`), and the load's coefficients only where the load varies. A soft-iron or
motor parameter that fails is held at nominal (1 on the diagonal, 0 off it and for the
motor) and the fit redone; a hard-iron component whose soft-iron partner is held stays
free as the *effective* hard iron at the flight's attitudes (a fixed wing flying level
sees ``A_zz m_down + b_z`` as one number: holding ``A_zz`` at 1 puts its error into
``b_z``, which still corrects the field at those attitudes).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from fprlog.jit import is_cached, njit, wait_until
from fprlog.noise import white_noise_sigma
from fprlog.rotations import euler2dcm

__all__ = ["MAG_PARAMS", "RANGES", "NOMINAL", "MIN_LOAD_STD", "FLY_HINTS", "BLOCK_S",
           "TILT_LEVELS", "HEADING_LEVELS", "WALK_DEG_30S",
           "CompassFit", "fit_compass", "plain_fit", "design_matrix", "unpack", "pack",
           "correct", "heading_deg", "field_body", "attitude_jacobian", "gyro_regressors"]

#: parameter names, in the order of theta
MAG_PARAMS = ("soft_iron_xx", "soft_iron_yy", "soft_iron_zz", "soft_iron_xy", "soft_iron_xz",
              "soft_iron_yz", "hard_iron_x", "hard_iron_y", "hard_iron_z",
              "motor_x", "motor_y", "motor_z")
#: half-width of each parameter's range (the identifiability rule's scale): soft iron
#: +-0.2 (MagFit's and ArduPilot's accepted diagonals 0.8..1.2 and off-diagonals
#: +-0.2); hard iron 500 mGauss (twice the Earth's field); motor interference 500 mGauss
#: at full throttle, or 25 mGauss per ampere (a 20 A hover)
RANGES = {**{n: 0.2 for n in MAG_PARAMS[:6]}, **{n: 500.0 for n in MAG_PARAMS[6:9]},
          "motor_throttle": 500.0, "motor_current": 25.0}
#: the samples are averaged in blocks of this length (s) before the filter
BLOCK_S = 0.5
#: at most this many blocks enter the filter (longer flights get longer blocks)
MAX_BLOCKS = 2400
#: the log-likelihood leaves out the first blocks, where theta is still diffuse (the same
#: number whatever the parameters, so that likelihoods of both models compare)
LL_SKIP = 80
#: the factors of the prior attitude error tried for the tilt and the heading
TILT_LEVELS = (0.25, 0.5, 1.0, 2.0, 4.0)
HEADING_LEVELS = (0.125, 0.25, 0.5, 1.0, 2.0)
#: the random walk's growth over 30 s tried (deg): MEMS gyro noise integrates to a few
#: hundredths, a residual gyro bias of 1e-4 rad/s to 0.17
WALK_DEG_30S = (0.02, 0.05, 0.1, 0.2, 0.4)
#: a load steadier than this (standard deviation: throttle 0..1, current A) is taken as
#: constant, its coefficients held; above it the 1-sigma rule decides
MIN_LOAD_STD = {"throttle": 0.005, "current": 0.2}
NOMINAL = dict(zip(MAG_PARAMS, (1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0, 0, 0, 0, 0, 0)))
#: what to fly to identify a parameter
FLY_HINTS = {
    "soft_iron_zz": "banked turns and climbs/descents that tilt the compass (a fixed wing "
                    "flying level sees the z axis at one field value)",
    "soft_iron_xz": "banks and pitch changes on several headings",
    "soft_iron_yz": "banks and pitch changes on several headings",
    "soft_iron_xx": "full turns (every heading)",
    "soft_iron_yy": "full turns (every heading)",
    "soft_iron_xy": "full turns (every heading)",
    "hard_iron_z": "banked turns and climbs/descents that tilt the compass",
    "motor": "throttle changes (climbs, descents, speed changes) on several headings",
}
_AX = "xyz"
#: pairs a held soft-iron parameter leaves effective in the hard iron
_PARTNER = {"soft_iron_xx": "hard_iron_x", "soft_iron_yy": "hard_iron_y",
            "soft_iron_zz": "hard_iron_z"}


def unpack(theta: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(A (3, 3), b (3,), c (3,))`` from theta (:data:`MAG_PARAMS` order)."""
    t = np.asarray(theta, float)
    xx, yy, zz, xy, xz, yz = t[:6]
    A = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
    return A, t[6:9].copy(), t[9:12].copy()


def pack(A: np.ndarray, b: np.ndarray, c: np.ndarray | None = None) -> np.ndarray:
    """theta from ``A`` (symmetrised), ``b`` and ``c`` (zero when None)."""
    S = 0.5 * (np.asarray(A, float) + np.asarray(A, float).T)
    return np.array([S[0, 0], S[1, 1], S[2, 2], S[0, 1], S[0, 2], S[1, 2], *b,
                     *(np.zeros(3) if c is None else c)], float)


def field_body(euler: np.ndarray, m_ned: np.ndarray) -> np.ndarray:
    """``h = C_bn m_n`` (n, 3): the reference field in body axes at each attitude."""
    return np.einsum("nji,j->ni", euler2dcm(euler), np.asarray(m_ned, float))


def attitude_jacobian(euler: np.ndarray, m_ned: np.ndarray) -> np.ndarray:
    """``dh/dpsi`` (n, 3, 3): the body field's change for a small rotation ``psi`` (rad) of
    the NED frame (north, east, down), ``C_true = (I - [psi x]) C``:
    ``dh = C^T (psi x m) = -C^T [m x] psi`` (C body to NED)."""
    m = np.asarray(m_ned, float)
    mx = np.array([[0.0, -m[2], m[1]], [m[2], 0.0, -m[0]], [-m[1], m[0], 0.0]])
    return -np.einsum("nji,jk->nik", euler2dcm(euler), mx)


def design_matrix(h: np.ndarray, u: np.ndarray | None) -> np.ndarray:
    """The regressors (n, 3, 12) of ``y_i = A h_i + b + c u_i`` in :data:`MAG_PARAMS` order."""
    n = h.shape[0]
    X = np.zeros((n, 3, 12))
    hx, hy, hz = h[:, 0], h[:, 1], h[:, 2]
    X[:, 0, 0], X[:, 1, 1], X[:, 2, 2] = hx, hy, hz
    X[:, 0, 3], X[:, 1, 3] = hy, hx
    X[:, 0, 4], X[:, 2, 4] = hz, hx
    X[:, 1, 5], X[:, 2, 5] = hz, hy
    for k in range(3):
        X[:, k, 6 + k] = 1.0
        if u is not None:
            X[:, k, 9 + k] = u
    return X


def correct(y: np.ndarray, theta: np.ndarray, u: np.ndarray | None) -> np.ndarray:
    """The corrected field ``A^-1 (y - b - c u)`` (n, 3, mGauss)."""
    A, b, c = unpack(theta)
    r = np.asarray(y, float) - b
    if u is not None:
        r = r - np.outer(u, c)
    return np.linalg.solve(A, r.T).T


def heading_deg(field_b: np.ndarray, euler: np.ndarray, declination_deg: float) -> np.ndarray:
    """True heading (deg) from a body field and the roll and pitch: the field levelled,
    ``psi = atan2(-H_y, H_x) + declination``."""
    e = np.atleast_2d(np.asarray(euler, float)).copy()
    e[:, 2] = 0.0
    lev = np.einsum("nij,nj->ni", euler2dcm(e), field_b)
    return np.degrees(np.arctan2(-lev[:, 1], lev[:, 0])) + declination_deg



@dataclass
class CompassFit:
    """One compass's fit.

    Attributes
    ----------
    theta : ndarray (12,)
        :data:`MAG_PARAMS` (1, mGauss, mGauss per load unit); held ones at nominal.
    covariance : ndarray (12, 12)
        The filter's covariance of theta (zero rows and columns for held parameters).
    sigma_noise, sigma_attitude, sigma_segments, sigma_gyro : ndarray (12,)
        The 1-sigma from the compass's white noise alone, the filter's total (noise and
        attitude error), the delete-one-segment jackknife (NaN with fewer than four
        segments), and the IMU calibration's own gyro uncertainty, which every segment's
        reconstruction shares (:func:`_consider`; zero without rates).
    identifiable : dict of str -> bool
    reasons : dict of str -> str
    held : tuple of str
        The parameters held at nominal (:data:`NOMINAL`) in the final fit. A parameter that
        passes the rule in the filter but fails it by the delete-one-segment jackknife
        stays estimated: not identifiable, yet not held (its value is not nominal).
    effective : list of str
        Hard-iron components fitted as effective values (their soft-iron partner held).
    noise_mgauss : float
        The compass's white noise (per axis, per sample).
    attitude_sigma_rad : ndarray (3,)
        The attitude error's level found at a segment's start (tilt north, tilt east,
        heading; rad).
    attitude_level : tuple of float
        Its factors of the prior (tilt, heading) and the random walk's growth over 30 s
        (deg).
    load : str or None
        ``"throttle"``, ``"current"`` or None (no load in the log: no motor parameters).
    segments : int
        Independent attitude segments.
    residual : ndarray (n, 3)
        ``y - A h - b - c u`` at the samples (mGauss; the attitude error's share included).
    loglik : float
        The filter's log-likelihood at the levels found (over the blocks).
    blocks : int
        Blocks in the filter.
    """

    theta: np.ndarray
    covariance: np.ndarray
    sigma_noise: np.ndarray
    sigma_attitude: np.ndarray
    sigma_segments: np.ndarray
    sigma_gyro: np.ndarray
    identifiable: dict[str, bool]
    reasons: dict[str, str]
    effective: list[str]
    noise_mgauss: float
    attitude_sigma_rad: np.ndarray
    attitude_level: tuple[float, float, float]
    load: str | None
    segments: int
    residual: np.ndarray = field(repr=False, default_factory=lambda: np.zeros((0, 3)))
    loglik: float = float("nan")
    blocks: int = 0
    held: tuple[str, ...] = ()

    @property
    def sigma(self) -> np.ndarray:
        """The reported 1-sigma: the larger of the filter's and the jackknife's, with the
        gyro calibration's share added."""
        return np.sqrt(np.fmax(self.sigma_attitude, np.nan_to_num(self.sigma_segments)) ** 2
                       + self.sigma_gyro ** 2)

    def names(self) -> list[str]:
        """The parameters this fit reports (no motor parameters without a load)."""
        return list(MAG_PARAMS if self.load else MAG_PARAMS[:9])


@dataclass
class _Blocks:
    """Block averages: regressors X (m, 3, 12), field y (m, 3), attitude sensitivity
    G (m, 3, 3), time t (m,), segment of each block, samples per block."""

    X: np.ndarray
    y: np.ndarray
    G: np.ndarray
    t: np.ndarray
    segment: np.ndarray
    per_block: int


def _blocks(t, y, X, G, segment) -> _Blocks:
    """Average consecutive samples of one segment in blocks of :data:`BLOCK_S`."""
    dt = float(np.median(np.diff(t)))
    k = max(1, int(round(BLOCK_S / dt)), int(np.ceil(t.size / MAX_BLOCKS)))
    out = {n: [] for n in ("X", "y", "G", "t", "s")}
    edges = np.flatnonzero(np.diff(segment)) + 1
    for a, b in zip(np.r_[0, edges], np.r_[edges, t.size]):
        m = (b - a) // k
        if m == 0:
            continue
        sl = slice(a, a + m * k)
        out["X"].append(X[sl].reshape(m, k, 3, -1).mean(axis=1))
        out["y"].append(y[sl].reshape(m, k, 3).mean(axis=1))
        out["G"].append(G[sl].reshape(m, k, 3, 3).mean(axis=1))
        out["t"].append(t[sl].reshape(m, k).mean(axis=1))
        out["s"].append(np.full(m, segment[a]))
    return _Blocks(np.concatenate(out["X"]), np.concatenate(out["y"]),
                   np.concatenate(out["G"]), np.concatenate(out["t"]),
                   np.concatenate(out["s"]), k)


def _kalman(B: _Blocks, keep: np.ndarray, x0: np.ndarray, p0: np.ndarray, R: np.ndarray,
            s_att: np.ndarray, walk: float) -> tuple[np.ndarray, np.ndarray, float]:
    """The filter over the blocks ``keep``: theta's estimate and covariance at the end,
    and the innovations' log-likelihood (the first blocks, where theta is still diffuse,
    left out). ``s_att`` (3,): the attitude error's 1-sigma at a segment's start (rad);
    ``walk``: its random walk's variance per second (rad^2/s). The loop is
    :func:`_kalman_loop` (numba, cached): the filter runs dozens of times per compass (the
    level search, the consider parameters, the delete-one-segment jackknife)."""
    X = np.ascontiguousarray(B.X, dtype=np.float64)
    return _kalman_loop(X, np.ascontiguousarray(B.G, dtype=np.float64),
                        np.ascontiguousarray(B.y, dtype=np.float64),
                        np.ascontiguousarray(B.t, dtype=np.float64),
                        np.ascontiguousarray(B.segment, dtype=np.float64),
                        np.flatnonzero(keep).astype(np.int64),
                        np.ascontiguousarray(x0, dtype=np.float64),
                        np.ascontiguousarray(p0, dtype=np.float64),
                        np.ascontiguousarray(R, dtype=np.float64),
                        np.ascontiguousarray(np.diag(np.asarray(s_att, float) ** 2)),
                        float(walk), int(LL_SKIP))


@njit(nogil=True)
def _kalman_loop(X, G, y, t, seg, idx, x0, p0, R, Q, walk, ll_skip):
    """:func:`_kalman`'s loop: state theta (p) and the three attitude-error angles, reset at
    each segment's first block; Joseph-form update."""
    p = x0.size
    n = p + 3
    z = np.zeros(n)
    z[:p] = x0
    P = np.zeros((n, n))
    for a in range(p):
        P[a, a] = p0[a] ** 2
    eye = np.eye(n)
    H = np.zeros((3, n))
    Ht = np.zeros((n, 3))
    ll = 0.0
    prev_t, prev_s = 0.0, 0.0
    for j in range(idx.size):
        i = idx[j]
        if j == 0 or seg[i] != prev_s:
            z[p:] = 0.0
            P[p:, :] = 0.0
            P[:, p:] = 0.0
            P[p:, p:] = Q
        else:
            for a in range(3):
                P[p + a, p + a] += walk * (t[i] - prev_t)
        prev_t, prev_s = t[i], seg[i]
        H[:, :p] = X[i]
        H[:, p:] = G[i]
        Ht[:, :] = H.T
        PHt = P @ Ht
        S = H @ PHt + R
        v = y[i] - H @ z
        Si = np.linalg.inv(S)
        K = PHt @ Si
        z = z + K @ v
        IKH = eye - K @ H
        P = IKH @ P @ np.ascontiguousarray(IKH.T) + K @ R @ np.ascontiguousarray(K.T)
        if j >= ll_skip:
            ll -= 0.5 * (v @ Si @ v + np.log(np.linalg.det(S)))
    return z[:p].copy(), P[:p, :p].copy(), ll


def gyro_regressors(t: np.ndarray, euler: np.ndarray, gyro: np.ndarray,
                    segment: np.ndarray) -> np.ndarray:
    """How a residual gyro error turns the attitude (n, 3, 6): the NED-frame rotation error
    ``psi`` of a reconstruction integrated from each segment's start grows as
    ``d psi/dt = C db + C diag(omega) dk`` (C body to NED) for a gyro bias
    error ``db`` (rad/s) and gain error ``dk`` (1) (Titterton & Weston 2004, sec. 11.2.2,
    the attitude error equation without the Earth's rate), so
    ``psi(t) = psi_0 + [int C dt, int C diag(omega) dt] [db, dk]``, the integrals
    (trapezoidal) restarting at each segment; ``psi_0`` is the segment's own."""
    C = euler2dcm(euler)
    w = np.asarray(gyro, float)
    Ck = C * w[:, None, :]
    dt = np.diff(t)[:, None, None]
    same = (np.diff(segment) == 0)[:, None, None]
    inc = np.concatenate([0.5 * (C[1:] + C[:-1]) * dt * same,
                          0.5 * (Ck[1:] + Ck[:-1]) * dt * same], axis=2)
    cum = np.concatenate([np.zeros((1, 3, 6)), np.cumsum(inc, axis=0)])
    start = np.r_[0, np.flatnonzero(np.diff(segment)) + 1]
    first = np.repeat(start, np.diff(np.r_[start, t.size]))
    return cum - cum[first]


def _consider(t, Bf: "_Blocks", G, J, seg, x0, p0, R, s_att, walk, gyro_sigma) -> np.ndarray:
    """The covariance of theta (its free part, ``Bf``'s columns) due to the IMU
    calibration's gyro uncertainty, which every segment's reconstruction shares (a consider
    parameter: Maine & Iliff, NASA RP-1168, 1986, sec. 5.3): the filter is linear in the
    data, so a gyro error ``g_k`` moves theta by the filter's estimate from the data
    ``G J_k`` alone (zero prior mean); ``sum_k (dtheta/dg_k)^2 sigma_k^2``. Zero without
    rates or sigmas."""
    nf = Bf.X.shape[2]
    if J is None or gyro_sigma is None:
        return np.zeros((nf, nf))
    GJ = np.einsum("nij,njk->nik", G, J)
    D = np.zeros((nf, J.shape[2]))
    for k in range(J.shape[2]):
        yk = _blocks(t, GJ[:, :, k], np.zeros((t.size, 3, 1)), G, seg).y
        Bk = _Blocks(Bf.X, yk, Bf.G, Bf.t, Bf.segment, Bf.per_block)
        D[:, k] = _kalman(Bk, np.ones(Bk.t.size, bool), np.zeros(nf), p0, R, s_att, walk)[0]
    sg = np.asarray(gyro_sigma, float)
    return (D * sg ** 2) @ D.T


def _walk(deg_30s: float) -> float:
    """A random walk's variance per second (rad^2/s) from its growth over 30 s (deg)."""
    return float(np.radians(deg_30s) ** 2 / 30.0)


def _levels(B: _Blocks, x0, p0, R, s_prior):
    """The attitude error's levels of greatest likelihood, one grid at a time (tilt,
    heading, walk; two sweeps): (factors and walk in deg per 30 s, s_att, walk, theta, P)."""
    every = np.ones(B.t.size, bool)
    grids = (TILT_LEVELS, HEADING_LEVELS, WALK_DEG_30S)
    cur = [1.0, 0.5, WALK_DEG_30S[1]]
    seen: dict[tuple, tuple] = {}

    def run(c):
        key = tuple(c)
        if key not in seen:
            s_att = s_prior * np.array([c[0], c[0], c[1]])
            seen[key] = (s_att, _walk(c[2]), *_kalman(B, every, x0, p0, R, s_att, _walk(c[2])))
        return seen[key]

    for _ in range(2):
        for k, grid in enumerate(grids):
            lls = []
            for v in grid:
                c = list(cur)
                c[k] = v
                lls.append((run(c)[4], v))
            cur[k] = max(lls)[1]
    s_att, walk, th, P, ll = run(cur)
    return tuple(cur), s_att, walk, th, P, ll


def plain_fit(y: np.ndarray, euler: np.ndarray, m_ned: np.ndarray,
              load: np.ndarray | None = None) -> np.ndarray:
    """Ordinary least squares of ``y = A C_bn m_n + b + c u`` (theta, :data:`MAG_PARAMS`;
    zero motor terms without a load): every sample and axis weighted alike, the attitude
    taken as exact, as MagFit fits the WMM field."""
    X = design_matrix(field_body(euler, m_ned), load)
    cols = 12 if load is not None else 9
    sol, *_ = np.linalg.lstsq(X[:, :, :cols].reshape(-1, cols), np.asarray(y, float).reshape(-1),
                              rcond=None)
    theta = np.zeros(12)
    theta[:cols] = sol
    return theta


def fit_compass(time: np.ndarray, y: np.ndarray, euler: np.ndarray, m_ned: np.ndarray,
                load: np.ndarray | None = None, load_kind: str | None = None, *,
                segment: np.ndarray | None = None, attitude_sigma: Sequence[float],
                gyro: np.ndarray | None = None, gyro_sigma: Sequence[float] | None = None,
                held: Sequence[str] = (),
                rel_sigma_max: float = 0.1,
                min_load_std: float | None = None) -> CompassFit:
    """Fit ``y = A C_bn m_n + b + c u`` to one compass's samples (see the module).

    Parameters
    ----------
    time : ndarray (n,)
        Sample times (s), increasing.
    y : ndarray (n, 3)
        Raw field (mGauss, body axes), screened (:mod:`fprlog.magnetometer.samples`).
    euler : ndarray (n, 3)
        Attitude at the sample times (rad, roll, pitch, yaw).
    m_ned : ndarray (3,)
        Reference field (mGauss, NED).
    load, load_kind : ndarray (n,) or None, {"throttle", "current"} or None
        The motor load at the sample times (throttle 0..1 or current A).
    segment : ndarray of int (n,), optional
        The attitude reconstruction each sample's attitude comes from (its error is
        independent between them); default one for all.
    attitude_sigma : sequence of 3 floats
        Prior attitude error at a segment's start: the tilts about north and east and the
        heading (rad).
    gyro, gyro_sigma : ndarray (n, 3), sequence of 6 floats, optional
        The body rates at the sample times (rad/s), and the 1-sigma of the IMU
        calibration's gyro bias x y z (rad/s) and gain x y z (1): what the residual gyro
        error, common to every segment, makes of the attitude (:func:`gyro_regressors`)
        enters the covariance as a consider parameter (:func:`_consider`).
    held : sequence of str
        Parameters held at nominal from the start.
    rel_sigma_max : float
        The identifiability rule's limit (1-sigma over range).
    min_load_std : float, optional
        A load whose standard deviation is below this cannot give the motor parameters;
        default :data:`MIN_LOAD_STD`.

    Returns
    -------
    CompassFit

    Raises
    ------
    ValueError
        Fewer than 50 samples.
    """
    t = np.asarray(time, float)
    y = np.asarray(y, float)
    u = None if load is None else np.asarray(load, float)
    seg = np.zeros(t.size, int) if segment is None else np.asarray(segment, int)
    if t.size < 50:
        raise ValueError(f"{t.size} compass samples: at least 50 are needed for a fit")
    X = design_matrix(field_body(euler, m_ned), u)
    dh = attitude_jacobian(euler, m_ned)
    J = gyro_regressors(t, euler, gyro, seg) if gyro is not None else None
    s_prior = np.asarray(attitude_sigma, float)
    s_w = float(max(np.median(white_noise_sigma(y, order=3)), 0.05))
    reasons: dict[str, str] = {}
    free = np.ones(12, bool)
    if u is None:
        free[9:] = False
    else:
        lim = min_load_std if min_load_std is not None else MIN_LOAD_STD[load_kind]
        spread = float(np.std(u))
        if spread < lim:
            free[9:] = False
            unit = "" if load_kind == "throttle" else " A"
            for k in range(3):
                reasons[f"motor_{_AX[k]}"] = (
                    f"the {load_kind} hardly changed (standard deviation {spread:.3g}{unit}, "
                    f"at least {lim:g}{unit} needed): its effect cannot be told from the hard "
                    "iron; held at 0")
    for name in held:
        free[MAG_PARAMS.index(name)] = False
    motor_range = RANGES["motor_throttle" if load_kind == "throttle" else "motor_current"]
    rng_ = {n: (motor_range if n.startswith("motor") else RANGES[n]) for n in MAG_PARAMS}
    span = np.array([rng_[n] for n in MAG_PARAMS])
    nominal = np.array([NOMINAL[n] for n in MAG_PARAMS], float)
    effective: list[str] = []
    A0 = np.eye(3)
    for _round in range(6):
        G = np.einsum("ij,njk->nik", A0, dh)
        B = _blocks(t, y, X, G, seg)
        Xf = B.X[:, :, free]
        yf = B.y - np.einsum("nij,j->ni", B.X[:, :, ~free], nominal[~free])
        Bf = _Blocks(Xf, yf, B.G, B.t, B.segment, B.per_block)
        everything = np.ones(B.t.size, bool)
        # the blocks' white noise, from a first pass's residuals
        R = np.eye(3) * s_w ** 2 / B.per_block
        x0 = nominal[free]
        p0 = 10.0 * span[free]
        th, _, _ = _kalman(Bf, everything, x0, p0, R, s_prior, _walk(WALK_DEG_30S[1]))
        rb = Bf.y - np.einsum("nij,j->ni", Bf.X, th)
        R = np.diag(np.maximum(white_noise_sigma(rb, order=3), 1e-3) ** 2)
        level, s_att, walk, th, P, loglik = _levels(Bf, x0, p0, R, s_prior)
        theta = nominal.copy()
        theta[free] = th
        A0 = unpack(theta)[0]
        cons = _consider(t, Bf, G, J, seg, x0, p0, R, s_att, walk, gyro_sigma)
        sig = np.zeros(12)
        sig[free] = np.sqrt(np.clip(np.diag(P + cons), 0.0, None))
        idx = np.flatnonzero(free)
        fail = [MAG_PARAMS[i] for i in idx if sig[i] > rel_sigma_max * rng_[MAG_PARAMS[i]]]
        for p_ in fail:
            i = MAG_PARAMS.index(p_)
            reasons[p_] = (f"1-sigma {sig[i]:.3g} is {sig[i] / rng_[p_]:.2g} x its range "
                           f"(+-{rng_[p_]:g}; limit {rel_sigma_max:g})")
        to_hold = [p_ for p_ in fail if not p_.startswith("hard_iron")]
        if not to_hold:
            hard_fail = [p_ for p_ in fail if p_.startswith("hard_iron")]
            to_hold = [k for k, v in _PARTNER.items()
                       if v in hard_fail and free[MAG_PARAMS.index(k)]]
        if not to_hold:
            break
        for p_ in to_hold:
            free[MAG_PARAMS.index(p_)] = False
            reasons[p_] = reasons.get(p_, "") + "; held at nominal"
            if p_ in _PARTNER and _PARTNER[p_] not in effective:
                effective.append(_PARTNER[p_])
    cov = np.zeros((12, 12))
    cov[np.ix_(idx, idx)] = P + cons
    # the white noise's share alone: the filter with no attitude error
    _, P_w, _ = _kalman(Bf, everything, x0, p0, R, np.full(3, 1e-9), 0.0)
    s_noise = np.zeros(12)
    s_noise[idx] = np.sqrt(np.clip(np.diag(P_w), 0.0, None))
    s_gyro = np.zeros(12)
    s_gyro[idx] = np.sqrt(np.clip(np.diag(cons), 0.0, None))
    # delete-one-segment jackknife
    segs = np.unique(Bf.segment)
    s_seg = np.full(12, np.nan)
    if segs.size >= 4:
        th_k = np.array([_kalman(Bf, Bf.segment != s_, x0, p0, R, s_att, walk)[0]
                         for s_ in segs])
        K = segs.size
        s_seg[idx] = np.sqrt((K - 1) / K * np.sum((th_k - th_k.mean(axis=0)) ** 2, axis=0))
    total = np.sqrt(np.fmax(sig ** 2 - s_gyro ** 2, np.nan_to_num(s_seg) ** 2) + s_gyro ** 2)
    ident = {p_: bool(free[i]) and total[i] <= rel_sigma_max * rng_[p_]
             for i, p_ in enumerate(MAG_PARAMS)}
    for p_ in effective:
        if ident.get(p_):
            partner = next(k for k, v in _PARTNER.items() if v == p_)
            reasons[p_] = (f"effective value at this flight's attitudes: {partner} is held at 1, "
                           f"its error is in {p_}")
    for i, p_ in enumerate(MAG_PARAMS):
        if ident[p_] and p_ not in effective:
            reasons.pop(p_, None)
        elif free[i] and not ident[p_] and p_ not in reasons:
            reasons[p_] = (f"1-sigma {total[i]:.3g} (the spread over segments) is "
                           f"{total[i] / rng_[p_]:.2g} x its range (limit {rel_sigma_max:g})")
    resid = y - np.einsum("nij,j->ni", X, theta)
    return CompassFit(theta, cov, s_noise, np.sqrt(np.fmax(sig ** 2 - s_gyro ** 2, 0.0)),
                      s_seg, s_gyro, ident, reasons, effective, s_w, s_att, level,
                      load_kind if u is not None else None, int(segs.size), resid, loglik,
                      int(B.t.size),
                      tuple(p_ for i, p_ in enumerate(MAG_PARAMS) if not free[i]))


def kalman_is_cached() -> bool:
    """Whether the filter's loop is compiled here or in the on-disk cache."""
    return bool(_kalman_loop.signatures) or is_cached(_kalman_loop)


def compile_kalman(elsewhere=None) -> None:
    """Compile (or load) :func:`_kalman_loop` for its one signature, after waiting for a
    child compiling it (``elsewhere``, the children of :func:`fprlog.jit.compile_elsewhere`)."""
    from numba import types as t

    wait_until(elsewhere, kalman_is_cached)
    if not _kalman_loop.signatures:
        f1, f2, f3 = t.float64[::1], t.float64[:, ::1], t.float64[:, :, ::1]
        _kalman_loop.compile((f3, f3, f2, f1, f1, t.int64[::1], f1, f1, f2, f2, t.float64,
                              t.int64))
