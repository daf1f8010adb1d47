"""The named flight profiles: the source study's M1-M3, a fixed-wing mission, multirotor flights.

Fixed wing (:class:`FixedWingProfile`): speed V, flight-path angle gamma and
track chi are smooth signals; the velocity is v_ned = V [cos(gamma) cos(chi),
cos(gamma) sin(chi), -sin(gamma)]. The attitude is built from the wind axes,
R_nb = Rz(chi) Ry(gamma) Rx(mu) Rz(-beta) Ry(alpha), so that (with zero wind)
the body velocity is exactly V [cos(alpha) cos(beta), sin(beta), sin(alpha) cos(beta)].
The bank mu about the velocity vector is the coordinated-turn bank
atan(V chi' cos(gamma) / g) plus optional aileron inputs.

Multirotor (:class:`MultirotorProfile`): velocity components and yaw are smooth
signals; roll and pitch are those that put the thrust (body -z) along
g_ned - a_ned, so the specific force is purely along body z, as for an ideal
rotorcraft without rotor drag (its x and y accelerometer gains are therefore
not identifiable from this profile; its biases are, through the yaw changes).
``copter`` stays near 1 g on z as well; ``copter_cal`` is the same flight with
vertical "throttle pumps" added, the calibration flight that separates the z
accelerometer bias from the z gain.

Timelines are fixed (times in s from the start); ``duration_s`` cuts them or
extends them with the final state. ``seed`` draws small gust-like wiggles and
the initial heading.
"""

from __future__ import annotations

import numpy as np

from fprlog.geodesy import normal_gravity
from fprlog.sim.signals import Signal, Transition, doublet, ramp, step
from fprlog.sim.trajectory import STUDY_GRAVITY, Profile

__all__ = ["FixedWingProfile", "MultirotorProfile", "make_profile", "PROFILE_NAMES", "build",
           "vertical_pumps", "STUDY_REF", "SITL_REF"]

#: the profiles :func:`make_profile` knows
PROFILE_NAMES = ("m1", "m2", "m3", "plane", "copter", "copter_cal")
#: NED origin of m1-m3: above Belo Horizonte (UFMG, where the study was written), h in m
STUDY_REF = (-19.8513, -43.9506, 1500.0)
#: ground height there (m): Pampulha airport (SBBH) elevation, about 789 m
STUDY_HOME_HEIGHT = 789.0
#: NED origin of plane / copter: ArduPilot SITL's default home (Canberra), 100 m / 10 m up
SITL_REF = (-35.363261, 149.165230, 584.0)

_D = np.pi / 180.0


