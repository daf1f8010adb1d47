"""FlightLog: one typed container of a flight's streams, independent of the autopilot.

Units are SI throughout and stated once here; readers convert on the way in. One
exception: the magnetic field is in milligauss (mGauss; 1 mGauss = 0.1 uT = 1e-7 T), the
unit of ArduPilot's COMPASS_OFS parameters, so that offsets read and written need no
conversion.

=================  ==========================================================
stream kind        columns (unit)
=================  ==========================================================
``imu``            gyro_x, gyro_y, gyro_z (rad/s, body FRD);
                   accel_x, accel_y, accel_z (specific force, m/s^2, body FRD);
                   temperature (degC, the IMU's own sensor; only where the
                   log holds it, NaN where a message did not send it)
``gps``            lat (deg), lon (deg), height (m above the WGS-84
                   ellipsoid where the log gives it, else above mean sea
                   level: see ``Stream.notes``), vel_n, vel_e, vel_d (m/s,
                   NaN when not logged), fix_type (0-6, MAVLink GPS_FIX_TYPE),
                   satellites (count), h_acc, v_acc (m), s_acc (m/s)
``attitude``       roll, pitch, yaw (rad, ZYX Euler angles NED -> body)
``airspeed``       airspeed (m/s, the value as logged); notes["airspeed_kind"]
                   ``"indicated"`` (ArduPilot ARSP / VFR_HUD, PX4
                   indicated_airspeed_m_s: equivalent airspeed, before any
                   scale) or ``"true"``; optional diff_pressure (Pa, the
                   pitot's differential pressure), temperature (degC, the
                   airspeed sensor's), true_airspeed (m/s, PX4's)
``mag``            mag_x, mag_y, mag_z (mGauss, not SI: see above; body FRD):
                   the RAW field, with the calibration that was in effect
                   during the flight undone (``notes["calibration_in_effect"]``
                   the logged parameters applied, ``notes["undone"]`` True
                   when the reader converted a corrected field back,
                   ``notes["logged_units"]``, ``notes["saturated"]``...; see
                   docs/readers.md); one stream per compass in
                   ``FlightLog.mag``
``extra["motor_    throttle (1, 0..1) and/or current (A, battery current):
load"]``           what drives the compass's motor interference (tlog
                   VFR_HUD.throttle / 100, SYS_STATUS.current_battery;
                   DataFlash CTUN.ThO, BAT/CURR.Curr; ULog actuator
                   outputs, battery_status.current_a); columns the log
                   lacks are omitted
``onboard_bias``   gyro_bias_x|y|z (rad/s), accel_bias_x|y|z (m/s^2), in
                   fprlog's convention measured = gain * true + bias (NaN
                   where the estimator does not give that axis)
``extra["vehicle_  armed (1.0 / 0.0), landed (1.0 on the ground, 0.0 in the
state"]``          air, NaN where the log does not say): one row per change,
                   the state holding until the next row; see
                   :mod:`fprlog.io._vehicle_state` for the sources per format
``extra["baro-     pressure (Pa, static), temperature (degC, the barometer's
meter"]``          or PX4's ambient one; NaN where not measured), density
                   (kg/m^3, only where the autopilot logs it: PX4 rho);
                   DataFlash BARO, tlog SCALED_PRESSURE, ULog vehicle_air_data
``extra["flow_     alpha, beta (rad): angle of attack and sideslip measured by
angles"]``         vanes (PX4 airflow_aoa / airflow_slip, the CSV study
                   layout's alpha, beta); NaN where a vane is absent or did
                   not sample
``extra["onboard_  alpha, beta (rad) the autopilot *computed* (ArduPilot AOA,
flow_angles"]``    AOA_SSA): a comparison, never a sensor to calibrate
``extra["onboard_  wind_n, wind_e (m/s; tlog also wind_d): NED components of
wind"]``           the air's velocity over the ground (the direction the wind
                   blows toward), the autopilot's estimate; notes["source"]
``extra["onboard_  the autopilot's in-flight airspeed calibration: ratio
airspeed_          (ArduPilot's ARSPD_RATIO estimate, with eas2tas and
scale"]``          diff_pressure Pa) or tas_scale (PX4's ASPD_SCALE estimate,
                   with wind_n, wind_e); notes["what"] says which
=================  ==========================================================

Parameters (``FlightLog.params``) keep every parameter the log holds, among them the
airspeed sensor's: ArduPilot ``ARSPD_RATIO``, ``ARSPD_OFFSET``, ``ARSPD_AUTOCAL``,
``ARSPD_TYPE`` (``ARSPD2_*`` for a second sensor), PX4 ``ASPD_SCALE_1`` (older
``ASPD_SCALE``).

Time: every stream's ``time`` is float64 seconds on one common base, the
autopilot's boot clock (``TimeUS``, ``time_boot_ms``, ``time_usec``, ULog
``timestamp``), so streams from one log can be compared directly. Telemetry
logs (tlog) also keep the receiver's wall-clock stamp of each record in the
column ``wall_time`` (s since the Unix epoch).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Iterator

import numpy as np

__all__ = [
    "Repairs",
    "Stream",
    "FlightLog",
    "IMU_COLUMNS",
    "GPS_COLUMNS",
    "ATTITUDE_COLUMNS",
    "AIRSPEED_COLUMNS",
    "BIAS_COLUMNS",
    "MAG_COLUMNS",
    "MAG_UNIT",
]

IMU_COLUMNS = ("gyro_x", "gyro_y", "gyro_z", "accel_x", "accel_y", "accel_z")
GPS_COLUMNS = ("lat", "lon", "height", "vel_n", "vel_e", "vel_d", "fix_type",
               "satellites", "h_acc", "v_acc", "s_acc")
ATTITUDE_COLUMNS = ("roll", "pitch", "yaw")
AIRSPEED_COLUMNS = ("airspeed",)
BIAS_COLUMNS = ("gyro_bias_x", "gyro_bias_y", "gyro_bias_z",
                "accel_bias_x", "accel_bias_y", "accel_bias_z")
MAG_COLUMNS = ("mag_x", "mag_y", "mag_z")
#: the magnetic field's unit, the one exception to SI (ArduPilot's COMPASS_OFS unit)
MAG_UNIT = "mGauss"

UNITS = {
    **{c: "rad/s" for c in IMU_COLUMNS[:3]},
    **{c: "m/s^2" for c in IMU_COLUMNS[3:]},
    "lat": "deg", "lon": "deg", "height": "m",
    "vel_n": "m/s", "vel_e": "m/s", "vel_d": "m/s",
    "fix_type": "1", "satellites": "1", "h_acc": "m", "v_acc": "m", "s_acc": "m/s",
    "roll": "rad", "pitch": "rad", "yaw": "rad", "airspeed": "m/s",
    **{c: "rad/s" for c in BIAS_COLUMNS[:3]},
    **{c: "m/s^2" for c in BIAS_COLUMNS[3:]},
    "wall_time": "s",
    "temperature": "degC",
    "armed": "1", "landed": "1",
    "diff_pressure": "Pa", "true_airspeed": "m/s", "pressure": "Pa", "density": "kg/m^3",
    "alpha": "rad", "beta": "rad", "wind_n": "m/s", "wind_e": "m/s", "wind_d": "m/s",
    "ratio": "1", "tas_scale": "1", "eas2tas": "1",
    **{c: MAG_UNIT for c in MAG_COLUMNS},
    "throttle": "1", "current": "A",
}


@dataclass
class Repairs:
    """What was repaired in one stream while reading and preparing it.

    Attributes
    ----------
    duplicate_timestamps : int
        Samples dropped because their time stamp repeated the previous one.
    backward_timestamps : int
        Samples dropped because their time stamp went backwards.
    corrupt_packets : int
        Packets or records of this stream that failed their CRC or could not be decoded.
    invalid_values : int
        Samples dropped for NaN/inf or out-of-range values.
    gaps : list of (float, float)
        (start time s, length s) of each gap longer than the gap threshold.
    notes : list of str
        Anything else worth telling the user.
    """

    duplicate_timestamps: int = 0
    backward_timestamps: int = 0
    corrupt_packets: int = 0
    invalid_values: int = 0
    gaps: list[tuple[float, float]] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    def total_dropped(self) -> int:
        """Samples removed for any reason (s)."""
        return self.duplicate_timestamps + self.backward_timestamps + self.invalid_values

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready view."""
        return {
            "duplicate_timestamps": self.duplicate_timestamps,
            "backward_timestamps": self.backward_timestamps,
            "corrupt_packets": self.corrupt_packets,
            "invalid_values": self.invalid_values,
            "gaps": [[float(a), float(b)] for a, b in self.gaps],
            "notes": list(self.notes),
        }


