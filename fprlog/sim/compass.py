"""The magnetometer of a simulated vehicle, with hidden errors, and the motor load that
disturbs it.

Units: the field in milligauss (mGauss, :data:`fprlog.flightlog.MAG_UNIT`; 1 mGauss =
0.1 uT), throttle 0..1.

Sensor model (hard iron ``b``, symmetric soft iron ``A``, motor interference ``c`` per unit
of throttle, white noise ``n``)::

    raw = A C_bn m_n + b + c * throttle + n,        n ~ N(0, noise_mgauss^2) per axis

``C_bn`` the NED-to-body rotation of the true attitude, ``m_n`` the Earth's field (NED) at
the flight's reference point on the log's date (2024-01-01), from the World Magnetic Model
(WMM2020 through ``pygeomag``) or, without that package, :data:`FIXED_FIELD_NED_MGAUSS`. The
compass samples with the IMU (one sample per IMU sample, as ArduPilot's RAW_IMU carries
it), the rest periods included (throttle 0 there: disarmed).

The autopilot applies a calibration while it flies (ArduPilot's ``correct_field``, written
into ArduPilot logs with the COMPASS_* parameters): a stale one, the exact correction
(:func:`fprlog.compass_calibration.ardupilot_correction`) with its offsets off by up to
:data:`STALE_OFFSET_MGAUSS`, its diagonal by up to :data:`STALE_SCALE` and its motor
compensation halved, so that a reader's undo is exercised and nothing in the log is already
right. ``log.mag`` holds the raw field (what a reader returns after the undo) and
``log.extra["motor_load"]`` the throttle.

Throttle: the JSBSim engine's own command (``fcs/throttle-cmd-norm``); the own engine's is
modelled from the specific force (:func:`own_engine_throttle`).

Random draws (:func:`resolve_compass`): the hidden errors and the stale calibration from
``SeedSequence(seed)`` child :data:`COMPASS_CHILD` (18 uniform draws in a fixed order),
the white noise from child :data:`COMPASS_NOISE_CHILD`, in both engines, so no other stream
(IMU, GPS, attitude, air data) moves and the same seed draws the same compass errors in both.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from fprlog.compass_calibration import apply_ardupilot, ardupilot_correction
from fprlog.flightlog import MAG_COLUMNS, FlightLog, Stream
from fprlog.rotations import euler2dcm

__all__ = ["COMPASS_CHILD", "COMPASS_NOISE_CHILD", "HARD_IRON_RANGE_MGAUSS",
           "SOFT_IRON_DIAG_RANGE", "SOFT_IRON_OFFDIAG_RANGE", "MOTOR_RANGE_MGAUSS",
           "NOISE_MGAUSS", "STALE_OFFSET_MGAUSS", "STALE_SCALE", "FIXED_FIELD_NED_MGAUSS",
           "FIELD_YEAR", "CompassErrors", "resolve_compass", "earth_field_ned",
           "own_engine_throttle", "attach_compass", "compass_truth", "logged_field",
           "px4_in_effect"]

#: the ``SeedSequence(seed)`` children of the hidden compass errors and of its noise
COMPASS_CHILD = 10
COMPASS_NOISE_CHILD = 11
#: random hard iron: uniform in +- this per axis (mGauss)
HARD_IRON_RANGE_MGAUSS = 250.0
#: random soft iron: diagonal 1 +- this, off-diagonal +- :data:`SOFT_IRON_OFFDIAG_RANGE` (1)
SOFT_IRON_DIAG_RANGE = 0.06
SOFT_IRON_OFFDIAG_RANGE = 0.03
#: random motor interference: uniform in +- this per axis (mGauss per unit of throttle)
MOTOR_RANGE_MGAUSS = 40.0
#: the compass's white noise (mGauss, 1 sigma per axis)
NOISE_MGAUSS = 1.5
#: the stale in-flight calibration: offsets off by up to this (mGauss), diagonal by up to
#: 1 +- :data:`STALE_SCALE`, motor compensation halved
STALE_OFFSET_MGAUSS = 30.0
STALE_SCALE = 0.02
#: the Earth's field without ``pygeomag`` (mGauss, NED): WMM2020 at ArduPilot's SITL home
#: (35.363 S, 149.165 E, 584 m) on 2024-01-01
FIXED_FIELD_NED_MGAUSS = (230.16, 51.66, -531.56)
#: the date of every simulated log (WALL_EPOCH, 2024-01-01), as a decimal year
FIELD_YEAR = 2024.0
#: PX4 device id of the simulated compass (an external one, CAL_MAG0_ROT 0)
PX4_MAG_DEVICE_ID = 396809


@dataclass(frozen=True)
class CompassErrors:
    """Hidden errors of a compass and the calibration its autopilot applies in flight.

    Attributes
    ----------
    soft_iron : tuple of 3 tuples
        ``A`` (3x3, symmetric, 1).
    hard_iron_mgauss : tuple of 3 float
        ``b`` (mGauss).
    motor_mgauss_per_throttle : tuple of 3 float
        ``c`` (mGauss per unit of throttle).
    noise_mgauss : float
        White-noise sigma per axis (mGauss).
    in_effect : dict
        ArduPilot COMPASS_* parameters the autopilot applies in flight ({} = none: the
        identity, OFS 0, DIA 1, no motor compensation).
    """

    soft_iron: tuple = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    hard_iron_mgauss: tuple = (0.0, 0.0, 0.0)
    motor_mgauss_per_throttle: tuple = (0.0, 0.0, 0.0)
    noise_mgauss: float = NOISE_MGAUSS
    in_effect: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        a = np.asarray(self.soft_iron, dtype=np.float64)
        if a.shape != (3, 3) or not np.allclose(a, a.T, rtol=0.0, atol=1e-12):
            raise ValueError("compass soft_iron must be a symmetric 3x3 matrix")
        if np.linalg.cond(a) > 1e3:
            raise ValueError("compass soft_iron must be well conditioned")
        for name in ("hard_iron_mgauss", "motor_mgauss_per_throttle"):
            v = np.asarray(getattr(self, name), dtype=np.float64)
            if v.shape != (3,) or not np.isfinite(v).all():
                raise ValueError(f"compass {name} must be 3 finite numbers")
        if not (np.isfinite(self.noise_mgauss) and self.noise_mgauss >= 0):
            raise ValueError(f"compass noise_mgauss must be >= 0, got {self.noise_mgauss}")

    @property
    def a(self) -> np.ndarray:
        return np.asarray(self.soft_iron, dtype=np.float64)

    @property
    def b(self) -> np.ndarray:
        return np.asarray(self.hard_iron_mgauss, dtype=np.float64)

    @property
    def c(self) -> np.ndarray:
        return np.asarray(self.motor_mgauss_per_throttle, dtype=np.float64)

    def measure(self, rng: np.random.Generator, euler: np.ndarray, throttle: np.ndarray,
                field_ned: np.ndarray) -> np.ndarray:
        """raw = A C_bn m_n + b + c throttle + n (n, 3) (mGauss) for the true ZYX Euler angles
        ``euler`` (n, 3) (rad) and ``throttle`` (n,); 3 n standard normal draws from ``rng``."""
        c_nb = euler2dcm(np.asarray(euler, dtype=np.float64))
        m_b = np.einsum("nji,j->ni", c_nb, np.asarray(field_ned, dtype=np.float64))
        n = len(m_b)
        return (m_b @ self.a.T + self.b + np.asarray(throttle, dtype=np.float64)[:, None] * self.c
                + self.noise_mgauss * rng.standard_normal((n, 3)))

    def correction(self) -> dict[str, float]:
        """The ArduPilot parameters that correct this compass exactly (MOTCT 1)."""
        return ardupilot_correction(self.a, self.b, self.c)


def _identity_in_effect() -> dict[str, float]:
    return ardupilot_correction(np.eye(3), np.zeros(3), np.zeros(3), motct=0)


def resolve_compass(seed: int, spec: bool | str | Mapping[str, Any] | CompassErrors | None
                    ) -> CompassErrors | None:
    """The hidden compass errors of a flight seeded ``seed``.

    Parameters
    ----------
    seed : int
        The flight's seed; the draws come from ``SeedSequence(seed)`` child
        :data:`COMPASS_CHILD` (see the module docstring).
    spec : None, False, True, "random", "none", dict or CompassErrors
        None / False: no compass; True / ``"random"``: hard iron uniform in
        +-:data:`HARD_IRON_RANGE_MGAUSS`, soft iron diagonal 1 +- :data:`SOFT_IRON_DIAG_RANGE`
        and off-diagonal +-:data:`SOFT_IRON_OFFDIAG_RANGE`, motor interference
        +-:data:`MOTOR_RANGE_MGAUSS`, the stale in-flight calibration of the module
        docstring; ``"none"``: a perfect compass (noise only) flown with the identity
        calibration; a dict sets some of ``soft_iron``, ``hard_iron_mgauss``,
        ``motor_mgauss_per_throttle``, ``noise_mgauss``, ``in_effect`` (``"exact"``, ``"none"``
        or a dict of COMPASS_* parameters) and draws the others.

    Raises
    ------
    ValueError
        Unknown specification or key, a matrix that is not symmetric.
    """
    if spec is None or spec is False:
        return None
    if isinstance(spec, CompassErrors):
        return spec
    rng = np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(COMPASS_CHILD,)))
    u = 2.0 * rng.uniform(0.0, 1.0, 18) - 1.0
    a = np.diag(1.0 + SOFT_IRON_DIAG_RANGE * u[3:6])
    a[0, 1] = a[1, 0] = SOFT_IRON_OFFDIAG_RANGE * u[6]
    a[0, 2] = a[2, 0] = SOFT_IRON_OFFDIAG_RANGE * u[7]
    a[1, 2] = a[2, 1] = SOFT_IRON_OFFDIAG_RANGE * u[8]
    drawn = {"soft_iron": a, "hard_iron_mgauss": HARD_IRON_RANGE_MGAUSS * u[0:3],
             "motor_mgauss_per_throttle": MOTOR_RANGE_MGAUSS * u[9:12],
             "noise_mgauss": NOISE_MGAUSS}
    if spec == "none":
        return CompassErrors(in_effect=_identity_in_effect())
    if spec is True or spec == "random":
        chosen = dict(drawn)
        in_effect: Any = "stale"
    elif isinstance(spec, Mapping):
        unknown = sorted(set(spec) - set(drawn) - {"in_effect"})
        if unknown:
            raise ValueError(f"unknown compass error(s) {', '.join(unknown)}; choose from "
                             f"{', '.join(sorted(set(drawn) | {'in_effect'}))}")
        chosen = {**drawn, **{k: v for k, v in spec.items() if k != "in_effect"}}
        in_effect = spec.get("in_effect", "stale")
    else:
        raise ValueError(f"compass must be a bool, 'random', 'none', a dict or CompassErrors, "
                         f"got {spec!r}")
    err = CompassErrors(soft_iron=_tuple2(chosen["soft_iron"]),
                        hard_iron_mgauss=_tuple1(chosen["hard_iron_mgauss"]),
                        motor_mgauss_per_throttle=_tuple1(chosen["motor_mgauss_per_throttle"]),
                        noise_mgauss=float(chosen["noise_mgauss"]))
    if in_effect == "stale":
        cal = err.correction()
        for i, ax in enumerate("XYZ"):
            cal[f"COMPASS_OFS_{ax}"] += STALE_OFFSET_MGAUSS * float(u[12 + i])
            cal[f"COMPASS_DIA_{ax}"] *= 1.0 + STALE_SCALE * float(u[15 + i])
            cal[f"COMPASS_MOT_{ax}"] *= 0.5
    elif in_effect == "exact":
        cal = err.correction()
    elif in_effect == "none":
        cal = _identity_in_effect()
    elif isinstance(in_effect, Mapping):
        cal = {str(k): float(v) for k, v in in_effect.items()}
    else:
        raise ValueError(f"compass in_effect must be 'stale', 'exact', 'none' or a dict, "
                         f"got {in_effect!r}")
    return CompassErrors(err.soft_iron, err.hard_iron_mgauss, err.motor_mgauss_per_throttle,
                         err.noise_mgauss, dict(sorted(cal.items())))


def _tuple1(v) -> tuple:
    return tuple(float(x) for x in np.asarray(v, dtype=np.float64).reshape(3))


def _tuple2(m) -> tuple:
    return tuple(_tuple1(row) for row in np.asarray(m, dtype=np.float64).reshape(3, 3))


def earth_field_ned(lat_deg: float, lon_deg: float, height_m: float) -> tuple[np.ndarray, str]:
    """The Earth's magnetic field (mGauss, NED) at a place on :data:`FIELD_YEAR`, and where it
    comes from: WMM2020 through ``pygeomag`` (X north, Y east, Z down, nT / 100), or
    :data:`FIXED_FIELD_NED_MGAUSS` when the package is missing."""
    try:
        from pygeomag import GeoMag
    except ImportError:
        return np.array(FIXED_FIELD_NED_MGAUSS), "fixed (pygeomag not installed): WMM2020 at " \
                                                 "ArduPilot's SITL home, 2024-01-01"
    g = GeoMag(coefficients_file="wmm/WMM_2020.COF")
    r = g.calculate(glat=float(lat_deg), glon=float(lon_deg), alt=float(height_m) / 1000.0,
                    time=FIELD_YEAR, allow_date_outside_lifespan=True)
    return (np.array([r.x, r.y, r.z]) / 100.0,
            f"WMM2020 (pygeomag) at the reference point on {FIELD_YEAR:.1f}")


def own_engine_throttle(accel_body: np.ndarray, airspeed: np.ndarray | None, vehicle: str,
                        gravity: float) -> np.ndarray:
    """A plausible throttle history (0..1) for the own kinematic engine.

    Fixed wing: thrust per mass = f_x + k V^2 (the specific force along the body x axis plus
    a drag that the median airspeed's cruise balances at half throttle), over a 8 m/s^2 full
    thrust: ``throttle = clip((f_x + 4 (V / V_med)^2) / 8, 0, 1)``. Multirotor: thrust
    along -z, hover at 0.45: ``throttle = clip(0.45 (-f_z) / g, 0.05, 1)``.
    """
    f = np.asarray(accel_body, dtype=np.float64)
    if vehicle == "fixed_wing":
        v = np.asarray(airspeed, dtype=np.float64)
        v_med = float(np.median(v)) if len(v) and np.median(v) > 0 else 1.0
        return np.clip((f[:, 0] + 4.0 * (v / v_med) ** 2) / 8.0, 0.0, 1.0)
    return np.clip(0.45 * (-f[:, 2]) / gravity, 0.05, 1.0)


def _flight_throttle(t: np.ndarray, t_flight: np.ndarray, thr_flight: np.ndarray) -> np.ndarray:
    """The throttle at the log's IMU times ``t`` (s): the flight's where it flies (exact
    sample times), 0 outside it (rest periods and logging gaps: disarmed)."""
    out = np.zeros(len(t))
    inside = (t >= t_flight[0] - 1e-9) & (t <= t_flight[-1] + 1e-9)
    out[inside] = np.interp(t[inside], t_flight, thr_flight)
    return out


def attach_compass(log: FlightLog, errors: CompassErrors, seed: int, *, euler: np.ndarray,
                   t_flight: np.ndarray, throttle_flight: np.ndarray,
                   reference: tuple[float, float, float]) -> dict[str, Any]:
    """Put the compass on ``log`` (in place): ``log.mag`` (the raw field at the IMU times,
    mGauss), ``log.extra["motor_load"]`` (throttle) and the in-effect COMPASS_* parameters
    in ``log.params``; return the truth file's ``mag`` block.

    Parameters
    ----------
    log : FlightLog
        Its IMU times (rest periods included) are the compass's.
    errors : CompassErrors
    seed : int
        The flight's seed (the noise comes from child :data:`COMPASS_NOISE_CHILD`).
    euler : ndarray (n, 3)
        The true attitude at the IMU times (rad).
    t_flight, throttle_flight : ndarray
        The flown part's IMU times (s) and throttle (0..1); 0 elsewhere.
    reference : (lat deg, lon deg, height m)
        Where the Earth's field is taken.
    """
    t = log.imu[0].time
    thr = _flight_throttle(t, t_flight, throttle_flight)
    field_ned, source = earth_field_ned(*reference)
    rng = np.random.default_rng(np.random.SeedSequence(int(seed),
                                                       spawn_key=(COMPASS_NOISE_CHILD,)))
    raw = errors.measure(rng, euler, thr, field_ned)
    log.mag = [Stream("mag", t, {c: raw[:, i] for i, c in enumerate(MAG_COLUMNS)}, source="sim",
                      notes={"logged_units": "mGauss", "undone": True,
                             "calibration_in_effect": dict(errors.in_effect),
                             "what": "the raw field (the in-flight calibration undone)"})]
    log.extra["motor_load"] = Stream("motor_load", t, {"throttle": thr}, source="sim",
                                     notes={"what": "throttle 0..1 (0 on the ground)"})
    log.params.update(errors.in_effect)
    return compass_truth(errors, field_ned, source)


def compass_truth(errors: CompassErrors, field_ned: np.ndarray, source: str) -> dict[str, Any]:
    """The truth file's ``mag`` block: the physical model (``A``, ``b_mgauss``,
    ``c_mgauss_per_throttle``, ``field_ned_mgauss``), the ArduPilot parameters that correct
    it (``ardupilot``) and those in effect in the log (``in_effect``)."""
    return {"model": "measured = A @ C_bn @ field_ned + b + c * throttle + noise (mGauss, "
                     "throttle 0..1)",
            "field_ned_mgauss": [float(v) for v in field_ned], "field_source": source,
            "A": [list(r) for r in errors.soft_iron], "b_mgauss": list(errors.hard_iron_mgauss),
            "c_mgauss_per_throttle": list(errors.motor_mgauss_per_throttle),
            "noise_mgauss": float(errors.noise_mgauss), "rate": "with the IMU",
            "ardupilot": errors.correction(), "in_effect": dict(errors.in_effect),
            "in_effect_note": "ArduPilot logs (tlog RAW_IMU / HIGHRES_IMU, DataFlash MAG) "
                              "carry the field corrected with in_effect (COMPASS_* in the "
                              "log's parameters); PX4 v1.11 ULog sensor_mag its driver's "
                              "(raw - OFF) .* SCALE with the same offsets and diagonal"}


def logged_field(log: FlightLog) -> np.ndarray:
    """The field an ArduPilot log carries (n, 3) (mGauss): the raw one corrected with the
    in-effect calibration and the throttle (``correct_field``)."""
    mag = log.mag[0]
    thr = np.interp(mag.time, log.extra["motor_load"].time, log.extra["motor_load"]["throttle"])
    return apply_ardupilot(mag.stack(MAG_COLUMNS), mag.notes["calibration_in_effect"], 0,
                           load={"throttle": thr})


def px4_in_effect(cal: Mapping[str, float]) -> dict[str, float]:
    """PX4 v1.11's CAL_MAG0_* of the same in-flight calibration: XOFF.. = -OFS / 1000 (gauss),
    XSCALE.. = DIA, ID, ROT 0 (external, no rotation); v1.11 has no off-diagonals and no
    motor compensation, so ODI and MOT are not carried over."""
    out: dict[str, float] = {"CAL_MAG0_ID": float(PX4_MAG_DEVICE_ID), "CAL_MAG0_ROT": 0.0}
    for ax in "XYZ":
        out[f"CAL_MAG0_{ax}OFF"] = -float(cal.get(f"COMPASS_OFS_{ax}", 0.0)) / 1000.0
        out[f"CAL_MAG0_{ax}SCALE"] = float(cal.get(f"COMPASS_DIA_{ax}", 1.0)) or 1.0
    return out