class FixedWingProfile(Profile):
    """Fixed-wing flight from speed, flight-path, track, alpha, beta and aileron signals.

    Parameters
    ----------
    name : str
    duration_s : float
    speed, gamma, chi, alpha, beta, aileron_bank : Signal
        m/s and rad. ``chi`` must be C3 as a signal of its rate (use ramps) since
        the coordinated bank uses chi''.
    **kwargs
        ``wind_ned``, ``gravity``, ``ref`` of :class:`Profile`.
    """

    vehicle = "fixed_wing"

    def __init__(self, name: str, duration_s: float, *, speed: Signal, gamma: Signal,
                 chi: Signal, alpha: Signal, beta: Signal, aileron_bank: Signal,
                 default_imu_rate: float = 50.0, **kwargs) -> None:
        super().__init__(**kwargs)
        self.name, self.duration_s, self.default_imu_rate = name, float(duration_s), default_imu_rate
        self.speed, self.gamma, self.chi = speed, gamma, chi
        self.alpha, self.beta, self.aileron_bank = alpha, beta, aileron_bank

    def breakpoints(self) -> list[float]:
        sigs = (self.speed, self.gamma, self.chi, self.alpha, self.beta, self.aileron_bank)
        return sorted({b for s in sigs for b in s.breakpoints})

    def velocity_ned(self, t: np.ndarray) -> np.ndarray:
        V, gam, chi = self.speed(t), self.gamma(t), self.chi(t)
        return V[..., None] * np.stack([np.cos(gam) * np.cos(chi), np.cos(gam) * np.sin(chi),
                                        -np.sin(gam)], axis=-1)

    def _motion(self, t: np.ndarray):
        V, dV = self.speed.derivatives(t, 1)
        gam, dgam = self.gamma.derivatives(t, 1)
        chi, dchi, ddchi = self.chi.derivatives(t, 2)
        cg, sg, cc, sc = np.cos(gam), np.sin(gam), np.cos(chi), np.sin(chi)
        d = np.column_stack([cg * cc, cg * sc, -sg])
        dd = np.column_stack([-sg * dgam * cc - cg * sc * dchi,
                              -sg * dgam * sc + cg * cc * dchi,
                              -cg * dgam])
        vel = V[:, None] * d
        acc = dV[:, None] * d + V[:, None] * dd
        g = self.gravity
        x = V * dchi * cg / g
        dx = (dV * dchi * cg + V * ddchi * cg - V * dchi * sg * dgam) / g
        ail, dail = self.aileron_bank.derivatives(t, 1)
        mu, dmu = np.arctan(x) + ail, dx / (1.0 + x * x) + dail
        alpha, dalpha = self.alpha.derivatives(t, 1)
        beta, dbeta = self.beta.derivatives(t, 1)
        factors = [(2, chi, dchi), (1, gam, dgam), (0, mu, dmu), (2, -beta, -dbeta),
                   (1, alpha, dalpha)]
        return vel, acc, factors


class MultirotorProfile(Profile):
    """Multirotor flight from NED velocity and yaw signals; tilt follows the thrust.

    Roll and pitch solve R_nb e3 = w / |w| with w = g_ned - a_ned: in the
    heading frame w_h = Rz(psi)^T w = |w| [sin(theta) cos(phi), -sin(phi),
    cos(theta) cos(phi)], so theta = atan2(w_hx, w_hz) and
    phi = atan2(-w_hy, hypot(w_hx, w_hz)); their rates follow from the jerk.

    Parameters
    ----------
    name : str
    duration_s : float
    vel_n, vel_e, vel_d : Signal
        m/s.
    yaw : Signal
        rad.
    """

    vehicle = "quadrotor"

    def __init__(self, name: str, duration_s: float, *, vel_n: Signal, vel_e: Signal,
                 vel_d: Signal, yaw: Signal, default_imu_rate: float = 50.0, **kwargs) -> None:
        super().__init__(**kwargs)
        self.name, self.duration_s, self.default_imu_rate = name, float(duration_s), default_imu_rate
        self.vel = (vel_n, vel_e, vel_d)
        self.yaw = yaw

    def breakpoints(self) -> list[float]:
        return sorted({b for s in (*self.vel, self.yaw) for b in s.breakpoints})

    def velocity_ned(self, t: np.ndarray) -> np.ndarray:
        return np.stack([s(t) for s in self.vel], axis=-1)

    def _motion(self, t: np.ndarray):
        der = np.stack([s.derivatives(t, 2) for s in self.vel], axis=-1)   # (3, n, 3)
        vel, acc, jerk = der
        psi, dpsi = self.yaw.derivatives(t, 1)
        wn, we, wz = -acc[:, 0], -acc[:, 1], self.gravity - acc[:, 2]
        dwn, dwe, dwz = -jerk[:, 0], -jerk[:, 1], -jerk[:, 2]
        c, s = np.cos(psi), np.sin(psi)
        wx, wy = c * wn + s * we, -s * wn + c * we
        dwx = dpsi * wy + c * dwn + s * dwe
        dwy = -dpsi * wx - s * dwn + c * dwe
        theta = np.arctan2(wx, wz)
        dtheta = (wz * dwx - wx * dwz) / (wx * wx + wz * wz)
        h = np.hypot(wx, wz)
        dh = (wx * dwx + wz * dwz) / h
        phi = np.arctan2(-wy, h)
        dphi = (-h * dwy + wy * dh) / (h * h + wy * wy)
        return vel, acc, [(2, psi, dpsi), (1, theta, dtheta), (0, phi, dphi)]


