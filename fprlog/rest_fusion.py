"""Zero-motion information in the fit: the rest windows as measurements of the gyro biases.

A rest window is a segment in which the vehicle does not move, so the kinematic model
of it is trivial: the true rate is the Earth's rotation and the gyro's mean over the
window measures its bias (:mod:`fprlog.rest`). Integrating such a segment would add
nothing the mean does not say, so the window enters the joint estimate as that
measurement,

    m_i = b(t_f) + d (t_i - t_f) + s + e_i,      e_i ~ N(0, sigma_i^2),

with ``b(t_f)`` the gyro bias the flight fit estimates (at the middle ``t_f`` of the
flight it used), ``t_i`` the window's centre, ``d`` an optional linear drift
(``--bias-drift``) and ``s ~ N(0, stability^2)`` the difference between the bias on the
ground and in flight that no rest window can show (common to every window): a MEMS
gyro's bias follows its temperature, so ``stability`` grows with the temperature change
between rest and flight where the log records it (:func:`stability_sigma`). The flight's information enters as its estimate ``x`` with its honest
covariance ``P`` (coloured residuals, IMU noise and held parameters,
:func:`fprlog.calibrate.uncertainty`), and the update is the linear least-squares
(Kalman) combination of the two independent estimates over *every* parameter of the
joint problem,

    x+ = x + K (m - H x),   K = P H^T (H P H^T + R)^-1,   P+ = (I - K H) P,

which is the Gauss-Newton step of the joint problem with the rest rows added, taken at
the flight's solution; the flight rows are linear in the biases there. Weighting the
flight by its sandwich covariance instead of its white-noise information is what keeps
the combination honest when the flight's residuals are coloured.

The drift ``d`` is identifiable only with rest windows both before and after the flight
(one side alone cannot tell drift from the ground-to-flight difference ``s``) and when
its 1-sigma times the flight's span is within the identifiability rule's share of the
bias range, as for every other parameter.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from fprlog.rest import GYRO_AXES, RestReference

__all__ = ["RestFusion", "fuse_rest", "stability_sigma", "drift_possible", "DRIFT_NAMES",
           "REST_STABILITY", "REST_STABILITY_BASE", "TEMPERATURE_COEFFICIENT", "DRIFT_PRIOR"]

#: names of the drift parameters (rad/s per s)
DRIFT_NAMES = ("gyro_drift_x", "gyro_drift_y", "gyro_drift_z")
#: 1-sigma of the gyro bias's difference between rest and flight (rad/s) when the log has
#: no IMU temperature: 0.01 deg/s, a consumer MEMS gyro's bias change over about 1 C
#: (:data:`TEMPERATURE_COEFFICIENT`) on top of its in-run stability
REST_STABILITY = math.radians(0.01)
#: the part of it that does not follow the temperature (rad/s): 0.003 deg/s, a few times a
#: consumer MEMS gyro's Allan bias instability (about 3 deg/h = 0.0008 deg/s)
REST_STABILITY_BASE = math.radians(0.003)
#: gyro bias change per degree C (rad/s/C): 0.01 deg/s/C, the order of the zero-rate-output
#: temperature drift in consumer MEMS gyro datasheets (e.g. +-1 deg/s over -40..85 C)
TEMPERATURE_COEFFICIENT = math.radians(0.01)
#: prior 1-sigma of a drift (rad/s per s): wide (0.34 deg/s per minute), so that only the
#: windows determine it
DRIFT_PRIOR = 1e-4


@dataclass
class RestFusion:
    """The joint estimate after the rest windows' update.

    Attributes
    ----------
    x : ndarray (n,)
        Every parameter of the problem, updated.
    cov : ndarray (n, n)
        Its covariance.
    used : list of str
        Gyro biases the windows informed.
    flight_only : dict
        name -> {value, sigma} of those biases before the update (rad/s).
    drift : dict
        ``gyro_drift_x|y|z`` -> {value, sigma, unit, identifiable[, reason]} when drift was
        asked for; empty otherwise.
    """

    x: np.ndarray
    cov: np.ndarray
    used: list[str]
    flight_only: dict[str, dict[str, float]]
    drift: dict[str, dict[str, Any]] = field(default_factory=dict)


def _rows(rest: RestReference, t_f: float, drift: bool) -> list[tuple[int, float, float, float]]:
    """(axis, dt, value, sigma) per window and axis; one row per axis without drift."""
    if not drift:
        return [(i, 0.0, float(rest.parameters[n]["value"]), float(rest.parameters[n]["sigma"]))
                for i, n in enumerate(GYRO_AXES) if n in rest.parameters]
    out = []
    for w in rest.windows:
        dt = 0.5 * (w.t_start + w.t_end) - t_f
        out += [(i, dt, float(w.gyro_bias[i]), float(w.gyro_sigma[i])) for i in range(3)]
    return out


def stability_sigma(rest: RestReference) -> float:
    """1-sigma (rad/s) of the bias's ground-to-flight difference ``s``.

    ``hypot(REST_STABILITY_BASE, TEMPERATURE_COEFFICIENT * |dT|)`` with ``dT`` the IMU
    temperature's change between the rest windows and the flight where the log records
    it, else :data:`REST_STABILITY`.
    """
    t = rest.temperature
    if not t or t.get("change_c") is None:
        return REST_STABILITY
    return math.hypot(REST_STABILITY_BASE, TEMPERATURE_COEFFICIENT * abs(t["change_c"]))


def drift_possible(rest: RestReference, flight: tuple[float, float]) -> str | None:
    """None when the windows can give a drift, else why not (one line)."""
    before = any(w.t_end <= flight[0] for w in rest.windows)
    after = any(w.t_start >= flight[1] for w in rest.windows)
    if before and after:
        return None
    side = "before" if after else "after" if before else "before or after"
    return (f"needs rest windows before and after the flight (none {side} it): one side "
            "alone cannot tell a drift from the bias's change between ground and flight")


def fuse_rest(names: Sequence[str], x: np.ndarray, cov: np.ndarray, rest: RestReference, *,
              flight: tuple[float, float], stability: float = REST_STABILITY,
              drift: bool = False, bias_scale: float = 1.0,
              rel_sigma_max: float = 0.1) -> RestFusion:
    """Update a joint estimate with the rest windows (module docstring).

    Parameters
    ----------
    names : sequence of str
        The names of ``x`` (the problem's ``param_names``); the free gyro biases among
        them are updated with everything correlated with them.
    x, cov : ndarray
        The flight's estimate and its covariance (SI).
    rest : RestReference
    flight : (float, float)
        Span (s) of the segments used; ``t_f`` is its middle.
    stability : float
        1-sigma (rad/s) of the ground-to-flight difference ``s``.
    drift : bool
        Estimate the linear drift ``d`` too.
    bias_scale : float
        Range of a gyro bias (rad/s), for the drift's identifiability.
    rel_sigma_max : float
        The identifiability rule's limit (1-sigma over range).

    Returns
    -------
    RestFusion
    """
    names = list(names)
    x = np.asarray(x, float)
    cov = np.asarray(cov, float)
    n = x.size
    col = {i: names.index(a) for i, a in enumerate(GYRO_AXES) if a in names}
    t_f = 0.5 * (flight[0] + flight[1])
    why_not = drift_possible(rest, flight) if drift else None
    use_drift = drift and why_not is None
    rows = [r for r in _rows(rest, t_f, use_drift) if r[0] in col]
    flight_only = {GYRO_AXES[i]: {"value": float(x[c]), "sigma": float(math.sqrt(cov[c, c]))}
                   for i, c in col.items()}
    if not rows:
        return RestFusion(x.copy(), cov.copy(), [], flight_only,
                          _drift_entries(None, None, why_not or "no free gyro bias", drift))
    held: set[int] = set()
    while True:
        z, P = _update(x, cov, rows, col, stability, use_drift, held)
        entries = {}
        if drift:
            d = z[n + 3:] if use_drift else None
            sd = np.sqrt(np.clip(np.diag(P)[n + 3:], 0.0, None)) if use_drift else None
            entries = _drift_entries(d, sd, why_not, drift, span=flight[1] - flight[0],
                                     limit=rel_sigma_max * bias_scale, held=held)
        newly = {i for i, e in enumerate(entries.values())
                 if not e["identifiable"] and use_drift and i not in held}
        if not newly:
            break
        held |= newly
    return RestFusion(z[:n], P[:n, :n], [GYRO_AXES[i] for i in sorted({r[0] for r in rows})],
                      flight_only, entries)


def _update(x: np.ndarray, cov: np.ndarray, rows: list[tuple[int, float, float, float]],
            col: dict[int, int], stability: float, use_drift: bool,
            held: set[int]) -> tuple[np.ndarray, np.ndarray]:
    """The linear update on the state [x, s (3), d (3, with drift)]; ``held`` drift axes 0."""
    n = x.size
    extra = 6 if use_drift else 3
    z = np.concatenate([x, np.zeros(extra)])
    P = np.zeros((n + extra, n + extra))
    P[:n, :n] = cov
    P[n:n + 3, n:n + 3] = np.eye(3) * stability ** 2
    if use_drift:
        P[n + 3:, n + 3:] = np.diag([0.0 if i in held else DRIFT_PRIOR ** 2 for i in range(3)])
    H = np.zeros((len(rows), n + extra))
    m = np.empty(len(rows))
    R = np.empty(len(rows))
    for k, (axis, dt, value, sigma) in enumerate(rows):
        H[k, col[axis]] = 1.0
        H[k, n + axis] = 1.0
        if use_drift:
            H[k, n + 3 + axis] = dt
        m[k], R[k] = value, sigma ** 2
    S = H @ P @ H.T + np.diag(R)
    K = np.linalg.solve(S, H @ P).T
    z = z + K @ (m - H @ z)
    P = P - K @ H @ P
    return z, 0.5 * (P + P.T)


def _drift_entries(d: np.ndarray | None, sd: np.ndarray | None, why_not: str | None,
                   asked: bool, *, span: float = 0.0, limit: float = 0.0,
                   held: set[int] = frozenset()) -> dict[str, Any]:
    if not asked:
        return {}
    out = {}
    for i, name in enumerate(DRIFT_NAMES):
        if d is None:
            out[name] = {"value": 0.0, "sigma": None, "unit": "rad/s/s", "identifiable": False,
                         "reason": why_not}
            continue
        if i in held:
            out[name] = {"value": 0.0, "sigma": None, "unit": "rad/s/s", "identifiable": False,
                         "reason": f"1-sigma x the flight's {span:.0f} s is beyond {limit:.2g} "
                                   "rad/s (the bias rule's limit): held at 0"}
            continue
        effect = float(sd[i]) * span
        ok = effect <= limit
        entry = {"value": float(d[i]), "sigma": float(sd[i]) if ok else None,
                 "unit": "rad/s/s", "identifiable": bool(ok)}
        if not ok:
            entry["reason"] = (f"1-sigma x the flight's {span:.0f} s is {effect:.2g} rad/s, "
                               f"beyond {limit:.2g} rad/s (the bias rule's limit)")
        out[name] = entry
    return out
