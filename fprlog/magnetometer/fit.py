"""The attitude-aided compass fit: soft iron, hard iron and motor interference.

Model, per compass and sample ``i`` (mGauss, body FRD axes)::

    y_i = A h_i + b + c u_i + e_i,        h_i = C_bn(attitude_i) m_n

with ``m_n`` the reference field (:mod:`fprlog.magnetometer.reference`), ``A`` symmetric
(soft iron and scale, 6 parameters), ``b`` the hard iron (3), ``c`` the motor
interference per unit of the load ``u`` (throttle 0..1 or current in A, 3) and ``e_i`` the
sensor's white noise plus what the attitude's error makes of the field. Given the
attitude, ``y`` is linear in ``theta = (A, b, c)``: one weighted linear least-squares
solve (no iteration), the attitude-aided form of MagFit's WMM fit (pymavlink
``tools/magfit_WMM.py`` minimises the same error with a general optimiser and the
field's yaw from the compass itself).

Weights and uncertainty. The attitude ``C_bn`` is a reconstruction with a slow error
(Gauss-Markov, per Euler angle sigma ``s_k`` and correlation time ``tau``): a small error
``d`` moves the measured field by ``G_i d`` with ``G_i = A dh_i/d(roll, pitch, yaw)``.
Each sample is weighted by the inverse of ``R_i = s_w^2 I + G_i S G_i^T`` (``s_w`` the
compass's white noise from its third differences, :func:`fprlog.noise.white_noise_sigma`,
``S = diag(s_k^2)``), and the covariance of ``theta`` is the sum of

* the white noise: ``P X^T W (s_w^2 I) W X P`` with ``P = (X^T W X)^-1``;
* the slow attitude error, which weights alone would understate (its samples are not
  independent): ``replays`` Monte-Carlo draws of the Gauss-Markov error at the sample
  times, each pushed through the same linear solve, ``d theta = P X^T W G d``.

The attitude error's level is the prior (``fprlog.model.problem.ATTITUDE_ERROR``) scaled
by what the residuals show: the slow part of the residual (a moving average over
``tau / 6``) against the part the prior predicts (:func:`attitude_level`).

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
from typing import Any, Sequence

import numpy as np

from fprlog.noise import white_noise_sigma
from fprlog.rotations import euler2dcm, wrap_pi

__all__ = ["MAG_PARAMS", "RANGES", "NOMINAL", "FLY_HINTS", "CompassFit", "fit_compass",
           "design_matrix", "unpack", "pack", "correct", "heading_deg", "field_body",
           "attitude_jacobian", "attitude_level", "gauss_markov"]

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


def attitude_jacobian(euler: np.ndarray, m_ned: np.ndarray, step: float = 1e-6) -> np.ndarray:
    """``dh/d(roll, pitch, yaw)`` (n, 3, 3), central differences of :func:`field_body`."""
    e = np.atleast_2d(np.asarray(euler, float))
    out = np.empty((e.shape[0], 3, 3))
    for k in range(3):
        d = np.zeros(3)
        d[k] = step
        out[:, :, k] = (field_body(e + d, m_ned) - field_body(e - d, m_ned)) / (2 * step)
    return out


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


def gauss_markov(t: np.ndarray, sigma: np.ndarray, tau: float, rng: np.random.Generator,
                 replays: int) -> np.ndarray:
    """Draws of a first-order Gauss-Markov process (replays, n, k): stationary level
    ``sigma`` (k,), correlation time ``tau`` (s), exact discretisation at times ``t``."""
    n, k = t.size, len(sigma)
    a = np.exp(-np.diff(t, prepend=t[0]) / tau)
    q = np.sqrt(np.clip(1.0 - a ** 2, 0.0, None))
    w = rng.standard_normal((replays, n, k))
    x = np.empty((replays, n, k))
    x[:, 0] = w[:, 0]
    for i in range(1, n):
        x[:, i] = a[i] * x[:, i - 1] + q[i] * w[:, i]
    return x * np.asarray(sigma, float)


def _moving_average(x: np.ndarray, width: int) -> np.ndarray:
    if width <= 1:
        return x
    c = np.cumsum(np.vstack([np.zeros((1, x.shape[1])), x]), axis=0)
    return (c[width:] - c[:-width]) / width


def attitude_level(resid: np.ndarray, G: np.ndarray, sigma_att: np.ndarray,
                   sigma_white: float, width: int) -> float:
    """The attitude error's level as a factor of its prior: the residual's slow part (a
    moving average over ``width`` samples, its white-noise share removed) over the part
    ``G diag(sigma_att^2) G^T`` predicts; clipped to [0.1, 5]."""
    slow = _moving_average(resid, width)
    seen = float(np.mean(np.sum(slow ** 2, axis=1))) - 3.0 * sigma_white ** 2 / max(width, 1)
    pred = float(np.mean(np.einsum("nik,k,nik->n", G, np.asarray(sigma_att) ** 2, G)))
    if pred <= 0:
        return 1.0
    return float(np.clip(np.sqrt(max(seen, 0.0) / pred), 0.1, 5.0))


@dataclass
class CompassFit:
    """One compass's fit.

    Attributes
    ----------
    theta : ndarray (12,)
        :data:`MAG_PARAMS` (1, mGauss, mGauss per load unit); held ones at nominal.
    covariance : ndarray (12, 12)
        Of theta (zero rows and columns for held parameters): white noise plus attitude.
    sigma_white, sigma_attitude : ndarray (12,)
        The two parts of the 1-sigma.
    identifiable : dict of str -> bool
    reasons : dict of str -> str
    effective : list of str
        Hard-iron components fitted as effective values (their soft-iron partner held).
    noise_mgauss : float
        The compass's white noise (per axis).
    attitude_sigma_rad : ndarray (3,)
        The attitude error's level used (roll, pitch, yaw), prior times the level found.
    attitude_level : float
    load : str or None
        ``"throttle"``, ``"current"`` or None (no load in the log: no motor parameters).
    residual : ndarray (n, 3)
        ``y - model`` at the used samples (mGauss).
    """

    theta: np.ndarray
    covariance: np.ndarray
    sigma_white: np.ndarray
    sigma_attitude: np.ndarray
    identifiable: dict[str, bool]
    reasons: dict[str, str]
    effective: list[str]
    noise_mgauss: float
    attitude_sigma_rad: np.ndarray
    attitude_level: float
    load: str | None
    residual: np.ndarray = field(repr=False, default_factory=lambda: np.zeros((0, 3)))

    @property
    def sigma(self) -> np.ndarray:
        """Total 1-sigma of theta."""
        return np.sqrt(np.clip(np.diag(self.covariance), 0.0, None))

    def names(self) -> list[str]:
        """The parameters this fit reports (no motor parameters without a load)."""
        return list(MAG_PARAMS if self.load else MAG_PARAMS[:9])


def _solve(X: np.ndarray, y: np.ndarray, L: np.ndarray, free: np.ndarray,
           fixed: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Weighted solve over the free columns, the held ones at ``fixed``.

    Returns theta, P = (X^T W X)^-1 over the free columns, and the whitened design."""
    Xf = X[:, :, free]
    r = y - np.einsum("nij,j->ni", X[:, :, ~free], fixed[~free])
    Xw = np.einsum("nij,njk->nik", L, Xf).reshape(-1, int(free.sum()))
    yw = np.einsum("nij,nj->ni", L, r).reshape(-1)
    N = Xw.T @ Xw
    P = np.linalg.pinv(N, rcond=1e-13, hermitian=True)
    theta = fixed.copy()
    theta[free] = P @ (Xw.T @ yw)
    return theta, P, Xw


