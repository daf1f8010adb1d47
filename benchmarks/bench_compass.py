"""Compass accuracy rows of ``benchmarks/bench_accuracy.py`` (issue 31, item 7).

On every flight whose truth file has a ``mag`` block (the two shared JSBSim flights, the
simulator's flights: ``raw = A C_bn m_n + b + c * throttle + noise``), the corrections in
fprlog's result (``magnetometer[0]``: fprlog's fit and the baselines' ``theta``) are scored
against the truth *after the written correction*, noise-free: the true raw field along the
flight (the true body field ``h = C_bn m_n`` at the log's attitude, which differs from the
true one by the autopilot's attitude error, a few tenths of a degree that change the
score by far less than its last digit, and the logged throttle) is corrected with each
estimate, ``h_est = A_est^-1 (A h + b + c u - b_est - c_est u)``, and compared with ``h``:

* RMS field error ``sqrt(mean |h_est - h|^2)`` (mGauss);
* worst heading error, the tilt-compensated heading of ``h_est`` against that of ``h``
  (deg);
* the parameters' errors in their reported sigmas (fprlog only).

Targets (issue 31): RMS field error <= 0.5 mGauss, worst heading error <= 0.3 deg, never worse
than the attitude-aided baseline (the same linear model with the logged attitude, MagFit's WMM
approach) on the same flight, and |error| <= 2 sigma for at least 90 % of the parameters.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

TARGET_RMS_MGAUSS, TARGET_HEADING_DEG, TARGET_COVERAGE = 0.5, 0.3, 0.9
#: the estimates scored, in the table's order (key in magnetometer[0]["baselines"] or "fprlog")
METHODS = ("fprlog", "logged_attitude", "sphere", "ellipsoid", "onboard")
_LABEL = {"fprlog": "fprlog (reconstructed attitude)",
          "logged_attitude": "linear fit, logged attitude (MagFit WMM)",
          "sphere": "sphere fit", "ellipsoid": "ellipsoid fit (bounded)",
          "onboard": "calibration in effect"}
_PARAMS = ("soft_iron_xx", "soft_iron_yy", "soft_iron_zz", "soft_iron_xy", "soft_iron_xz",
           "soft_iron_yz", "hard_iron_x", "hard_iron_y", "hard_iron_z", "motor_x", "motor_y",
           "motor_z")


def mag_truth(log: Path) -> dict | None:
    """The truth file's ``mag`` block, or None."""
    p = log.with_name(log.stem + ".truth.json")
    if not p.is_file():
        return None
    return json.loads(p.read_text()).get("mag")


def _theta_truth(t: dict) -> np.ndarray:
    A = np.asarray(t["A"], float)
    return np.array([A[0, 0], A[1, 1], A[2, 2], A[0, 1], A[0, 2], A[1, 2],
                     *t["b_mgauss"], *t["c_mgauss_per_throttle"]], float)


def _matrices(theta) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    xx, yy, zz, xy, xz, yz = theta[:6]
    return (np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]]), np.asarray(theta[6:9]),
            np.asarray(theta[9:12]))


def _heading(h: np.ndarray, roll: np.ndarray, pitch: np.ndarray) -> np.ndarray:
    """Tilt-compensated magnetic heading (rad) of body fields ``h`` (n, 3)."""
    cr, sr, cp, sp = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch)
    hx = h[:, 0] * cp + h[:, 1] * sr * sp + h[:, 2] * cr * sp
    hy = h[:, 1] * cr - h[:, 2] * sr
    return np.arctan2(-hy, hx)


def flight_samples(log: Path, truth: dict) -> dict:
    """The true body field ``h`` (n, 3), the true raw field, the throttle and the roll and
    pitch at the log's compass samples (the logged attitude)."""
    from fprlog.io import read_log
    from fprlog.rotations import euler2dcm

    flog = read_log(str(log))
    mag = flog.mag[0]
    t = np.asarray(mag.time, float)
    att = flog.attitude
    eul = np.column_stack([np.interp(t, att.time, np.unwrap(np.asarray(att[c], float)))
                           for c in ("roll", "pitch", "yaw")])
    load = flog.extra.get("motor_load")
    thr = (np.interp(t, load.time, np.asarray(load["throttle"], float))
           if load is not None and "throttle" in load else np.zeros(t.size))
    m = np.asarray(truth["field_ned_mgauss"], float)
    h = np.einsum("nji,j->ni", euler2dcm(eul), m)
    A, b, c = _matrices(_theta_truth(truth))
    raw = h @ A.T + b + np.outer(thr, c)
    return {"h": h, "raw": raw, "thr": thr, "roll": eul[:, 0], "pitch": eul[:, 1]}