@dataclass
class Stream:
    """A time series: numpy columns sharing one float64 time vector (s).

    Parameters
    ----------
    kind : str
        ``imu``, ``gps``, ``attitude``, ``airspeed``, ``onboard_bias``, ``mag`` or any other
        name for extra streams.
    time : ndarray, shape (n,)
        Seconds on the log's common time base.
    columns : dict of str -> ndarray, shape (n,)
        Named SI columns (see the module docstring).
    source : str
        Where the data came from, e.g. ``"RAW_IMU"``, ``"IMU[1]"``, ``"XKF1[0]"``.
    instance : int
        Sensor instance or estimator core (0-based).
    repairs : Repairs
        What was repaired in this stream.
    notes : dict
        Reader-specific facts (e.g. ``{"height_datum": "msl"}``).
    """

    kind: str
    time: np.ndarray
    columns: dict[str, np.ndarray]
    source: str = ""
    instance: int = 0
    repairs: Repairs = field(default_factory=Repairs)
    notes: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.time = np.asarray(self.time, dtype=np.float64)
        n = self.time.shape[0]
        for name, col in list(self.columns.items()):
            col = np.asarray(col)
            if col.shape[0] != n:
                raise ValueError(f"column {name!r} has {col.shape[0]} rows, time has {n}")
            self.columns[name] = col

    def __len__(self) -> int:
        return int(self.time.shape[0])

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    def __contains__(self, name: object) -> bool:
        return name in self.columns

    def stack(self, names: tuple[str, ...] | list[str]) -> np.ndarray:
        """Columns ``names`` side by side, shape (n, len(names)), float64."""
        return np.column_stack([np.asarray(self.columns[c], dtype=np.float64) for c in names])

    @property
    def duration(self) -> float:
        """Time from first to last sample (s); 0 for fewer than two samples."""
        return float(self.time[-1] - self.time[0]) if len(self) > 1 else 0.0

    @property
    def rate_hz(self) -> float:
        """Mean sample rate (Hz): (n - 1) / duration; 0 when undefined."""
        d = self.duration
        return (len(self) - 1) / d if d > 0 else 0.0

    @property
    def median_rate_hz(self) -> float:
        """Rate from the median sample interval (Hz), robust to gaps; 0 when undefined."""
        if len(self) < 2:
            return 0.0
        dt = np.median(np.diff(self.time))
        return float(1.0 / dt) if dt > 0 else 0.0

    @property
    def largest_gap(self) -> float:
        """Longest interval between consecutive samples (s); 0 for fewer than two samples."""
        return float(np.max(np.diff(self.time))) if len(self) > 1 else 0.0

    def select(self, mask: np.ndarray) -> "Stream":
        """A copy holding only the rows where ``mask`` is true (same repairs, notes)."""
        return Stream(self.kind, self.time[mask], {k: v[mask] for k, v in self.columns.items()},
                      self.source, self.instance, self.repairs, dict(self.notes))

    def window(self, t0: float, t1: float) -> "Stream":
        """Rows with ``t0 <= time <= t1`` (s)."""
        return self.select((self.time >= t0) & (self.time <= t1))

    def to_dataframe(self):
        """The stream as a pandas DataFrame indexed by time (s), SI columns named as here."""
        import pandas as pd

        df = pd.DataFrame({k: v for k, v in self.columns.items()},
                          index=pd.Index(self.time, name="time_s"))
        df.attrs.update({"kind": self.kind, "source": self.source, "instance": self.instance,
                         "units": {c: UNITS.get(c, "") for c in self.columns}})
        return df