def _wiggles(rng: np.random.Generator, t_end: float, n: int, sigma: float,
             dur: tuple[float, float] = (1.0, 3.0)) -> Signal:
    """``n`` gust-like pairs of small smooth steps (out and back) of std ``sigma``."""
    trs = []
    for t0, d, a, hold in zip(rng.uniform(1.0, max(t_end - 8.0, 2.0), n), rng.uniform(*dur, n),
                              rng.normal(0.0, sigma, n), rng.uniform(0.5, 3.0, n)):
        trs += [Transition(float(t0), float(d), float(a)),
                Transition(float(t0 + d + hold), float(d), -float(a))]
    return Signal(transitions=tuple(trs))


def _study(kind: str, rng: np.random.Generator, wind_ned) -> FixedWingProfile:
    """M1, M2, M3: 55 s at 20 Hz (1101 samples, the study's ~1100), 50 m/s, study gravity."""
    T = 55.0
    heading = float(rng.uniform(-np.pi, np.pi))
    speed = Signal(50.0) + _wiggles(rng, T, 3, 0.3)
    gamma = _wiggles(rng, T, 4, 0.1 * _D)
    chi = Signal(heading) + Signal(transitions=tuple(
        Transition(tr.t0, tr.duration, tr.amplitude, "ramp")
        for tr in _wiggles(rng, T, 3, 0.2 * _D).transitions))
    alpha = Signal(3.0 * _D) + _wiggles(rng, T, 4, 0.1 * _D)
    beta = _wiggles(rng, T, 3, 0.1 * _D)
    bank = _wiggles(rng, T, 4, 0.3 * _D)
    if kind == "m2":
        alpha = alpha + doublet(15.0, 1.0, 2.5 * _D, 0.3)
        gamma = gamma + doublet(16.0, 3.0, 3.0 * _D, 1.5)
        speed = speed + step(18.0, 3.0, -1.5) + step(25.0, 4.0, 1.5)
    elif kind == "m3":
        rate = 6.0 * _D                       # ~28 deg bank at 50 m/s
        chi = chi + ramp(8.0, 3.0, -rate, hold=12.0) + ramp(30.0, 3.0, rate, hold=12.0)
        gamma = gamma + step(8.0, 3.0, -4.0 * _D) + step(23.0, 3.0, 4.0 * _D) \
            + step(30.0, 3.0, 4.0 * _D) + step(45.0, 3.0, -4.0 * _D)
        alpha = alpha + step(8.0, 3.0, 0.5 * _D) + step(23.0, 3.0, -0.5 * _D) \
            + step(30.0, 3.0, 0.5 * _D) + step(45.0, 3.0, -0.5 * _D)
    return FixedWingProfile(kind, T, speed=speed, gamma=gamma, chi=chi, alpha=alpha, beta=beta,
                            aileron_bank=bank, default_imu_rate=20.0, wind_ned=wind_ned,
                            gravity=STUDY_GRAVITY, ref=STUDY_REF)


