"""The data of one time window the model is fitted to: IMU inputs and measured outputs.

A :class:`Segment` holds the IMU samples that drive the model, the nominal initial
state, and one or more :class:`MeasurementGroup` (outputs sampled together on one
clock: GPS position and velocity, attitude, air data). Build one from a
:class:`fprlog.prepare.PreparedFlight` with :func:`segment_from_prepared`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from fprlog.errors import InsufficientDataError, MissingStreamError
from fprlog.geodesy import earth_rate_ned
from fprlog.model.channels import channel_code

__all__ = ["MeasurementGroup", "Segment", "segment_from_prepared", "airspeed_channel",
           "VANE_CHANNELS", "GPS_GROUP"]

#: name of the group the GPS time offset applies to
GPS_GROUP = "gps"


@dataclass
class MeasurementGroup:
    """Outputs sampled at the same times.

    Parameters
    ----------
    name : str
        ``gps`` (the GPS time offset applies to it), ``attitude``, ``air`` or any label.
    time : ndarray (k,)
        Sample times (s) on the IMU clock, strictly increasing.
    values : dict of channel name -> ndarray (k,)
        Measured values in the channel's unit (NaN = missing sample).
    sigma : dict of channel name -> float or ndarray (k,), optional
        Noise standard deviation of each channel; missing ones are estimated from
        the data (:func:`fprlog.model.channels.estimate_noise_sigma`).
    """

    name: str
    time: np.ndarray
    values: dict[str, np.ndarray]
    sigma: dict[str, float | np.ndarray] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.time = np.asarray(self.time, dtype=np.float64)
        if self.time.ndim != 1 or np.any(np.diff(self.time) <= 0):
            raise ValueError(f"group {self.name!r}: times must be 1-D and strictly increasing")
        for ch, v in list(self.values.items()):
            channel_code(ch)
            v = np.asarray(v, dtype=np.float64)
            if v.shape != self.time.shape:
                raise ValueError(f"group {self.name!r}: channel {ch!r} has shape {v.shape}, "
                                 f"times {self.time.shape}")
            self.values[ch] = v

    @property
    def channels(self) -> list[str]:
        """Channel names, in insertion order."""
        return list(self.values)

    def window(self, t0: float, t1: float) -> "MeasurementGroup":
        """The samples with ``t0 <= t <= t1``."""
        m = (self.time >= t0) & (self.time <= t1)
        sig = {k: (v[m] if np.ndim(v) else v) for k, v in self.sigma.items()}
        return MeasurementGroup(self.name, self.time[m], {k: v[m] for k, v in self.values.items()},
                                sig)


@dataclass
class Segment:
    """One time window: IMU inputs, nominal initial state, measured outputs.

    Parameters
    ----------
    t : ndarray (N,)
        IMU sample times (s), strictly increasing, ``N >= 4``.
    gyro : ndarray (N, 3)
        Measured body rates (rad/s, FRD).
    accel : ndarray (N, 3)
        Measured specific force (m/s^2, FRD).
    gravity : float
        m/s^2 (down).
    initial_state : ndarray (9,)
        Velocity (NED for the navigation form, body u v w for the body form; m/s),
        roll, pitch, yaw (rad), NED position (m) at ``t[0]``.
    groups : list of MeasurementGroup
        Measured outputs.
    label : str
        For messages.
    earth_rate_ned : ndarray (3,)
        The Earth's rotation in the navigation frame (rad/s,
        :func:`fprlog.geodesy.earth_rate_ned`); zeros (the default) model a flat,
        non-rotating Earth, as the source study and fprlog's own simulator do.
    """

    t: np.ndarray
    gyro: np.ndarray
    accel: np.ndarray
    gravity: float
    initial_state: np.ndarray
    groups: list[MeasurementGroup]
    label: str = ""
    earth_rate_ned: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        self.t = np.asarray(self.t, dtype=np.float64)
        self.gyro = np.asarray(self.gyro, dtype=np.float64).reshape(-1, 3)
        self.accel = np.asarray(self.accel, dtype=np.float64).reshape(-1, 3)
        self.initial_state = np.asarray(self.initial_state, dtype=np.float64).reshape(9)
        self.earth_rate_ned = np.asarray(self.earth_rate_ned, dtype=np.float64).reshape(3)
        n = self.t.size
        if n < 4:
            raise InsufficientDataError(f"segment {self.label}: {n} IMU samples, need >= 4")
        if np.any(np.diff(self.t) <= 0):
            raise ValueError(f"segment {self.label}: IMU times must be strictly increasing")
        if self.gyro.shape[0] != n or self.accel.shape[0] != n:
            raise ValueError(f"segment {self.label}: IMU arrays do not match the {n} times")
        if not (np.all(np.isfinite(self.gyro)) and np.all(np.isfinite(self.accel))):
            raise ValueError(f"segment {self.label}: IMU samples contain NaN or inf")

    @property
    def duration(self) -> float:
        """s."""
        return float(self.t[-1] - self.t[0])


def _interp_at(t: np.ndarray, y: np.ndarray, t0: float, angle: bool = False) -> float:
    yy = np.unwrap(y) if angle else y
    ok = np.isfinite(yy)
    return float(np.interp(t0, t[ok], yy[ok]))


#: the vane channels, in the column order of :attr:`fprlog.prepare.PreparedFlight.vane`
VANE_CHANNELS = ("alpha", "beta")


def airspeed_channel(prep) -> str | None:
    """The model channel of a prepared flight's airspeed: ``pitot_airspeed`` for an
    indicated airspeed (a pitot, modelled linear in pressure), ``airspeed`` for a true one,
    None without airspeed (:mod:`fprlog.model.channels`)."""
    if prep.airspeed is None:
        return None
    return "pitot_airspeed" if prep.airspeed_kind == "indicated" else "airspeed"


def segment_from_prepared(prep, t0: float | None = None, t1: float | None = None, *,
                          nav: bool = True, use_velocity: bool = True, use_attitude: bool = True,
                          use_airspeed: bool = True, use_vanes: bool = True,
                          attitude_sigma: float | None = None,
                          label: str = "", earth_rotation: bool = True) -> Segment:
    """A navigation-form segment from a :class:`fprlog.prepare.PreparedFlight`.

    GPS position (and NED velocity when the log has it and ``use_velocity``) form
    the ``gps`` group with per-sample sigmas from the receiver's ``h_acc`` /
    ``v_acc`` / ``s_acc`` when present; attitude, airspeed and the flow-angle vanes form
    their own groups. An indicated airspeed enters as the ``pitot_airspeed`` channel in
    true-airspeed units (:attr:`fprlog.prepare.PreparedFlight.airspeed_true`), a true one as
    ``airspeed`` (:func:`airspeed_channel`); the vanes as ``alpha`` and ``beta``.
    The nominal initial state is interpolated from GPS and attitude at ``t0``.

    Parameters
    ----------
    prep : PreparedFlight
        The prepared flight (``fprlog.prepare``).
    t0, t1 : float, optional
        Window (s); default the whole flight.
    nav : bool
        Only the navigation form is supported for logs (body velocity is not measured).
    use_velocity, use_attitude, use_airspeed, use_vanes : bool
        Which outputs to fit.
    attitude_sigma : float, optional
        Attitude noise (rad); default estimated from the data.
    label : str
        For messages.
    earth_rotation : bool
        Model the Earth's rotation at the flight's reference latitude (what a real
        gyro senses, and the Coriolis acceleration); False for a flat, non-rotating
        Earth (logs from generators that leave it out).

    Raises
    ------
    MissingStreamError
        No GPS position in the window.
    InsufficientDataError
        Too few samples.
    """
    if not nav:
        raise ValueError("logs give NED velocity, not body velocity: use the navigation form")
    t0 = float(prep.t_imu[0]) if t0 is None else float(t0)
    t1 = float(prep.t_imu[-1]) if t1 is None else float(t1)
    w = prep.window(t0, t1)
    if w.t_gps is None or w.t_gps.size < 2:
        raise MissingStreamError(f"segment {label or (t0, t1)}: no GPS position in the window")
    t = w.t_imu
    groups = []
    gvals = {"pos_n": w.pos_ned[:, 0], "pos_e": w.pos_ned[:, 1], "pos_d": w.pos_ned[:, 2]}
    gsig: dict[str, float | np.ndarray] = {}
    if w.gps_h_acc is not None and np.all(np.isfinite(w.gps_h_acc)):
        gsig.update(pos_n=np.maximum(w.gps_h_acc, 0.05), pos_e=np.maximum(w.gps_h_acc, 0.05))
    if w.gps_v_acc is not None and np.all(np.isfinite(w.gps_v_acc)):
        gsig["pos_d"] = np.maximum(w.gps_v_acc, 0.05)
    have_vel = w.vel_ned is not None and use_velocity
    if have_vel:
        for k, ch in enumerate(("vel_n", "vel_e", "vel_d")):
            if np.any(np.isfinite(w.vel_ned[:, k])):
                gvals[ch] = w.vel_ned[:, k]
                if w.gps_s_acc is not None and np.all(np.isfinite(w.gps_s_acc)):
                    gsig[ch] = np.maximum(w.gps_s_acc, 0.02)
    groups.append(MeasurementGroup("gps", w.t_gps, gvals, gsig))
    if use_attitude and w.t_att is not None and w.t_att.size >= 2:
        av = {"roll": w.euler[:, 0], "pitch": w.euler[:, 1], "yaw": w.euler[:, 2]}
        asig = {} if attitude_sigma is None else {k: attitude_sigma for k in av}
        groups.append(MeasurementGroup("attitude", w.t_att, av, asig))
    if use_airspeed and w.t_airspeed is not None and w.t_airspeed.size >= 2:
        groups.append(MeasurementGroup("air", w.t_airspeed,
                                       {airspeed_channel(w): w.airspeed_true}))
    if use_vanes and w.t_vane is not None and w.t_vane.size >= 2:
        vv = {c: w.vane[:, k] for k, c in enumerate(VANE_CHANNELS)
              if np.count_nonzero(np.isfinite(w.vane[:, k])) >= 2}
        if vv:
            groups.append(MeasurementGroup("vane", w.t_vane, vv))
    pos0 = [_interp_at(w.t_gps, w.pos_ned[:, k], t[0]) for k in range(3)]
    if have_vel and np.all(np.isfinite(w.vel_ned[:, :2])):
        vel0 = [_interp_at(w.t_gps, w.vel_ned[:, k], t[0]) if np.any(np.isfinite(w.vel_ned[:, k]))
                else 0.0 for k in range(3)]
    else:
        vel0 = [float(np.polyfit(w.t_gps[:5] - t[0], w.pos_ned[:5, k], 1)[0]) for k in range(3)]
    if w.t_att is not None and w.t_att.size >= 2:
        att0 = [_interp_at(w.t_att, w.euler[:, k], t[0], angle=k != 1) for k in range(3)]
        att0[0] = float(np.angle(np.exp(1j * att0[0])))
        att0[2] = float(np.angle(np.exp(1j * att0[2])))
    else:
        att0 = [0.0, 0.0, float(np.arctan2(vel0[1], vel0[0]))]
    omega = earth_rate_ned(prep.ref[0]) if earth_rotation else np.zeros(3)
    return Segment(t, w.gyro, w.accel, float(w.gravity), np.array(vel0 + att0 + pos0), groups,
                   label=label, earth_rate_ned=omega)

