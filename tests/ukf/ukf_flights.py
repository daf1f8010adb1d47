"""Synthetic prepared flights for the UKF tests, from the simulator's exact trajectories.

The IMU is corrupted by :func:`fprlog.sim.sensors.corrupt_imu` (random gains and
biases, white noise); GPS position / velocity and attitude get white noise of
the stated sigma, which is also written into the accuracy fields, so the test
knows what a consistent filter should see.
"""

from __future__ import annotations

import numpy as np

from fprlog.flightlog import FlightLog
from fprlog.prepare import PreparedFlight
from fprlog.sim.sensors import ImuNoise, SensorErrors, corrupt_imu
from fprlog.sim.profiles import make_profile


def synthetic_flight(profile: str, seed: int, *, t0: float = 0.0, t1: float = 120.0,
                     imu_rate: float = 50.0, gps_rate: float = 5.0, att_rate: float = 10.0,
                     noise: ImuNoise | None = None, gps_sigma=(0.5, 0.8), vel_sigma: float = 0.1,
                     att_sigma: float = np.radians(0.3), airspeed_sigma: float | None = None,
                     wind_ned=(0.0, 0.0, 0.0), gains: bool = False):
    """(PreparedFlight, truth dict) for a window of a simulator profile."""
    rng = np.random.default_rng(seed)
    prof = make_profile(profile, seed=seed, wind_ned=wind_ned)
    errors = SensorErrors.random(rng)
    if not gains:
        errors.gyro_gain[:] = 1.0
        errors.accel_gain[:] = 1.0
    noise = ImuNoise.mems() if noise is None else noise
    ti = t0 + np.arange(int(round((t1 - t0) * imu_rate)) + 1) / imu_rate
    tr = prof.evaluate(ti)
    gyro, accel, _, _ = corrupt_imu(errors, noise, ti, tr.gyro, tr.accel, rng)
    tg = t0 + np.arange(int((t1 - t0) * gps_rate) + 1) / gps_rate
    trg = prof.evaluate(tg)
    sig_pos = np.array([gps_sigma[0], gps_sigma[0], gps_sigma[1]])
    pos = trg.pos_ned + rng.standard_normal((tg.size, 3)) * sig_pos
    vel = trg.vel_ned + rng.standard_normal((tg.size, 3)) * vel_sigma
    ta = t0 + np.arange(int((t1 - t0) * att_rate) + 1) / att_rate
    tra = prof.evaluate(ta)
    euler = tra.euler + rng.standard_normal((ta.size, 3)) * att_sigma
    euler = (euler + np.pi) % (2 * np.pi) - np.pi
    t_as = airspeed = None
    if airspeed_sigma is not None:
        t_as = tg
        airspeed = trg.airspeed + rng.standard_normal(tg.size) * airspeed_sigma
    log = FlightLog(path=f"<synthetic {profile} seed {seed}>", format="sim")
    k = tg.size
    prepared = PreparedFlight(
        t_imu=ti, gyro=gyro, accel=accel, t_gps=tg, pos_ned=pos, vel_ned=vel,
        gps_h_acc=np.full(k, gps_sigma[0]), gps_v_acc=np.full(k, gps_sigma[1]),
        gps_s_acc=np.full(k, vel_sigma), t_att=ta, euler=euler, t_airspeed=t_as,
        airspeed=airspeed, ref=prof.ref, gravity=prof.gravity, imu_instance=0, log=log)
    return prepared, errors.as_params()


#: the synthetic windows the UKF tests (tests/ukf/test_ukf_flights.py) run, by name:
#: synthetic_flight keywords, the segments (None: the whole window) and run_ukf options;
#: ``benchmarks/bench_test_flights.py`` records their bias errors
WINDOWS: dict[str, dict] = {
    "plane-1": dict(flight=dict(profile="plane", seed=1, t0=40.0, t1=100.0)),
    "copter-2": dict(flight=dict(profile="copter", seed=2, t0=125.0, t1=185.0)),
    "plane-4-two-segments": dict(flight=dict(profile="plane", seed=4, t0=0.0, t1=100.0),
                                 segments=[(5.0, 35.0), (60.0, 95.0)]),
    "plane-1-gps-glitches": dict(flight=dict(profile="plane", seed=1, t0=40.0, t1=100.0),
                                 glitches=True),
    "plane-6-airspeed-wind": dict(flight=dict(profile="plane", seed=6, t0=40.0, t1=100.0,
                                              airspeed_sigma=0.5, wind_ned=(4.0, -3.0, 0.0))),
}


def window(name: str):
    """(PreparedFlight, truth, segments) of :data:`WINDOWS` ``name``; the glitched window has
    60 m GPS position jumps on every 37th fix from the 20th."""
    case = WINDOWS[name]
    prepared, truth = synthetic_flight(**case["flight"])
    if case.get("glitches"):
        glitch = np.arange(20, prepared.t_gps.size, 37)
        prepared.pos_ned[glitch] += np.array([60.0, -45.0, 30.0])
    return prepared, truth, case.get("segments")


#: the simulator's one-minute UKF cases (tests/ukf/test_ukf_simulated.py): profile, seed,
#: flight duration (s) and the window the filter runs on (s after boot)
SIM_MINUTES: dict[str, tuple[str, int, float, tuple[float, float]]] = {
    "plane-3": ("plane", 3, 110.0, (50.0, 110.0)),
    "copter-4": ("copter", 4, 195.0, (135.0, 195.0)),
}


def sim_minute(name: str, noise="mems"):
    """(PreparedFlight, truth, segments) of :data:`SIM_MINUTES` ``name`` through prepare()."""
    from fprlog.prepare import prepare
    from fprlog.sim.flight import simulate_flight

    profile, seed, duration, seg = SIM_MINUTES[name]
    sim = simulate_flight(profile, seed=seed, noise=noise, duration_s=duration)
    b = sim.truth["boot_time_s"]
    truth = {k: v["value"] for k, v in sim.truth["parameters"].items()}
    return prepare(sim.log), truth, [(b + seg[0], b + seg[1])]