@dataclass
class FlightLog:
    """Everything fprlog reads from one log, in SI units on one time base.

    Attributes
    ----------
    path : str
        The file read.
    format : str
        Reader name: ``tlog``, ``dataflash``, ``ulog``, ``csv``...
    imu : list of Stream
        One ``imu`` stream per IMU instance, instance 0 first.
    gps : list of Stream
        One ``gps`` stream per receiver.
    attitude : Stream or None
        The autopilot's attitude estimate.
    airspeed : Stream or None
        Airspeed (m/s).
    onboard_bias : list of Stream
        The autopilot's own IMU bias estimates, one stream per estimator core.
    mag : list of Stream
        One ``mag`` stream per compass instance, instance 0 first: the raw field
        (mGauss, body FRD), the calibration in effect recorded in its notes.
    params : dict of str -> float
        Autopilot parameters (last value logged).
    meta : dict
        ``vehicle_type`` (e.g. ``"quadrotor"``, ``"fixed_wing"``, ``"vtol"``),
        ``autopilot`` (``"ardupilot"``, ``"px4"``...), ``firmware``,
        ``system_id``, ``start_wall_time`` (Unix s) and reader-specific facts.
    extra : dict of str -> Stream
        Other streams a reader chose to keep (e.g. ``global_position``, ``wind``).
        ``extra["vehicle_state"]``, where the log says, holds the armed and landed
        state (columns ``armed``, ``landed``; one row per change, sample and hold).
    corrupt_packets : int
        Records the reader could not decode, whatever their stream.
    notes : list of str
        Log-level remarks (e.g. ``"file truncated inside a record"``).
    """

    path: str
    format: str
    imu: list[Stream] = field(default_factory=list)
    gps: list[Stream] = field(default_factory=list)
    attitude: Stream | None = None
    airspeed: Stream | None = None
    onboard_bias: list[Stream] = field(default_factory=list)
    mag: list[Stream] = field(default_factory=list)
    params: dict[str, float] = field(default_factory=dict)
    meta: dict[str, Any] = field(default_factory=dict)
    extra: dict[str, Stream] = field(default_factory=dict)
    corrupt_packets: int = 0
    notes: list[str] = field(default_factory=list)

    def streams(self) -> Iterator[tuple[str, Stream]]:
        """Every stream with a label such as ``imu[0]`` or ``attitude``."""
        for i, s in enumerate(self.imu):
            yield f"imu[{i}]", s
        for i, s in enumerate(self.gps):
            yield f"gps[{i}]", s
        if self.attitude is not None:
            yield "attitude", self.attitude
        if self.airspeed is not None:
            yield "airspeed", self.airspeed
        for i, s in enumerate(self.onboard_bias):
            yield f"onboard_bias[{i}]", s
        for i, s in enumerate(self.mag):
            yield f"mag[{i}]", s
        for k, s in self.extra.items():
            yield k, s

    @property
    def duration(self) -> float:
        """Span from the first to the last sample of any data stream (s); the event series
        ``extra["vehicle_state"]`` (one row per arming or landing change, which may predate
        the data) does not count."""
        data = [s for k, s in self.streams() if len(s) and k != "vehicle_state"]
        starts = [s.time[0] for s in data]
        ends = [s.time[-1] for s in data]
        return float(max(ends) - min(starts)) if starts else 0.0

    def to_dataframes(self) -> dict[str, Any]:
        """Every stream as a pandas DataFrame, keyed as in :meth:`streams`."""
        return {k: s.to_dataframe() for k, s in self.streams()}
