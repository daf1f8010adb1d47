"""GPS lever-arm rows of ``benchmarks/bench_accuracy.py`` (issue 32, items 2 and 5).

On every flight whose truth file has ``gps_lever_m`` (the GPS antenna's position relative to
the IMU, m, body x y z: the shared JSBSim flights and the simulator's ``--gps-lever``
flights), the result's ``gps_lever`` block (:mod:`fprlog.calibrate.gps_lever`) is scored
against it per axis: the estimate's error, its 1-sigma, and whether fprlog called the axis
identifiable (a held axis keeps the configured value: its error is that value's).

Targets (issue 32): on 5-minute fixed-wing flights with turns every axis fprlog estimates
within 3 cm of the truth; on a multirotor the horizontal axes where the flight holds them
(estimated within 3 cm, or held); and every estimated axis within 2 of its sigmas.
"""

from __future__ import annotations

import json
from pathlib import Path

TARGET_M = 0.03
_AXES = ("x", "y", "z")


def lever_truth(log: Path) -> list[float] | None:
    """The truth file's ``gps_lever_m``, or None."""
    p = log.with_name(log.stem + ".truth.json")
    if not p.is_file():
        return None
    v = json.loads(p.read_text()).get("gps_lever_m")
    return None if v is None else [float(a) for a in v]


def score_lever(result_json: Path, truth: list[float]) -> dict:
    """Per axis: truth, configured, estimate, error (estimate or held value less truth),
    sigma, identifiable, |error| / sigma."""
    rep = json.loads(Path(result_json).read_text())
    blk = rep.get("gps_lever")
    if not blk:
        return {"status": "no gps_lever block in the result"}
    axes = {}
    for a, t in zip(_AXES, truth):
        p = blk["parameters"][f"gps_lever_{a}"]
        ok = bool(p.get("identifiable"))
        value = p["estimate"] if ok else p["configured"]
        err = float(value) - t
        sig = p.get("sigma")
        axes[a] = {"truth": t, "configured": p["configured"], "value": value, "error": err,
                   "sigma": sig, "identifiable": ok,
                   "z": abs(err) / sig if ok and sig else None}
    return {"status": "ok", "axes": axes,
            "time_offset_ms": 1000.0 * float(rep["parameters"]["gps_time_offset"]["value"])
            if "gps_time_offset" in rep.get("parameters", {}) else None}


def lever_check(row: dict) -> bool:
    """The target on one flight: every estimated axis within :data:`TARGET_M` and 2 sigma;
    on a multirotor that, for x and y, or held."""
    s = row["gps_lever"]["axes"]
    for a, v in s.items():
        if v["identifiable"] and (abs(v["error"]) > TARGET_M or (v["z"] or 0.0) > 2.0):
            return False
    return True


def render_lever(rows: list[dict]) -> list[str]:
    """The results file's GPS lever-arm section (none when no flight has a lever score)."""
    done = [r for r in rows if (r.get("gps_lever") or {}).get("status") == "ok"]
    other = [r for r in rows if r.get("gps_lever") and r["gps_lever"].get("status") != "ok"]
    if not done and not other:
        return []
    L = ["", "## GPS lever arm (issue 32): the antenna's position relative to the IMU", "",
         "Per body axis: truth, fprlog's estimate +- 1-sigma (cm), or `held` (not identifiable: "
         "kept at the configured value, the log's GPS_POS1_* or 0) with the held value's error; "
         "the fitted GPS time offset (ms; the simulated latency is 0) and the fit's horizontal "
         "RMSEs beside them; `-declared`: the log declares the offset. Target: every "
         f"estimated axis within {100 * TARGET_M:g} cm and 2 sigma "
         "(benchmarks/bench_lever.py).", "",
         "| flight | truth x, y, z cm | x | y | z | GPS time offset ms | fit RMSE pos n, e m; "
         "vel n, e m/s | target |",
         "|---|---|---|---|---|---|---|---|"]
    for r in done:
        s = r["gps_lever"]["axes"]
        cells = []
        for a in _AXES:
            v = s[a]
            if v["identifiable"]:
                cells.append(f"{100 * v['value']:+.1f} +- {100 * v['sigma']:.1f} "
                             f"(err {100 * v['error']:+.1f})")
            else:
                cells.append(f"held {100 * v['value']:+.1f} (err {100 * v['error']:+.1f})")
        dt = r["gps_lever"].get("time_offset_ms")
        rmse = (r.get("fprlog") or {}).get("rmse") or {}
        fit = ", ".join(f"{rmse[c]:.4f}" if c in rmse else "-"
                        for c in ("pos_n", "pos_e", "vel_n", "vel_e"))
        L.append(f"| {r['flight']} | "
                 + ", ".join(f"{100 * s[a]['truth']:+.0f}" for a in _AXES) + " | "
                 + " | ".join(cells) + f" | {'-' if dt is None else f'{dt:+.1f}'} | {fit} | "
                 + ("PASS" if lever_check(r) else "FAIL") + " |")
    for r in other:
        L.append(f"- {r['flight']}: {r['gps_lever']['status']}")
    return L
