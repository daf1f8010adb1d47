"""A plain output-error IMU calibration, the reference ``bench_accuracy.py`` holds fprlog against.

It uses no fprlog code. It reads the log itself (pymavlink for tlog and DataFlash, pyulog for
ULog), integrates a strapdown model and fits it with ``scipy.optimize.least_squares``:

* frame: local level NED at the first GPS fix (flat earth, no Earth rate), constant gravity,
  the WGS-84 normal gravity at that fix's latitude and height;
* IMU model: ``true = (measured - bias) / gain`` per axis, 12 parameters;
* kinematics: RK2 (Heun) in numba: attitude quaternion advanced by the mean of two successive
  rate samples, velocity and position by the trapezoidal rule, between IMU samples;
* windows of 30 s with free initial states (position, velocity, ZYX Euler angles) each;
* outputs: roll, pitch, yaw, NED velocity, NED position, weighted 1 / noise per output. A first
  fit with fixed noise guesses, then a second from it with each output's noise set to its
  residual RMS (white noise assumed; no coloured-noise correction, no GPS latency);
* sigmas: ``(J^T J)^-1 * residual variance`` of the weighted residuals (Gauss-Newton);
* flagged (not identifiable): 1-sigma above 10 % of the parameter's range (the MEMS ranges:
  gyro bias 1 deg/s, gains 0.02, accel bias 0.3 m/s^2), or |correlation| above 0.999 with any
  other estimated parameter (the window states included).
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numba
import numpy as np
import pymap3d
from scipy.optimize import least_squares

NAMES = [f"{s}_{k}_{a}" for s, k in (("gyro", "bias"), ("gyro", "gain"), ("accel", "bias"),
                                      ("accel", "gain")) for a in "xyz"]
RANGE = {"gyro_bias": math.radians(1.0), "gyro_gain": 0.02, "accel_bias": 0.3, "accel_gain": 0.02}
OUTPUTS = ["roll", "pitch", "yaw", "vel_n", "vel_e", "vel_d", "pos_n", "pos_e", "pos_d"]
NOISE_GUESS = np.array([0.005, 0.005, 0.01, 0.1, 0.1, 0.1, 1.0, 1.0, 1.0])
G0 = 9.80665
WINDOW_S = 30.0


def normal_gravity(lat_deg: float, h: float) -> float:
    """WGS-84 normal gravity (Somigliana, second-order free-air term)."""
    a, f, m, ge, k, e2 = 6378137.0, 1 / 298.257223563, 0.00344978650684, 9.7803253359, \
        0.00193185265241, 0.00669437999013
    s2 = math.sin(math.radians(lat_deg)) ** 2
    g = ge * (1 + k * s2) / math.sqrt(1 - e2 * s2)
    return g * (1 - 2 * h / a * (1 + f + m - 2 * f * s2) + 3 * h * h / (a * a))


# ---------------------------------------------------------------- reading
def read_log(path, gpi_velocity: bool = False) -> dict:
    """IMU, GPS and attitude arrays (times in s) from a .tlog, .bin or .ulg; ``used`` says which."""
    path = Path(path)
    ext = path.suffix.lower()
    imu, gps, att, gpi = [], [], [], []
    used = {}
    if ext == ".ulg":
        return _read_ulog(path)
    from pymavlink import mavutil
    m = mavutil.mavlink_connection(str(path), dialect="ardupilotmega")
    if ext == ".bin":
        want = ["IMU", "GPS", "ATT"]
        while (msg := m.recv_match(type=want)) is not None:
            t = msg.get_type()
            if t == "IMU" and getattr(msg, "I", 0) == 0:
                imu.append((msg.TimeUS * 1e-6, msg.GyrX, msg.GyrY, msg.GyrZ, msg.AccX, msg.AccY, msg.AccZ))
            elif t == "GPS" and getattr(msg, "I", 0) == 0 and msg.Status >= 3:
                c = math.radians(msg.GCrs)
                gps.append((msg.TimeUS * 1e-6, msg.Lat, msg.Lng, msg.Alt, msg.Spd * math.cos(c),
                            msg.Spd * math.sin(c), msg.VZ))
            elif t == "ATT":
                att.append((msg.TimeUS * 1e-6, *np.radians([msg.Roll, msg.Pitch, msg.Yaw])))
        used = {"imu": "IMU[0]", "gps": "GPS (Lat Lng Alt, Spd/GCrs, VZ)", "attitude": "ATT"}
    else:
        want = ["RAW_IMU", "HIGHRES_IMU", "GPS_RAW_INT", "ATTITUDE", "GLOBAL_POSITION_INT"]
        raw, hi = [], []
        while (msg := m.recv_match(type=want)) is not None:
            t = msg.get_type()
            if t == "RAW_IMU" and msg.id == 0:
                raw.append((msg.time_usec * 1e-6, msg.xgyro * 1e-3, msg.ygyro * 1e-3, msg.zgyro * 1e-3,
                            msg.xacc * G0 * 1e-3, msg.yacc * G0 * 1e-3, msg.zacc * G0 * 1e-3))
            elif t == "HIGHRES_IMU" and msg.id == 0:
                hi.append((msg.time_usec * 1e-6, msg.xgyro, msg.ygyro, msg.zgyro,
                           msg.xacc, msg.yacc, msg.zacc))
            elif t == "GPS_RAW_INT" and msg.fix_type >= 3:
                c = math.radians(msg.cog * 0.01)
                v = msg.vel * 0.01
                gps.append((msg.time_usec * 1e-6, msg.lat * 1e-7, msg.lon * 1e-7, msg.alt * 1e-3,
                            v * math.cos(c), v * math.sin(c), math.nan))
            elif t == "ATTITUDE":
                att.append((msg.time_boot_ms * 1e-3, msg.roll, msg.pitch, msg.yaw))
            elif t == "GLOBAL_POSITION_INT":
                gpi.append((msg.time_boot_ms * 1e-3, msg.vx * 0.01, msg.vy * 0.01, msg.vz * 0.01))
        imu = hi if len(hi) >= len(raw) else raw
        used = {"imu": "HIGHRES_IMU" if imu is hi else "RAW_IMU",
                "gps": "GPS_RAW_INT (lat lon alt; vel/cog: horizontal velocity only)",
                "attitude": "ATTITUDE"}
    out = {"imu": np.array(imu, float), "gps": np.array(gps, float), "att": np.array(att, float)}
    if gpi_velocity and gpi:
        g = np.array(gpi, float)
        out["vel"] = g
        used["velocity"] = "GLOBAL_POSITION_INT vx vy vz (taken as the GPS NED velocity)"
    out["used"] = used
    return out


def _read_ulog(path: Path) -> dict:
    from pyulog import ULog
    u = ULog(str(path), ["sensor_combined", "vehicle_gps_position", "sensor_gps", "vehicle_attitude"])
    d = {x.name: x.data for x in u.data_list if x.multi_id == 0}
    s = d["sensor_combined"]
    imu = np.column_stack([s["timestamp"] * 1e-6] + [s[f"gyro_rad[{i}]"] for i in range(3)]
                          + [s[f"accelerometer_m_s2[{i}]"] for i in range(3)])
    gname = "vehicle_gps_position" if "vehicle_gps_position" in d else "sensor_gps"
    g = d[gname]
    if "latitude_deg" in g:
        lat, lon, alt = g["latitude_deg"], g["longitude_deg"], g["altitude_msl_m"]
    else:
        lat, lon, alt = g["lat"] * 1e-7, g["lon"] * 1e-7, g["alt"] * 1e-3
    ok = g["fix_type"] >= 3
    gps = np.column_stack([g["timestamp"] * 1e-6, lat, lon, alt, g["vel_n_m_s"], g["vel_e_m_s"],
                           g["vel_d_m_s"]])[ok]
    a = d["vehicle_attitude"]
    q0, q1, q2, q3 = (a[f"q[{i}]"] for i in range(4))
    att = np.column_stack([a["timestamp"] * 1e-6,
                           np.arctan2(2 * (q0 * q1 + q2 * q3), 1 - 2 * (q1 * q1 + q2 * q2)),
                           np.arcsin(np.clip(2 * (q0 * q2 - q3 * q1), -1, 1)),
                           np.arctan2(2 * (q0 * q3 + q1 * q2), 1 - 2 * (q2 * q2 + q3 * q3))])
    return {"imu": imu, "gps": gps, "att": att,
            "used": {"imu": "sensor_combined", "gps": f"{gname} (lat lon alt, vel_n/e/d)",
                     "attitude": "vehicle_attitude q"}}


# ---------------------------------------------------------------- model
@numba.njit(cache=True)
def _euler2q(r, p, y):
    cr, sr, cp, sp, cy, sy = (math.cos(r / 2), math.sin(r / 2), math.cos(p / 2), math.sin(p / 2),
                              math.cos(y / 2), math.sin(y / 2))
    return np.array([cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
                     cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy])


@numba.njit(cache=True)
def _rot(q, f):
    """Body vector f rotated to NED by the body-to-NED quaternion q."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    return np.array([
        (1 - 2 * (y * y + z * z)) * f[0] + 2 * (x * y - w * z) * f[1] + 2 * (x * z + w * y) * f[2],
        2 * (x * y + w * z) * f[0] + (1 - 2 * (x * x + z * z)) * f[1] + 2 * (y * z - w * x) * f[2],
        2 * (x * z - w * y) * f[0] + 2 * (y * z + w * x) * f[1] + (1 - 2 * (x * x + y * y)) * f[2]])


