"""The source study's CSV layout (``fpr2007``, ``docs/csv_format.md``).

Columns: time (s), then the study's 25 (dissertation ch. 5, ``pcriaestados``):
``ax ay az p q r u v w phi theta psi udot vdot wdot phidot thetadot psidot vt
alpha beta h lat lgt odo``. The file starts with the flag line
``# fprlog-csv: layout=fpr2007 length=m angle=rad latlon=deg height=ellipsoid
vehicle=...`` so every value is SI (lat/lgt in degrees).

Rows are the union of the streams' time stamps; each column group (IMU,
attitude, airspeed, vanes, GPS) is filled on its own rows and left empty
elsewhere, as the CSV reader expects for streams at different rates.

Air data: the study's ``vt`` is a true airspeed, so it is the pitot's reading turned
into one, indicated x EAS2TAS with the barometer's density
(:func:`fprlog.sim.airdata.logged_density`): the pitot's hidden scale and offset
stay in it. ``alpha`` and ``beta`` are the vanes' when the flight has vanes
(``vanes="none"`` for the study's unbiased ones), else empty. Columns no
sensor measures (u, v, w, the six state derivatives, odo) are written as 0,
the study's "not available" (its helper: "fill the column with zeros").
Numbers are written with 10 significant digits (lat/lgt with 1e-9 deg).
"""

from __future__ import annotations

import io

import numpy as np

from fprlog.atmosphere import eas2tas
from fprlog.flightlog import Stream
from fprlog.sim.airdata import logged_density

__all__ = ["csv_bytes", "COLUMNS"]

#: header of the written file
COLUMNS = ("time", "ax", "ay", "az", "p", "q", "r", "u", "v", "w", "phi", "theta", "psi",
           "udot", "vdot", "wdot", "phidot", "thetadot", "psidot", "vt", "alpha", "beta",
           "h", "lat", "lgt", "odo")
_ZERO = ("u", "v", "w", "udot", "vdot", "wdot", "phidot", "thetadot", "psidot", "odo")


def _us(t: np.ndarray) -> np.ndarray:
    return np.rint(np.asarray(t) * 1e6).astype(np.int64)


def csv_bytes(flight) -> tuple[bytes, dict]:
    """Encode ``flight`` in the study's layout; returns (bytes, details for the truth file)."""
    log = flight.log
    groups = [(log.imu[0], {"ax": "accel_x", "ay": "accel_y", "az": "accel_z",
                            "p": "gyro_x", "q": "gyro_y", "r": "gyro_z"}),
              (log.attitude, {"phi": "roll", "theta": "pitch", "psi": "yaw"}),
              (log.gps[0], {"h": "height", "lat": "lat", "lgt": "lon"})]
    if log.airspeed is not None:
        s = log.airspeed
        tas = s["airspeed"] * eas2tas(logged_density(log, s.time))
        groups.append((Stream("airspeed", s.time, {"vt": tas}), {"vt": "vt"}))
    if "flow_angles" in log.extra:
        groups.append((log.extra["flow_angles"], {"alpha": "alpha", "beta": "beta"}))
    us_rows = np.unique(np.concatenate([_us(s.time) for s, _ in groups]))
    t_rows = us_rows * 1e-6
    table = {c: np.full(t_rows.shape, np.nan) for c in COLUMNS}
    table["time"] = t_rows
    for c in _ZERO:
        table[c][:] = 0.0
    for stream, cols in groups:
        idx = np.searchsorted(us_rows, _us(stream.time))
        for out, src in cols.items():
            table[out][idx] = stream[src]
    fmt = {c: "%.10g" for c in COLUMNS}
    fmt.update({"time": "%.6f", "lat": "%.9f", "lgt": "%.9f", **{c: "%g" for c in _ZERO}})
    buf = io.StringIO()
    buf.write(f"# fprlog-csv: layout=fpr2007 length=m angle=rad latlon=deg height=ellipsoid "
              f"vehicle={flight.truth['vehicle']}\n")
    buf.write(f"# fprlog simulator: profile {flight.truth['profile']}, seed {flight.truth['seed']}"
              f"; truth in the .truth.json beside this file\n")
    buf.write(",".join(COLUMNS) + "\n")
    cols = [table[c] for c in COLUMNS]
    fmts = [fmt[c] for c in COLUMNS]
    for i in range(t_rows.shape[0]):
        buf.write(",".join("" if not np.isfinite(col[i]) else f % col[i]
                           for col, f in zip(cols, fmts)))
        buf.write("\n")
    details = {"layout": "fpr2007", "rows": int(t_rows.shape[0]),
               "vt": "the pitot's indicated airspeed x EAS2TAS (barometer density): true "
                     "airspeed with the sensor's errors",
               "vanes": "flow_angles" in log.extra,
               "zero_columns": list(_ZERO),
               "quantisation": {"all": "10 significant digits", "lat/lgt": "1e-9 deg",
                                "time": "1 us"}}
    return buf.getvalue().encode(), details
