"""A result and its histories with any number of segments, made here (seeded, no log, no
fit), for the layout of the report's figures and page from 1 to 120 segments.

Each segment is 8 s with 2 s between segments (so the UKF's histories have gaps); the used
segments carry the output channels a fixed wing with a pitot and vanes has, the model's
air-relative motion, and the UKF ran on every other segment (built through
:func:`fprlog.calibrate.histories` so its gaps are those a real run gives).
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

from fprlog.calibrate import histories
from fprlog.calibrate.result import AirTrace, Histories, OutputTrace, SegmentWindow

KINDS = ("turn", "climb", "level", "lateral-directional", "longitudinal")
SENSOR = tuple(f"{k}_{a}" for k in ("gyro_bias", "accel_bias", "gyro_gain", "accel_gain")
               for a in "xyz")
_UNIT = {"gyro_bias": "rad/s", "accel_bias": "m/s^2", "gyro_gain": "1", "accel_gain": "1"}


def _windows(n: int) -> list[tuple[float, float]]:
    return [(10.0 + 10.0 * k, 18.0 + 10.0 * k) for k in range(n)]


def _entry(name: str, rng: np.random.Generator, sigma: float = 1e-3) -> dict:
    nominal = 1.0 if "_gain_" in name else 0.0
    return {"value": nominal + float(rng.normal(0.0, 5 * sigma)), "sigma": sigma,
            "unit": _UNIT[name[:-2]], "identifiable": True}


def ukf_result(n: int, seed: int = 0) -> SimpleNamespace:
    """What :func:`fprlog.ukf.run_ukf` returns, for its histories: every other segment
    run, 10 Hz steps, slowly settling estimates."""
    rng = np.random.default_rng(seed)
    segs = _windows(n)[::2]
    t = np.concatenate([np.arange(a, b + 1e-9, 0.1) for a, b in segs])
    names = SENSOR[:6]
    settle = np.exp(-(t - t[0]) / 30.0)[:, None]
    hist = rng.normal(0.0, 1e-3, len(names))[None, :] + 2e-3 * settle
    return SimpleNamespace(param_names=names, times=t, bias_history=hist,
                           bias_sigma_history=np.full_like(hist, 5e-4) * (1 + settle),
                           segments=segs)


def many_segments(n: int, seed: int = 0) -> tuple[dict, Histories]:
    """(``fprlog.calibration/1``-shaped result, Histories) of a flight of ``n`` segments."""
    rng = np.random.default_rng(seed)
    wins = _windows(n)
    t_end = wins[-1][1] + 10.0
    t = np.arange(0.0, t_end, 0.2)
    ned = np.column_stack([400 * np.sin(t / 40), 400 * (1 - np.cos(t / 40)), -100 - 0 * t])
    windows = [SegmentWindow(k, a, b, KINDS[k % len(KINDS)], True, f"rank {k}")
               for k, (a, b) in enumerate(wins)]
    outputs, air = [], []
    for w in windows:
        tt = np.arange(w.t_start, w.t_end, 0.1)
        noise = rng.normal(0.0, 1.0, tt.size)
        alpha = np.radians(3 + np.sin(tt / 3))
        beta = np.radians(0.5 * np.cos(tt / 5))
        for ch, unit, meas in (("pos_n", "m", np.interp(tt, t, ned[:, 0])),
                               ("roll", "rad", np.radians(30 * np.sin(tt / 4))),
                               ("pitot_airspeed", "m/s", 25 + np.sin(tt)),
                               ("alpha", "rad", 1.02 * alpha + np.radians(0.4))):
            res = 0.01 * noise * (1.0 if unit != "rad" else 0.01)
            outputs.append(OutputTrace(ch, unit, w.index, tt, meas, meas + res, res))
        air.append(AirTrace(w.index, tt, 24 + np.sin(tt), alpha, beta))
    ukf = ukf_result(n, seed)
    hist = Histories(
        track_time=t, track_ned=ned, segments=windows, outputs=outputs,
        ukf=histories._ukf_trace(ukf), onboard=[],
        summary={"streams": [], "gps": {"best_fix": "3D", "fraction_3d_fix": 1.0,
                                         "satellites_max": 12},
                 "repairs": {"duplicate_timestamps": 0, "backward_timestamps": 0,
                             "invalid_values": 0, "gaps": 0},
                 "notes": [], "corrupt_packets": 0, "vehicle_type": "fixed_wing",
                 "autopilot": "ardupilot", "firmware": "synthetic"},
        air=air)
    params = {n_: _entry(n_, rng) for n_ in SENSOR}
    result = {
        "schema": "fprlog.calibration/1", "fprlog_version": "test",
        "log": {"path": f"synthetic_{n}_segments.tlog", "format": "tlog", "sha256": None,
                "duration_s": t_end, "vehicle": "fixed_wing", "firmware": "synthetic",
                "imu": 0, "imu_rate_hz": 50.0},
        "segments": [{"t_start": a, "t_end": b, "duration_s": b - a, "kind": w.kind,
                      "excitation": {p: float(rng.uniform()) for p in SENSOR[:6]},
                      "used": True, "reason": w.reason} for w, (a, b) in zip(windows, wins)],
        "method": {"name": "levenberg-marquardt",
                   "options": {"ftol": 1e-7, "xtol": 1e-7, "max_iter": 40},
                   "nfev": 400, "nit": 12, "rounds": 2, "success": True,
                   "message": "relative cost change below ftol", "elapsed_s": 3.2,
                   "outputs": ["position", "attitude", "airspeed"],
                   "robust": {"loss": "huber", "k": 1.345, "reject_beyond": 6.0, "fits": 2,
                              "downweighted": 10, "rejected": 0},
                   "free_parameters": 12 + 9 * n, "residuals": 1000 * n},
        "parameters": params,
        "ukf": {"parameters": {n_: {**_entry(n_, rng, 2e-3)} for n_ in SENSOR[:6]},
                "segments": [list(s) for s in ukf.segments], "steps": int(ukf.times.size),
                "options": {"rate_hz": 10.0}},
        "onboard": None,
        "fit": {"pos_n": {"rmse": 0.3, "unit": "m"}, "roll": {"rmse": 0.002, "unit": "rad"}},
        "air_data": {
            "airspeed": {"source": "VFR_HUD", "kind": "indicated", "channel": "pitot_airspeed",
                         "density": {"source": "barometer", "sigma_rel": 0.01,
                                     "mean_kgpm3": 1.14, "eas2tas_mean": 1.04},
                         "pressure_scale": {"value": 0.978, "sigma": 0.0024, "unit": "1",
                                            "identifiable": True, "held": False,
                                            "sigma_with_density": 0.01},
                         "airspeed_scale": {"value": math.sqrt(0.978), "sigma": 0.0012,
                                            "unit": "1", "identifiable": True}},
            "wind": {"mode": "constant over the flight",
                     "wind_n": {"value": 3.0, "sigma": 0.02, "unit": "m/s",
                                "identifiable": True},
                     "wind_e": {"value": -2.0, "sigma": 0.02, "unit": "m/s",
                                "identifiable": True},
                     "speed_mps": math.hypot(3.0, 2.0),
                     "from_deg": math.degrees(math.atan2(2.0, -3.0)) % 360, "onboard": None},
            "flow_angles": {"alpha": {"gain": {"value": 1.02, "sigma": 0.005, "unit": "1",
                                               "identifiable": True},
                                      "bias": {"value": math.radians(0.4), "sigma": 1e-3,
                                               "unit": "rad", "identifiable": True}}}},
        "warnings": [], "timing": {"fit": 3.2, "total": 5.0},
    }
    return result, hist