@numba.njit(cache=True)
def _predict(theta, x0, t, wm, fm, bounds, g, oi, ofr, ow):
    """States at output k: IMU step oi[k] + fraction ofr[k], window ow[k]; returns (n, 9).

    Window j integrates IMU samples bounds[j, 0]..bounds[j, 1] into storage rows i + j, so
    neighbouring windows, which share their edge sample, keep their own states there.
    """
    w = (wm - theta[0:3]) / theta[3:6]
    f = (fm - theta[6:9]) / theta[9:12]
    nw = bounds.shape[0]
    pos = np.empty((t.shape[0] + nw, 3))
    vel = np.empty((t.shape[0] + nw, 3))
    qs = np.empty((t.shape[0] + nw, 4))
    gv = np.array([0.0, 0.0, g])
    for j in range(nw):
        i0, i1 = bounds[j, 0], bounds[j, 1]
        pos[i0 + j] = x0[j, 0:3]
        vel[i0 + j] = x0[j, 3:6]
        qs[i0 + j] = _euler2q(x0[j, 6], x0[j, 7], x0[j, 8])
        for i in range(i0, i1):
            dt = t[i + 1] - t[i]
            m = i + j
            q = qs[m]
            a1 = _rot(q, f[i]) + gv
            h = 0.25 * (w[i] + w[i + 1]) * dt           # half the rotation vector
            n = math.sqrt(h[0] ** 2 + h[1] ** 2 + h[2] ** 2)
            c = math.cos(n)
            s = math.sin(n) / n if n > 1e-12 else 1.0
            d = np.array([c, s * h[0], s * h[1], s * h[2]])
            qn = np.array([q[0] * d[0] - q[1] * d[1] - q[2] * d[2] - q[3] * d[3],
                           q[0] * d[1] + q[1] * d[0] + q[2] * d[3] - q[3] * d[2],
                           q[0] * d[2] - q[1] * d[3] + q[2] * d[0] + q[3] * d[1],
                           q[0] * d[3] + q[1] * d[2] - q[2] * d[1] + q[3] * d[0]])
            qn /= math.sqrt(qn[0] ** 2 + qn[1] ** 2 + qn[2] ** 2 + qn[3] ** 2)
            a2 = _rot(qn, f[i + 1]) + gv
            vel[m + 1] = vel[m] + 0.5 * dt * (a1 + a2)
            pos[m + 1] = pos[m] + 0.5 * dt * (vel[m] + vel[m + 1])
            qs[m + 1] = qn
    out = np.empty((oi.shape[0], 9))
    for k in range(oi.shape[0]):
        i, a = oi[k] + ow[k], ofr[k]
        q = (1 - a) * qs[i] + a * qs[i + 1] if a > 0 else qs[i]
        q = q / math.sqrt(q[0] ** 2 + q[1] ** 2 + q[2] ** 2 + q[3] ** 2)
        out[k, 0] = math.atan2(2 * (q[0] * q[1] + q[2] * q[3]), 1 - 2 * (q[1] ** 2 + q[2] ** 2))
        out[k, 1] = math.asin(min(1.0, max(-1.0, 2 * (q[0] * q[2] - q[3] * q[1]))))
        out[k, 2] = math.atan2(2 * (q[0] * q[3] + q[1] * q[2]), 1 - 2 * (q[2] ** 2 + q[3] ** 2))
        for c in range(3):
            out[k, 3 + c] = (1 - a) * vel[i, c] + a * vel[i + 1, c] if a > 0 else vel[i, c]
            out[k, 6 + c] = (1 - a) * pos[i, c] + a * pos[i + 1, c] if a > 0 else pos[i, c]
    return out