def _plane(rng: np.random.Generator, wind_ned) -> FixedWingProfile:
    """A 300 s fixed-wing mission: climb, turns both ways, doublets, speed changes, roll sequence."""
    T = 300.0
    heading = float(rng.uniform(-np.pi, np.pi))
    speed = (Signal(50.0) + step(140.0, 6.0, -8.0) + step(200.0, 6.0, 13.0)
             + step(262.0, 6.0, -5.0) + _wiggles(rng, T, 12, 0.5))
    gamma = (step(20.0, 3.0, 6.0 * _D) + step(45.0, 3.0, -6.0 * _D)
             + step(170.0, 3.0, -5.0 * _D) + step(192.0, 3.0, 5.0 * _D)
             + _wiggles(rng, T, 15, 0.3 * _D))
    rate = 8.0 * _D                           # ~35 deg bank at 50 m/s
    chi = (Signal(heading) + ramp(60.0, 2.0, -rate, hold=20.5)        # left 180 deg
           + ramp(100.0, 2.0, rate, hold=31.75)                       # right 270 deg
           + ramp(215.0, 1.5, 10 * _D, hold=1.5)                      # roll sequence:
           + ramp(220.0, 1.5, -10 * _D, hold=4.5)                     # bank to bank,
           + ramp(229.0, 1.5, 10 * _D, hold=1.5)                      # net 0 deg
           + ramp(272.0, 2.0, -rate, hold=9.25))                      # left 90 deg
    alpha = (Signal(3.0 * _D) + doublet(50.0, 1.0, 2.0 * _D, 0.3) + doublet(130.0, 1.0, 2.0 * _D, 0.3)
             + doublet(250.0, 0.8, 2.5 * _D, 0.25) + step(140.0, 6.0, 1.5 * _D)
             + step(200.0, 6.0, -2.0 * _D) + _wiggles(rng, T, 15, 0.3 * _D))
    beta = (doublet(155.0, 1.5, 3.0 * _D, 0.4) + doublet(245.0, 1.2, 3.0 * _D, 0.4)
            + _wiggles(rng, T, 12, 0.3 * _D))
    bank = (doublet(90.0, 1.5, 15.0 * _D, 1.0) + doublet(160.0, 1.5, -15.0 * _D, 1.0)
            + _wiggles(rng, T, 15, 1.0 * _D))
    lat, lon, h = SITL_REF
    return FixedWingProfile("plane", T, speed=speed, gamma=gamma, chi=chi, alpha=alpha, beta=beta,
                            aileron_bank=bank, default_imu_rate=50.0, wind_ned=wind_ned,
                            gravity=float(normal_gravity(lat, h + 100.0)),
                            ref=(lat, lon, h + 100.0))


def _copter(rng: np.random.Generator, wind_ned) -> MultirotorProfile:
    """A 240 s multirotor flight: hover, translations, climbs, yaw turns, attitude steps."""
    T = 240.0
    vn = (step(15.0, 3.0, 5.0) + step(30.0, 3.0, -5.0)                 # north and stop
          + step(95.0, 3.0, -4.0) + step(110.0, 3.0, 4.0)              # box leg south
          + step(145.0, 2.0, 2.0) + step(149.0, 2.0, -4.0) + step(153.0, 2.0, 2.0)  # pitch steps
          + step(195.0, 3.0, 3.0) + step(215.0, 3.0, -3.0)             # during a yaw turn
          + _wiggles(rng, T, 15, 0.3))
    ve = (step(45.0, 3.0, 4.0) + step(60.0, 3.0, -4.0)
          + step(112.0, 3.0, -4.0) + step(127.0, 3.0, 4.0)
          + step(160.0, 2.0, 2.0) + step(164.0, 2.0, -4.0) + step(168.0, 2.0, 2.0)  # roll steps
          + _wiggles(rng, T, 15, 0.3))
    vd = (step(65.0, 3.0, -2.0) + step(75.0, 3.0, 2.0)
          + step(175.0, 3.0, 1.5) + step(185.0, 3.0, -1.5) + _wiggles(rng, T, 8, 0.15))
    yaw = (Signal(float(rng.uniform(-np.pi, np.pi)))
           + ramp(35.0, 1.0, 30 * _D, hold=2.0)                        # +90 deg
           + ramp(80.0, 1.0, -30 * _D, hold=5.0)                       # -180 deg
           + ramp(130.0, 1.0, 45 * _D, hold=7.0)                       # +360 deg
           + ramp(195.0, 2.0, 20 * _D, hold=11.5)                      # +270 deg, translating
           + _wiggles(rng, T, 10, 3.0 * _D))
    lat, lon, h = SITL_REF
    return MultirotorProfile("copter", T, vel_n=vn, vel_e=ve, vel_d=vd, yaw=yaw,
                             default_imu_rate=50.0, wind_ned=wind_ned,
                             gravity=float(normal_gravity(lat, h + 10.0)),
                             ref=(lat, lon, h + 10.0))


