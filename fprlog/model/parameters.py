"""Parameter names, nominal values and instrument ranges of the output-error problem.

Sensor model (dissertation eq. 3.6): measured = gain * true + bias per axis, so the
model corrects ``true = (measured - bias) / gain``. Output gains and biases
generalise this to the observed outputs (eq. 5.4): ``y_model = k * y + d``.
Parameter names follow ARCHITECTURE.md: the 12 IMU parameters
``gyro_bias_x|y|z`` (rad/s), ``gyro_gain_x|y|z`` (1), ``accel_bias_x|y|z``
(m/s^2), ``accel_gain_x|y|z`` (1); nuisance parameters get prefixes:
``gps_time_offset`` (s), ``wind_n|e|d`` (m/s), its drift ``wind_n_rate``, ``wind_e_rate``
(m/s^2), the GPS antenna's position relative to the IMU ``gps_lever_x|y|z`` (m, body
axes), ``out.<channel>.gain`` /
``out.<channel>.bias`` and per-segment initial states ``seg<k>.<state>``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fprlog.model.channels import CHANNEL_UNITS

__all__ = [
    "IMU_PARAMS",
    "GPS_LEVER_PARAMS",
    "GPS_LEVER_HALF",
    "BIASES",
    "InstrumentRanges",
    "STUDY_RANGES",
    "MEMS_RANGES",
    "RANGE_PRESETS",
    "ParameterSpec",
    "imu_spec",
    "nuisance_spec",
    "state_names",
]

_AX = ("x", "y", "z")
#: the 12 IMU parameters in the kernel's order
IMU_PARAMS = tuple(f"{kind}_{a}" for kind in ("gyro_bias", "gyro_gain", "accel_bias",
                                               "accel_gain") for a in _AX)
#: the GPS antenna's position relative to the IMU (m, body x y z): the lever arm
GPS_LEVER_PARAMS = ("gps_lever_x", "gps_lever_y", "gps_lever_z")
#: the six biases (the study's theta1, eq. 3.9; :mod:`fprlog.bench.scenarios` keeps that name)
BIASES = ("gyro_bias_x", "gyro_bias_y", "gyro_bias_z",
          "accel_bias_x", "accel_bias_y", "accel_bias_z")


@dataclass(frozen=True)
class InstrumentRanges:
    """Half-widths of the plausible sensor errors about the nominal (gain 1, bias 0).

    Attributes
    ----------
    gyro_gain : float
        1 (dimensionless gain error).
    gyro_bias : float
        rad/s.
    accel_gain : float
        1.
    accel_bias : float
        m/s^2.
    """

    gyro_gain: float
    gyro_bias: float
    accel_gain: float
    accel_bias: float

    def half_width(self, name: str) -> float:
        """Range of one IMU parameter (its unit)."""
        return float(getattr(self, name[:-2]))


#: the study's ranges (dissertation eqs. 3.12-3.13, after Crista 2004); its gyro
#: bias of 0.6 is read as deg/s (see SEED_DIGEST.md)
STUDY_RANGES = InstrumentRanges(gyro_gain=0.01, gyro_bias=float(np.deg2rad(0.6)),
                                accel_gain=0.01, accel_bias=0.02)
#: consumer MEMS IMUs as flown on ArduPilot / PX4 boards after the autopilot's own
#: start-up calibration: sensitivity tolerance +-3 % and zero-rate / zero-g offsets
#: of a few deg/s and tens of mg (TDK InvenSense MPU-6000, ICM-20602 and ICM-42688
#: datasheets), widened to +-5 %, +-0.1 rad/s and +-0.8 m/s^2
MEMS_RANGES = InstrumentRanges(gyro_gain=0.05, gyro_bias=0.1, accel_gain=0.05, accel_bias=0.8)
RANGE_PRESETS = {"study": STUDY_RANGES, "mems": MEMS_RANGES}


@dataclass(frozen=True)
class ParameterSpec:
    """One model parameter: name, nominal value, bounds, unit and identifiability scale."""

    name: str
    nominal: float
    lower: float
    upper: float
    unit: str
    scale: float


def imu_spec(ranges: InstrumentRanges) -> list[ParameterSpec]:
    """The 12 IMU parameters, bounds nominal +- the instrument range."""
    out = []
    for name in IMU_PARAMS:
        nominal = 1.0 if "_gain_" in name else 0.0
        half = ranges.half_width(name)
        unit = {"gyro_bias": "rad/s", "accel_bias": "m/s^2"}.get(name[:-2], "1")
        out.append(ParameterSpec(name, nominal, nominal - half, nominal + half, unit, half))
    return out


def state_names(nav: bool) -> tuple[str, ...]:
    """Initial-state names of one segment: velocity (NED or body), Euler angles, NED position."""
    vel = ("vel_n", "vel_e", "vel_d") if nav else ("vel_u", "vel_v", "vel_w")
    return vel + ("roll", "pitch", "yaw", "pos_n", "pos_e", "pos_d")


#: half-widths of the nuisance parameters' bounds (their units)
_STATE_HALF = {"vel": 5.0, "roll": 0.2, "pitch": 0.2, "yaw": 0.3, "pos": 30.0}
_OUT_BIAS_HALF = {"m": 20.0, "m/s": 3.0, "rad": 0.1}
_OUT_GAIN_HALF = 0.2
#: a wind drifting by up to 36 m/s over an hour (m/s^2)
_WIND_RATE_HALF = 0.01
#: the pitot channel (:mod:`fprlog.model.channels`): its gain is the pressure scale of the
#: configured airspeed ratio, which on a new airframe can be off by +-40 % (ArduPilot's
#: default ARSPD_RATIO 2 against calibrated ratios of 1.5-3), and its bias the zero offset
#: left after the autopilot zeroes the sensor at start-up (ArduPilot, PX4 both do): up to
#: 5 Pa at the default ratio (m^2/s^2)
_PITOT_GAIN_HALF = 0.4
_PITOT_BIAS_HALF = 10.0
#: half-width (m) of a GPS lever arm's bounds about the configured value: an antenna is
#: placed within tens of centimetres of the flight controller on small airframes, and a
#: misconfigured offset (a sign, cm for m) is off by about as much; the identifiability
#: rule's range (a lever arm is identifiable when its 1-sigma is at most a tenth of this)
GPS_LEVER_HALF = 0.5


def nuisance_spec(kind: str, name: str, nominal: float, *, time_offset_max: float = 0.5,
                  wind_max: float = 30.0) -> ParameterSpec:
    """Spec of a nuisance parameter.

    Parameters
    ----------
    kind : {"state", "out_gain", "out_bias", "time_offset", "wind", "wind_rate", "gps_lever"}
        The family.
    name : str
        Full parameter name (e.g. ``seg0.vel_n``, ``out.yaw.bias``).
    nominal : float
        Nominal value (the initial state taken from the data, 1 or 0 for
        output gains and biases, 0 for time offset and wind, the configured lever arm).
    time_offset_max, wind_max : float
        Bound half-widths (s, m/s).
    """
    if kind == "state":
        state = name.split(".", 1)[1]
        half = _STATE_HALF["vel" if state.startswith("vel") else
                           "pos" if state.startswith("pos") else state]
        unit = "m/s" if state.startswith("vel") else "m" if state.startswith("pos") else "rad"
    elif kind == "out_bias" and name.split(".")[1] == "pitot_airspeed":
        unit, half = "m^2/s^2", _PITOT_BIAS_HALF
    elif kind == "out_bias":
        unit = CHANNEL_UNITS[name.split(".")[1]]
        half = _OUT_BIAS_HALF[unit]
    elif kind == "out_gain" and name.split(".")[1] == "pitot_airspeed":
        unit, half = "1", _PITOT_GAIN_HALF
    elif kind == "out_gain":
        unit, half = "1", _OUT_GAIN_HALF
    elif kind == "time_offset":
        unit, half = "s", time_offset_max
    elif kind == "wind":
        unit, half = "m/s", wind_max
    elif kind == "wind_rate":
        unit, half = "m/s^2", _WIND_RATE_HALF
    elif kind == "gps_lever":
        unit, half = "m", GPS_LEVER_HALF
    else:
        raise ValueError(f"unknown parameter kind {kind!r}")
    return ParameterSpec(name, float(nominal), float(nominal) - half, float(nominal) + half,
                         unit, half)