# ---------------------------------------------------------------- fit
class _Problem:
    def __init__(self, data: dict):
        imu, gps, att = data["imu"], data["gps"], data["att"]
        imu = imu[np.argsort(imu[:, 0], kind="stable")]
        imu = imu[np.concatenate([[True], np.diff(imu[:, 0]) > 0])]
        lat0, lon0, h0 = gps[0, 1:4]
        self.gravity = normal_gravity(lat0, h0)
        n, e, d = pymap3d.geodetic2ned(gps[:, 1], gps[:, 2], gps[:, 3], lat0, lon0, h0)
        gps_ned = np.column_stack([n, e, d])
        t0 = max(imu[0, 0], gps[0, 0], att[0, 0])
        t1 = min(imu[-1, 0], gps[-1, 0], att[-1, 0])
        keep = (imu[:, 0] >= t0 - 0.1) & (imu[:, 0] <= t1 + 0.1)
        self.t, self.wm, self.fm = imu[keep, 0], imu[keep, 1:4].copy(), imu[keep, 4:7].copy()
        nwin = max(1, int(round((self.t[-1] - self.t[0]) / WINDOW_S)))
        edges = np.searchsorted(self.t, self.t[0] + (self.t[-1] - self.t[0]) * np.arange(nwin + 1) / nwin)
        edges[-1] = len(self.t) - 1
        self.bounds = np.column_stack([edges[:-1], edges[1:]]).astype(np.int64)
        vel = data.get("vel")
        if vel is None:
            vel = np.column_stack([gps[:, 0], gps[:, 4:7]])
        rows = []                       # (time, output index, value)
        for k in range(3):
            rows.append((att[:, 0], k, att[:, 1 + k]))
            rows.append((vel[:, 0], 3 + k, vel[:, 1 + k]))
            rows.append((gps[:, 0], 6 + k, gps_ned[:, k]))
        tt = np.concatenate([r[0] for r in rows])
        kk = np.concatenate([np.full(len(r[0]), r[1]) for r in rows])
        yy = np.concatenate([r[2] for r in rows])
        ok = np.isfinite(yy) & (tt >= self.t[0]) & (tt <= self.t[-1])
        self.ot, self.ok_, self.oy = tt[ok], kk[ok], yy[ok]
        i = np.clip(np.searchsorted(self.t, self.ot, side="right") - 1, 0, len(self.t) - 2)
        self.ofr = np.clip((self.ot - self.t[i]) / (self.t[i + 1] - self.t[i]), 0, 1)
        self.ow = np.clip(np.searchsorted(self.bounds[:, 1], i, side="right"), 0, nwin - 1)
        # an output exactly at an inner window edge belongs to the later window's first sample
        start = self.bounds[self.ow, 0]
        self.ofr = np.where(i < start, 0.0, self.ofr)
        self.oi = np.maximum(i, start).astype(np.int64)
        self.nwin = nwin
        self.rows_by_out = [np.flatnonzero(self.ok_ == k) for k in range(9)]
        # initial window states from the measurements at each window start
        ts = self.t[self.bounds[:, 0]]
        x0 = np.zeros((nwin, 9))
        for k in range(3):
            x0[:, k] = np.interp(ts, gps[:, 0], gps_ned[:, k])
            v = vel[:, 1 + k]
            if np.all(np.isfinite(v)):
                x0[:, 3 + k] = np.interp(ts, vel[:, 0], v)
            else:                        # no vertical velocity: difference the GPS height
                x0[:, 3 + k] = np.interp(ts, gps[1:, 0], np.diff(gps_ned[:, k]) / np.diff(gps[:, 0]))
            x0[:, 6 + k] = np.interp(ts, att[:, 0], np.unwrap(att[:, 1 + k]))
        self.x0 = x0
        self.noise = NOISE_GUESS.copy()

    def split(self, p):
        return p[:12], p[12:].reshape(self.nwin, 9)

    def predict(self, p):
        theta, x0 = self.split(p)
        return _predict(theta, x0, self.t, self.wm, self.fm, self.bounds, self.gravity,
                        self.oi, self.ofr, self.ow)[np.arange(len(self.oi)), self.ok_]

    def residuals(self, p):
        r = self.predict(p) - self.oy
        ang = self.ok_ < 3
        r[ang] = (r[ang] + np.pi) % (2 * np.pi) - np.pi
        return r / self.noise[self.ok_]

    def jac(self, p):
        r0 = self.residuals(p)
        J = np.zeros((len(r0), len(p)))
        steps = np.array([1e-6] * 3 + [1e-6] * 3 + [1e-5] * 3 + [1e-6] * 3
                         + [1e-3] * 3 + [1e-4] * 3 + [1e-6] * 3)
        for j in range(12):
            q = p.copy()
            q[j] += steps[j]
            J[:, j] = (self.residuals(q) - r0) / steps[j]
        cols = 12 + 9 * self.ow
        for s in range(9):             # one state of every window at once: their rows are disjoint
            q = p.copy()
            q[12 + s::9] += steps[12 + s]
            J[np.arange(len(r0)), cols + s] = (self.residuals(q) - r0) / steps[12 + s]
        return J