def _whiteners(G: np.ndarray, sigma_att: np.ndarray, sigma_w: float) -> np.ndarray:
    """``L_i`` with ``L_i^T L_i = R_i^-1``, ``R_i = s_w^2 I + G_i S G_i^T``."""
    R = np.einsum("nik,k,njk->nij", G, sigma_att ** 2, G) + sigma_w ** 2 * np.eye(3)
    C = np.linalg.cholesky(R)
    return np.linalg.inv(C)


def fit_compass(time: np.ndarray, y: np.ndarray, euler: np.ndarray, m_ned: np.ndarray,
                load: np.ndarray | None = None, load_kind: str | None = None, *,
                attitude_sigma: Sequence[float], attitude_tau: float,
                held: Sequence[str] = (), replays: int = 64, seed: int = 0,
                rel_sigma_max: float = 0.1, min_load_std: float | None = None) -> CompassFit:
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
    attitude_sigma : sequence of 3 floats
        Prior slow error of roll, pitch, yaw (rad).
    attitude_tau : float
        Its correlation time (s).
    held : sequence of str
        Parameters held at nominal from the start.
    replays : int
        Monte-Carlo draws of the attitude error.
    seed : int
    rel_sigma_max : float
        The identifiability rule's limit (1-sigma over range).
    min_load_std : float, optional
        A load whose standard deviation is below this cannot give the motor parameters;
        default 0.03 of throttle or 1 A.

    Returns
    -------
    CompassFit
    """
    t = np.asarray(time, float)
    y = np.asarray(y, float)
    u = None if load is None else np.asarray(load, float)
    n = t.size
    if n < 50:
        raise ValueError(f"{n} compass samples: at least 50 are needed for a fit")
    h = field_body(euler, m_ned)
    dh = attitude_jacobian(euler, m_ned)
    X = design_matrix(h, u)
    s_prior = np.asarray(attitude_sigma, float)
    s_w = float(max(np.median(white_noise_sigma(y, order=3)), 0.05))
    reasons: dict[str, str] = {}
    free = np.ones(12, bool)
    if u is None:
        free[9:] = False
    else:
        lim = min_load_std if min_load_std is not None else (0.03 if load_kind == "throttle"
                                                             else 1.0)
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
    fixed = np.array([NOMINAL[p] for p in MAG_PARAMS], float)
    level = 1.0
    effective: list[str] = []
    motor_range = RANGES["motor_throttle" if load_kind == "throttle" else "motor_current"]
    rng_ = {n_: (RANGES[n_] if not n_.startswith("motor") else motor_range) for n_ in MAG_PARAMS}
    for _round in range(6):
        # weights from the current A and attitude level: two passes settle them
        A0 = np.eye(3) if _round == 0 else unpack(theta)[0]
        for _ in range(2):
            G = np.einsum("ij,njk->nik", A0, dh)
            L = _whiteners(G, s_prior * level, s_w)
            theta, P, Xw = _solve(X, y, L, free, fixed)
            resid = y - np.einsum("nij,j->ni", X, theta)
            dt = float(np.median(np.diff(t)))
            width = int(max(1, round(attitude_tau / 6.0 / dt)))
            level = attitude_level(resid, G, s_prior, s_w, width)
            A0 = unpack(theta)[0]
        G = np.einsum("ij,njk->nik", A0, dh)
        L = _whiteners(G, s_prior * level, s_w)
        theta, P, Xw = _solve(X, y, L, free, fixed)
        resid = y - np.einsum("nij,j->ni", X, theta)
        # white part: P X^T W (s_w^2 I) W X P, with W X = L^T (L X)
        Xf = X[:, :, free]
        WX = np.einsum("nji,njk->nik", L, np.einsum("nij,njk->nik", L, Xf)).reshape(-1, int(free.sum()))
        cov_w = s_w ** 2 * P @ (WX.T @ WX) @ P
        # attitude part: Monte-Carlo Gauss-Markov draws through the same solve
        rng = np.random.default_rng(seed)
        d = gauss_markov(t, s_prior * level, attitude_tau, rng, replays)
        dy = np.einsum("nik,rnk->rni", G, d)
        dyw = np.einsum("nij,rnj->rni", L, dy).reshape(replays, -1)
        dth = dyw @ Xw @ P.T
        cov_a = np.cov(dth, rowvar=False) if replays > 1 else np.zeros_like(cov_w)
        cov = np.zeros((12, 12))
        idx = np.flatnonzero(free)
        cov[np.ix_(idx, idx)] = cov_w + np.atleast_2d(cov_a)
        sig = np.sqrt(np.clip(np.diag(cov), 0.0, None))
        # the rule: 1-sigma over range
        fail = [MAG_PARAMS[i] for i in idx if sig[i] > rel_sigma_max * rng_[MAG_PARAMS[i]]]
        to_hold = [p for p in fail if not p.startswith("hard_iron")]
        for p in fail:
            reasons[p] = (f"1-sigma {sig[MAG_PARAMS.index(p)]:.3g} is "
                          f"{sig[MAG_PARAMS.index(p)] / rng_[p]:.2g} x its range "
                          f"(+-{rng_[p]:g}; limit {rel_sigma_max:g})")
        hard_fail = [p for p in fail if p.startswith("hard_iron")]
        if not to_hold:
            # a failing hard iron whose partner is still free: hold the partner first
            partners = [k for k, v in _PARTNER.items() if v in hard_fail and free[MAG_PARAMS.index(k)]]
            to_hold = partners
        if not to_hold:
            break
        for p in to_hold:
            free[MAG_PARAMS.index(p)] = False
            reasons[p] = reasons.get(p, "") + "; held at nominal"
            if p in _PARTNER and _PARTNER[p] not in effective:
                effective.append(_PARTNER[p])
    ident = {p: bool(free[i]) and sig[i] <= rel_sigma_max * rng_[p]
             for i, p in enumerate(MAG_PARAMS)}
    for p in effective:
        if ident.get(p):
            partner = next(k for k, v in _PARTNER.items() if v == p)
            reasons[p] = (f"effective value at this flight's attitudes: {partner} is held at 1, "
                          f"its error is in {p}")
    for p in MAG_PARAMS:
        if ident[p] and p not in effective:
            reasons.pop(p, None)
    s_white = np.zeros(12)
    s_att = np.zeros(12)
    s_white[idx] = np.sqrt(np.clip(np.diag(cov_w), 0, None))
    s_att[idx] = np.sqrt(np.clip(np.diag(np.atleast_2d(cov_a)), 0, None))
    return CompassFit(theta, cov, s_white, s_att, ident, reasons, effective, s_w,
                      s_prior * level, level, load_kind if u is not None else None, resid)