#: the calibration pumps of ``copter_cal``: every PUMP_EVERY_S seconds from 5 s on
PUMP_EVERY_S, PUMP_SPEED, PUMP_RISE_S, PUMP_HOLD_S = 15.0, 2.5, 1.8, 1.5


def vertical_pumps(times, *, speed: float = PUMP_SPEED, rise: float = PUMP_RISE_S,
                   hold: float = PUMP_HOLD_S) -> Signal:
    """Vertical-velocity "throttle pumps" (NED ``vel_d``, m/s) starting at each of ``times`` (s).

    Each pump climbs at ``speed`` (m/s), stops, descends at ``speed`` and stops: four
    smooth steps of ``rise`` seconds with holds of ``hold`` seconds between them, so
    ``4 rise + 3 hold`` seconds long, ``speed (rise + hold)`` metres up and back down.
    The septic smoothstep's peak slope is 35/16, so each edge peaks at
    ``35/16 speed / rise`` m/s^2 (3.0 m/s^2, 0.3 g, with the defaults).
    """
    sig = Signal(0.0)
    for t0 in times:
        t = float(t0)
        for amp in (-speed, speed, speed, -speed):
            sig = sig + step(t, rise, amp)
            t += rise + hold
    return sig


def _copter_cal(rng: np.random.Generator, wind_ned) -> MultirotorProfile:
    """``copter`` plus a vertical pump (:func:`vertical_pumps`) every ``PUMP_EVERY_S`` seconds.

    The copter's own random details are drawn first, so with the same seed the two
    flights differ by the pumps only.
    """
    prof = _copter(rng, wind_ned)
    vn, ve, vd = prof.vel
    span = 4 * PUMP_RISE_S + 3 * PUMP_HOLD_S
    starts = np.arange(5.0, prof.duration_s - span, PUMP_EVERY_S)
    prof.vel = (vn, ve, vd + vertical_pumps(starts))
    prof.name = "copter_cal"
    return prof


def build(key: str, *, seed: int, duration_s: float | None, wind_ned) -> Profile:
    """Construct profile ``key`` (lower-case name) for :func:`make_profile`."""
    rng = np.random.default_rng(seed)
    if key in ("m1", "m2", "m3"):
        prof: Profile = _study(key, rng, wind_ned)
        prof.home_height = STUDY_HOME_HEIGHT
    elif key == "plane":
        prof = _plane(rng, wind_ned)
        prof.home_height = SITL_REF[2]
    elif key == "copter_cal":
        prof = _copter_cal(rng, wind_ned)
        prof.home_height = SITL_REF[2]
    else:
        prof = _copter(rng, wind_ned)
        prof.home_height = SITL_REF[2]
    if duration_s is not None:
        prof.duration_s = float(duration_s)
    return prof


def make_profile(name: str, *, seed: int = 0, duration_s: float | None = None,
                 wind_ned=(0.0, 0.0, 0.0)) -> Profile:
    """Build a named profile (case-insensitive): ``m1``, ``m2``, ``m3``, ``plane``, ``copter``,
    ``copter_cal``.

    Parameters
    ----------
    name : str
        Profile name; see :data:`PROFILE_NAMES` and ``docs/simulator.md``.
    seed : int
        Seeds the small random details (turbulence-like wiggles, timing jitter)
        so that different seeds give different but equally shaped flights.
    duration_s : float, optional
        Stretch or shrink the profile's timeline to this length (s).
    wind_ned : sequence of 3 float
        Constant wind (m/s, NED); it changes airspeed and flow angles only.

    Raises
    ------
    ValueError
        Unknown name or non-positive duration.
    """
    key = str(name).strip().lower()
    if key not in PROFILE_NAMES:
        raise ValueError(f"unknown profile {name!r}; choose one of {', '.join(PROFILE_NAMES)}")
    if duration_s is not None and not duration_s > 0:
        raise ValueError(f"duration must be > 0 s, got {duration_s}")
    return build(key, seed=seed, duration_s=duration_s, wind_ned=wind_ned)