def calibrate(path, gpi_velocity: bool = False) -> dict:
    """Estimates, sigmas, flagged names, fit RMSE per output and wall time for one log."""
    t_start = time.perf_counter()
    data = read_log(path, gpi_velocity=gpi_velocity)
    t_read = time.perf_counter() - t_start
    prob = _Problem(data)
    p = np.concatenate([[0, 0, 0, 1, 1, 1, 0, 0, 0, 1, 1, 1], prob.x0.ravel()]).astype(float)
    lo = np.full(len(p), -np.inf)
    hi = np.full(len(p), np.inf)
    for j, name in enumerate(NAMES):
        cls = name[:-2]
        c = 1.0 if "gain" in cls else 0.0
        lo[j], hi[j] = c - 5 * RANGE[cls], c + 5 * RANGE[cls]
    for fit in range(2):
        sol = least_squares(prob.residuals, p, jac=prob.jac, method="trf", x_scale="jac",
                            bounds=(lo, hi), max_nfev=40, xtol=1e-10, ftol=1e-10)
        p = sol.x
        raw = prob.residuals(p) * prob.noise[prob.ok_]
        rms = np.array([np.sqrt(np.mean(raw[ix] ** 2)) if len(ix) else np.nan
                        for ix in prob.rows_by_out])
        if fit == 0:
            prob.noise = np.where(np.isfinite(rms), np.maximum(rms, 1e-4), NOISE_GUESS)
    J = prob.jac(p)
    r = prob.residuals(p)
    dof = max(1, len(r) - len(p))
    s2 = float(r @ r) / dof
    A = J.T @ J
    dscale = np.sqrt(np.maximum(np.diag(A), 1e-300))
    An = A / np.outer(dscale, dscale)
    ev, V = np.linalg.eigh(An)
    inv_ev = np.where(ev > ev.max() * 1e-14, 1 / np.maximum(ev, 1e-300), 1e14 / ev.max())
    C = (V * inv_ev) @ V.T / np.outer(dscale, dscale) * s2
    sig = np.sqrt(np.maximum(np.diag(C), 0))
    corr = C / np.outer(sig, sig)
    np.fill_diagonal(corr, 0)
    flagged, why = [], {}
    for j, name in enumerate(NAMES):
        cls = name[:-2]
        big = np.flatnonzero(np.abs(corr[j]) > 0.999)
        if sig[j] > 0.1 * RANGE[cls]:
            flagged.append(name)
            why[name] = f"sigma {sig[j]:.3g} > 10 % of range {RANGE[cls]:.3g}"
        elif len(big):
            flagged.append(name)
            why[name] = f"|correlation| {np.abs(corr[j, big]).max():.4f} > 0.999"
    return {"estimates": dict(zip(NAMES, map(float, p[:12]))),
            "sigmas": dict(zip(NAMES, map(float, sig[:12]))),
            "flagged": flagged, "flag_reasons": why,
            "rmse": {o: float(v) for o, v in zip(OUTPUTS, rms) if np.isfinite(v)},
            "windows": prob.nwin, "gravity": prob.gravity, "used": data["used"],
            "nfev": int(sol.nfev), "read_s": t_read, "wall_s": time.perf_counter() - t_start}


if __name__ == "__main__":
    import json
    import sys
    res = calibrate(sys.argv[1], gpi_velocity="--gpi-velocity" in sys.argv)
    print(json.dumps(res, indent=1))
