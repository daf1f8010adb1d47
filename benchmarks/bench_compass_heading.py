"""Where a real log's compass heading error comes from: the heading references side by side.

Run: ``python benchmarks/bench_compass_heading.py [LOG ...] [--window S] [--out FILE.md]``
(default: the DataFlash logs of ``../shared/real_logs`` that give a compass calibration).

Each log is calibrated in this process (``fprlog.calibrate.calibrate``, UKF off). Then, per
window of ``--window`` seconds, the means (deg) of:

* ``ap - ekf``: the compass as the autopilot corrected it (the calibration in effect,
  :func:`fprlog.compass_calibration.apply_ardupilot` of the raw field), tilt-compensated
  with the logged roll and pitch and the WMM declination of the flight's date, minus the
  logged (EKF) yaw. This is what the autopilot's own compass says of its own heading;
* ``rec - ekf``: the reconstruction's yaw (``CompassTrace.heading_deg``) minus the logged
  yaw. Windows outside the fitted segments show 0: the logged attitude is used there;
* ``fprlog``: the heading error after fprlog's correction against the reconstruction;
* ``gps - ekf``: the yaw offset that turns the accelerometer's specific force (corrected by
  fprlog's accelerometer estimate, rotated by the logged attitude, gravity added) onto the
  GPS velocity's changes, between fixes. This
  is a heading from no compass and no EKF heading:
  ``atan2(sum dv_imu x dv_gps, sum dv_imu . dv_gps)`` over the window's horizontal
  components, with its 1-sigma (residual over excitation). The GPS velocity is taken
  ``GPS_LAG_S`` late;
* the throttle and the height (the airborne windows), and whether the window is inside the
  fitted segments.

The table says which reference is off when, for example the EKF's heading on the ground
before its in-flight yaw alignment, or its wander in flight. docs/compass.md cites it.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "benchmarks"))
sys.path.insert(0, str(REPO))

from bench_accuracy import fprlog_commit  # noqa: E402
from fprlog.bench.machine import machine_line  # noqa: E402

LOGS = ("dkla_log171.bin", "uob_2023-07-06_10-12-18.bin")
#: the GPS velocity's lag behind the IMU (s): the residual's minimum on both logs (0.1-0.2)
GPS_LAG_S = 0.15


def _wrap_deg(a: np.ndarray) -> np.ndarray:
    return (np.asarray(a) + 180.0) % 360.0 - 180.0


def gps_yaw(prep, params: dict, lag: float = GPS_LAG_S):
    """Per GPS interval: mid time, IMU velocity change and GPS velocity change (NED, m/s),
    the IMU's specific force, corrected by fprlog's accelerometer estimate (``params``: the
    report's ``parameters``, measured = gain * true + bias), rotated by the logged attitude,
    with gravity added."""
    from fprlog.rotations import euler2dcm

    def value(name, default):
        return float((params.get(name) or {}).get("value", default))

    bias = np.array([value(f"accel_bias_{a}", 0.0) for a in "xyz"])
    gain = np.array([value(f"accel_gain_{a}", 1.0) for a in "xyz"])

    tg, vg = prep.t_gps, prep.vel_ned
    ok = np.all(np.isfinite(vg), axis=1)
    tg, vg = tg[ok], vg[ok]
    e = np.unwrap(prep.euler, axis=0)
    eu = np.column_stack([np.interp(prep.t_imu, prep.t_att, e[:, k]) for k in range(3)])
    a_n = np.einsum("nij,nj->ni", euler2dcm(eu), (prep.accel - bias) / gain)
    a_n[:, 2] += prep.gravity
    cs = np.concatenate([np.zeros((1, 3)),
                         np.cumsum(a_n[:-1] * np.diff(prep.t_imu)[:, None], axis=0)])

    def integral(t):
        return np.column_stack([np.interp(t, prep.t_imu, cs[:, k]) for k in range(3)])

    a, b = tg[:-1] - lag, tg[1:] - lag
    good = (np.diff(tg) < 0.5) & (a > prep.t_imu[0]) & (b < prep.t_imu[-1])
    return (0.5 * (a + b))[good], (integral(b) - integral(a))[good], (vg[1:] - vg[:-1])[good]


def _yaw_offset(ci: np.ndarray, cg: np.ndarray) -> tuple[float, float]:
    """Yaw (deg) turning the horizontal ``ci`` onto ``cg``, and its 1-sigma (deg)."""
    d = np.arctan2(np.sum(ci[:, 0] * cg[:, 1] - ci[:, 1] * cg[:, 0]),
                   np.sum(ci[:, 0] * cg[:, 0] + ci[:, 1] * cg[:, 1]))
    c, s = np.cos(d), np.sin(d)
    r = cg[:, :2] - np.column_stack([c * ci[:, 0] - s * ci[:, 1], s * ci[:, 0] + c * ci[:, 1]])
    exc = np.sqrt(np.sum(ci[:, :2] ** 2))
    return float(np.degrees(d)), float(np.degrees(np.sqrt(np.mean(r ** 2)) / exc)) if exc else np.inf


def diagnose(path: Path, window: float) -> list[str]:
    """The markdown lines of one log."""
    from fprlog.calibrate.options import CalibrationOptions
    from fprlog.calibrate.pipeline import calibrate
    from fprlog.compass_calibration import apply_ardupilot, ardupilot_state_index
    from fprlog.io._compass import MOTOR_LOAD, load_at
    from fprlog.magnetometer.fit import heading_deg

    cal = calibrate(str(path), CalibrationOptions(ukf=False))
    prep, log = cal.prepared, cal.log
    wins = [(s.t[0], s.t[-1]) for p in cal.problem.problems for s in p.segments]
    yaw_l = np.unwrap(prep.euler[:, 2])
    e_l = np.unwrap(prep.euler, axis=0)
    tm, dvi, dvg = gps_yaw(prep, cal.report["parameters"])
    load = log.extra.get(MOTOR_LOAD)
    out = [f"## {path.name}", ""]
    for tr, blk in zip(cal.compass, cal.report["magnetometer"]):
        ref = blk["reference_field"]
        stream = next(m for m in log.mag if m.source == tr.source)
        calib = dict(stream.notes.get("calibration_in_effect") or {})
        state = ardupilot_state_index(log.params, stream.instance)
        t = tr.time
        loads = load_at(load, t)
        ap = apply_ardupilot(tr.raw, calib, state, load=loads) if calib else tr.raw
        att = np.column_stack([np.interp(t, prep.t_att, e_l[:, k]) for k in range(3)])
        ap_err = _wrap_deg(heading_deg(ap, att, ref["declination_deg"]) - np.degrees(att[:, 2]))
        rec = _wrap_deg(tr.heading_deg - np.degrees(np.interp(t, prep.t_att, yaw_l)))
        out += [f"### {tr.source}: reference {ref['model']} {ref['date']}, declination "
                f"{ref['declination_deg']:.2f} deg; heading error RMS after fprlog's "
                f"correction {blk['after']['heading_error_rms_deg']:.2f} deg", "",
                "| t (s) | in segments | throttle | ap - ekf | rec - ekf | fprlog | "
                "gps - ekf ± 1σ |", "|---|---|---|---|---|---|---|"]
        thr = loads.get("throttle")
        for t0 in np.arange(t[0], t[-1], window):
            s = (t >= t0) & (t < t0 + window)
            if not s.any():
                continue
            inside = any(a <= t0 + 0.5 * window <= b for a, b in wins)
            g = (tm >= t0) & (tm < t0 + window)
            gy = (f"{_yaw_offset(dvi[g], dvg[g])[0]:+.1f} ± {_yaw_offset(dvi[g], dvg[g])[1]:.1f}"
                  if g.sum() > 10 and np.sqrt(np.mean(np.sum(dvg[g, :2] ** 2, axis=1))) > 0.1
                  else "–")
            th = f"{np.nanmean(thr[s]):.2f}" if thr is not None else "–"
            out.append(f"| {t0:.0f} | {'yes' if inside else 'no'} | {th} | "
                       f"{np.mean(ap_err[s]):+.1f} | {np.mean(rec[s]):+.1f} | "
                       f"{np.mean(tr.heading_error_after_deg[s]):+.1f} | {gy} |")
        g = np.zeros(tm.size, bool)
        for a, b in wins:
            g |= (tm >= a) & (tm <= b)
        d, sd = _yaw_offset(dvi[g], dvg[g])
        rec_in = np.zeros(t.size, bool)
        for a, b in wins:
            rec_in |= (t >= a) & (t <= b)
        out += ["", f"Over the fitted segments: gps - ekf {d:+.1f} ± {sd:.1f} deg, rec - ekf "
                f"{np.mean(rec[rec_in]):+.1f} deg, ap - ekf {np.mean(ap_err[rec_in]):+.1f} deg "
                f"(mean; RMS {np.sqrt(np.mean(ap_err[rec_in] ** 2)):.1f}).", ""]
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("logs", nargs="*", type=Path)
    ap.add_argument("--window", type=float, default=10.0)
    ap.add_argument("--out", type=Path)
    a = ap.parse_args(argv)
    logs = a.logs or [REPO.parent / "shared" / "real_logs" / n for n in LOGS]
    lines = ["# Compass heading references on the real logs "
             f"(`python benchmarks/bench_compass_heading.py --window {a.window:g}`)", "",
             f"{machine_line()}; fprlog {fprlog_commit()}", "",
             "Columns (deg, window means): ap - ekf, the autopilot's corrected compass minus "
             "its logged yaw; rec - ekf, fprlog's reconstructed yaw minus it; fprlog, the "
             "heading error after fprlog's correction against the reconstruction; gps - ekf, "
             "the yaw that turns the accelerometer onto the GPS velocity changes minus the "
             "logged yaw (– where the GPS velocity hardly changes).", ""]
    for p in logs:
        lines += diagnose(p, a.window)
    text = "\n".join(lines) + "\n"
    if a.out:
        a.out.write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
