"""Fixed-seed fingerprints of default simulated flights (no rest periods, no bias ramp).

``tests/sim/data/default_fingerprints.json`` was computed with the simulators as they
were before the rest periods and the gyro-bias ramp were added; the test
``test_sim_rest.py::test_default_flights_unchanged`` compares today's flights to it.
Regenerate only when a change of the default flights is intended:
``python tests/sim/_fingerprint.py`` (from the repository root).

The air data changed on purpose with issue 22 (the pitot logs the indicated airspeed
through hidden errors, a barometer, vanes only when asked, truth schema 2):
:func:`without_air_data` drops those parts from a fingerprint, so that everything else
(IMU, GPS, attitude, trajectory, the other truth keys) is still compared with the
fingerprints of before.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

DATA = Path(__file__).parent / "data" / "default_fingerprints.json"

#: name -> (engine, keyword arguments)
CASES: dict[str, tuple[str, dict[str, Any]]] = {
    "own_m1": ("own", {"profile": "m1", "seed": 3}),
    "own_plane_drift": ("own", {"profile": "plane", "seed": 7, "bias_drift": True,
                                "duration_s": 60.0}),
    "own_copter_flat": ("own", {"profile": "copter", "seed": 11, "earth_rotation": False,
                                "noise": "mems", "duration_s": 40.0}),
    "jsbsim_c172p": ("jsbsim", {"aircraft": "c172p", "seed": 5, "duration_s": 12.0}),
}


def _summary(x) -> list[float]:
    a = np.asarray(x, dtype=np.float64).reshape(len(x), -1)
    n = a.shape[0]
    return [float(n), *np.mean(a, axis=0), *np.std(a, axis=0), *a[0], *a[n // 2], *a[-1]]


def fingerprint(flight) -> dict[str, Any]:
    """Summaries (count, mean, std, first, middle, last) of every logged series, the truth
    trajectory's, the extras' and the truth JSON (less run-time fields)."""
    out: dict[str, Any] = {}
    for name, s in flight.log.streams():
        out[f"{name}.time"] = _summary(s.time)
        for c in s.columns:
            out[f"{name}.{c}"] = _summary(s[c])
    tr = flight.trajectory
    for k in ("time", "pos_ned", "vel_ned", "euler", "gyro", "accel"):
        out[f"trajectory.{k}"] = _summary(getattr(tr, k))
    out["extras.att_rates"] = _summary(flight.extras["att_rates"])
    gp = flight.extras["global_position"]
    for c in gp.columns:
        out[f"extras.global_position.{c}"] = _summary(gp[c])
    truth = {k: v for k, v in flight.truth.items() if k not in ("generator",)}
    truth.get("turbulence", {}).pop("rms_mps", None)
    out["truth"] = json.loads(json.dumps(truth))
    return out


#: logged series and truth keys of the air data (changed with issue 22)
AIR_DATA_SERIES = ("airspeed.", "flow_angles.", "barometer.")
AIR_DATA_TRUTH = ("schema", "air_data", "airspeed_noise", "airspeed_model")


def without_air_data(fp: dict[str, Any]) -> dict[str, Any]:
    """``fp`` without the air-data series and truth keys (a copy)."""
    out = {k: v for k, v in fp.items() if not k.startswith(AIR_DATA_SERIES)}
    truth = {k: v for k, v in fp["truth"].items() if k not in AIR_DATA_TRUTH}
    truth["rates_hz"] = {k: v for k, v in truth["rates_hz"].items() if k != "barometer"}
    out["truth"] = truth
    return out


def simulate(engine: str, kw: dict[str, Any]):
    if engine == "own":
        from fprlog.sim.flight import simulate_flight
        return simulate_flight(**kw)
    from fprlog.sim.jsbsim_engine import simulate_jsbsim_flight
    return simulate_jsbsim_flight(**kw)


def main() -> None:
    res = {}
    for name, (engine, kw) in CASES.items():
        try:
            res[name] = fingerprint(simulate(engine, kw))
        except ImportError:
            continue
    DATA.write_text(json.dumps(res, indent=1, sort_keys=True) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