def score_theta(theta, s: dict, use_load: bool = True) -> dict:
    """RMS field error (mGauss) and worst heading error (deg) of a correction ``theta``."""
    A, b, c = _matrices(np.asarray(theta, float))
    r = s["raw"] - b - (np.outer(s["thr"], c) if use_load else 0.0)
    est = np.linalg.solve(A, r.T).T
    err = est - s["h"]
    dpsi = _heading(est, s["roll"], s["pitch"]) - _heading(s["h"], s["roll"], s["pitch"])
    dpsi = (dpsi + np.pi) % (2 * np.pi) - np.pi
    return {"rms_mgauss": float(np.sqrt(np.mean(np.sum(err ** 2, axis=1)))),
            "worst_heading_deg": float(np.degrees(np.max(np.abs(dpsi))))}


def score_compass(result_json: Path, log: Path, truth: dict) -> dict:
    """Per method: its scores; for fprlog also the parameters' errors in sigmas."""
    rep = json.loads(Path(result_json).read_text())
    mags = rep.get("magnetometer") or []
    if not mags:
        return {"status": "no magnetometer block in the result"}
    blk = mags[0]
    s = flight_samples(log, truth)
    true = _theta_truth(truth)
    params = blk["parameters"]
    theta = np.array([float(params[n]["value"]) if n in params else (1.0 if i < 3 else 0.0)
                      for i, n in enumerate(_PARAMS)])
    out: dict = {"status": "ok", "methods": {}, "load": (blk.get("load") or {}).get("kind")}
    out["methods"]["fprlog"] = score_theta(theta, s)
    for k, v in (blk.get("baselines") or {}).items():
        if v.get("theta") is not None:
            out["methods"][k] = score_theta(v["theta"], s, use_load=k in ("logged_attitude",
                                                                          "onboard"))
    z = {}
    for i, n in enumerate(_PARAMS):
        p = params.get(n)
        if p and p.get("identifiable") and p.get("sigma"):
            z[n] = (float(p["value"]) - true[i]) / float(p["sigma"])
    out["z"] = z
    out["held"] = [n for n, p in params.items() if not p.get("identifiable")]
    out["attitude"] = blk.get("attitude", {}).get("error_deg")
    return out


def compass_check(c: dict) -> dict:
    """The issue's targets on one flight: True / False each."""
    f = c["methods"]["fprlog"]
    base = c["methods"].get("logged_attitude")
    z = list(c["z"].values())
    return {"rms": f["rms_mgauss"] <= TARGET_RMS_MGAUSS,
            "heading": f["worst_heading_deg"] <= TARGET_HEADING_DEG,
            "vs_baseline": base is None or (f["rms_mgauss"] <= base["rms_mgauss"]
                                            and f["worst_heading_deg"] <= base["worst_heading_deg"]),
            "coverage": bool(z) and np.mean([abs(v) <= 2 for v in z]) >= TARGET_COVERAGE}


def render_compass(rows: list[dict]) -> list[str]:
    """The results file's compass section (none when no flight has a compass score)."""
    rows = [r for r in rows if (r.get("compass") or {}).get("status") == "ok"]
    skipped = [r for r in rows if r.get("compass") and r["compass"].get("status") != "ok"]
    if not rows and not skipped:
        return []
    word = {True: "PASS", False: "FAIL"}
    L = ["", "## Compass (issue 31): after the written correction, against the truth", "",
         "RMS field error (mGauss) and worst heading error (deg) of each correction applied to "
         "the noise-free true raw field along the flight (benchmarks/bench_compass.py). "
         f"Targets: fprlog <= {TARGET_RMS_MGAUSS} mGauss and <= {TARGET_HEADING_DEG} deg, "
         "never worse than the linear fit with the logged attitude, |error| <= 2 sigma for "
         f"{100 * TARGET_COVERAGE:.0f} % of the parameters.", "",
         "| flight | " + " | ".join(_LABEL[m] for m in METHODS) + " | max abs(err)/sigma | "
         "held | targets (rms, heading, vs baseline, sigmas) |",
         "|---|" + "---|" * len(METHODS) + "---|---|---|"]
    for r in rows:
        c = r["compass"]
        cells = []
        for m in METHODS:
            v = c["methods"].get(m)
            cells.append("-" if v is None else
                         f"{v['rms_mgauss']:.3g} / {v['worst_heading_deg']:.3g}")
        z = [abs(v) for v in c["z"].values()]
        chk = compass_check(c)
        L.append(f"| {r['flight']} | " + " | ".join(cells)
                 + f" | {max(z):.2f} | {', '.join(c['held']) or '-'} | "
                 + ", ".join(word[chk[k]] for k in ("rms", "heading", "vs_baseline", "coverage"))
                 + " |")
    if rows:
        L += ["", "Parameters' errors in sigmas (fprlog):", "",
              "| flight | " + " | ".join(n.replace("soft_iron_", "A").replace("hard_iron_", "b")
                                       .replace("motor_", "c") for n in _PARAMS) + " |",
              "|---|" + "---|" * len(_PARAMS)]
        for r in rows:
            z = r["compass"]["z"]
            L.append(f"| {r['flight']} | " + " | ".join(
                f"{z[n]:+.2f}" if n in z and math.isfinite(z[n]) else "held" for n in _PARAMS)
                + " |")
    for r in skipped:
        L.append(f"- {r['flight']}: {r['compass']['status']}")
    return L
