"""CSV reader: the source study's 25-column layout and a generic header-mapped layout.

Both layouts are specified in ``docs/csv_format.md``; in short:

* ``fpr2007``: the study's ``pcriaestados`` input (dissertation ch. 5), time in
  the first column then ``ax ay az p q r u v w phi theta psi udot vdot wdot
  phidot thetadot psidot vt alpha beta h lat lgt odo``. Units come from an
  optional flag line ``# fprlog-csv: layout=fpr2007 length=m angle=rad``
  (``length`` m|ft, the study's ``ftmin``; ``angle`` rad|deg, its ``dgradin``;
  ``latlon`` rad|deg, defaulting to ``angle``; ``height`` msl|ellipsoid). Without
  the line the file is read as SI (m, rad). A column filled with zeros means
  "not available", as the study's helper documents.
* ``generic``: a header naming each column ``<quantity>_<unit>``, e.g.
  ``time_s, gyro_x_rad_s, accel_x_m_s2, lat_deg, height_m, roll_deg``; a bare
  quantity name means SI. Other names are mapped by a ``# fprlog-map:
  my_name=gyro_x_deg_s, ...`` line or the reader's ``mapping`` argument.

Each stream takes the rows where all its columns hold a number, so one file can
carry streams at different rates (leave the cells of the slower ones empty).
Rows that cannot be parsed are skipped and counted in ``corrupt_packets``.
"""

from __future__ import annotations

import io
import logging
import math
import pathlib
import re
from typing import TYPE_CHECKING, Any

import numpy as np

from fprlog.errors import LogFormatError
from fprlog.flightlog import FlightLog, Stream
from fprlog.io.vehicle import vehicle_class

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["CsvReader", "FPR2007_COLUMNS", "GENERIC_QUANTITIES", "UNIT_FACTORS",
           "parse_flags"]

_logger = logging.getLogger(__name__)

#: the study's 25 measured columns, after the time column (dissertation, pcriaestados)
FPR2007_COLUMNS = ("ax", "ay", "az", "p", "q", "r", "u", "v", "w", "phi", "theta", "psi",
                   "udot", "vdot", "wdot", "phidot", "thetadot", "psidot", "vt", "alpha",
                   "beta", "h", "lat", "lgt", "odo")
FT = 0.3048  # m
G0 = 9.80665  # m/s^2, standard gravity (for accelerations logged in g)
#: unit suffix -> factor to SI
UNIT_FACTORS = {
    "s": 1.0, "ms": 1e-3, "us": 1e-6,
    "rad": 1.0, "deg": math.pi / 180.0, "rad_s": 1.0, "deg_s": math.pi / 180.0,
    "m": 1.0, "ft": FT, "mm": 1e-3, "m_s": 1.0, "ft_s": FT, "kt": 1852.0 / 3600.0,
    "km_h": 1.0 / 3.6, "m_s2": 1.0, "ft_s2": FT, "g": G0, "e7": 1e-7, "1": 1.0,
}
_ANGLE, _RATE, _LEN, _SPEED, _ACC = ("rad", "deg"), ("rad_s", "deg_s"), ("m", "ft", "mm"), \
    ("m_s", "ft_s", "kt", "km_h"), ("m_s2", "ft_s2", "g")
#: generic layout: quantity -> (FlightLog stream kind, allowed unit suffixes; first is SI)
GENERIC_QUANTITIES: dict[str, tuple[str, tuple[str, ...]]] = {
    "time": ("time", ("s", "ms", "us")),
    **{f"gyro_{a}": ("imu", _RATE) for a in "xyz"},
    **{f"accel_{a}": ("imu", _ACC) for a in "xyz"},
    "lat": ("gps", ("deg", "rad", "e7")), "lon": ("gps", ("deg", "rad", "e7")),
    "height": ("gps", _LEN),
    **{f"vel_{a}": ("gps", _SPEED) for a in "ned"},
    "fix_type": ("gps", ("1",)), "satellites": ("gps", ("1",)),
    "h_acc": ("gps", _LEN), "v_acc": ("gps", _LEN), "s_acc": ("gps", _SPEED),
    "roll": ("attitude", _ANGLE), "pitch": ("attitude", _ANGLE), "yaw": ("attitude", _ANGLE),
    "airspeed": ("airspeed", _SPEED),
    **{f"gyro_bias_{a}": ("onboard_bias", _RATE) for a in "xyz"},
    **{f"accel_bias_{a}": ("onboard_bias", _ACC) for a in "xyz"},
}
_REQUIRED = {"imu": ("gyro_x", "gyro_y", "gyro_z", "accel_x", "accel_y", "accel_z"),
             "gps": ("lat", "lon", "height"), "attitude": ("roll", "pitch", "yaw"),
             "airspeed": ("airspeed",)}
_FLAG_RE = re.compile(r"^\s*#\s*fprlog-csv\s*:?(.*)$", re.IGNORECASE)
_MAP_RE = re.compile(r"^\s*#\s*fprlog-map\s*:?(.*)$", re.IGNORECASE)
#: flag -> allowed values (None: free text)
_FLAG_VALUES: dict[str, tuple[str, ...] | None] = {
    "layout": ("fpr2007", "generic"), "length": ("m", "ft"), "angle": ("rad", "deg"),
    "latlon": ("rad", "deg"), "height": ("msl", "ellipsoid"), "vehicle": None}


def parse_flags(text: str) -> dict[str, str]:
    """``key=value`` pairs separated by spaces, commas or semicolons, keys lower-cased."""
    pairs = (item.split("=", 1) for item in re.split(r"[\s,;]+", text.strip()) if "=" in item)
    return {k.strip().lower(): v.strip() for k, v in pairs}


def _header_lines(text: str) -> tuple[dict[str, str], dict[str, str], str | None]:
    """(unit flags, column mapping, first non-comment line) from the top of a file."""
    flags: dict[str, str] = {}
    mapping: dict[str, str] = {}
    for line in text.splitlines():
        if m := _FLAG_RE.match(line):
            flags.update({k: v.lower() for k, v in parse_flags(m.group(1)).items()})
        elif m := _MAP_RE.match(line):
            mapping.update(parse_flags(m.group(1)))
        elif line.strip() and not line.lstrip().startswith("#"):
            return flags, mapping, line
    return flags, mapping, None


def _fields(line: str) -> list[str]:
    return [f.strip().strip('"').strip() for f in line.split(",")]


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _split_name(name: str) -> tuple[str, str] | None:
    """``gyro_x_deg_s`` -> (``gyro_x``, ``deg_s``); a bare quantity -> (it, its SI unit)."""
    key = name.strip().lower()
    if key in GENERIC_QUANTITIES:
        return key, GENERIC_QUANTITIES[key][1][0]
    for quantity, (_, units) in GENERIC_QUANTITIES.items():
        for unit in units:
            if key == f"{quantity}_{unit}":
                return quantity, unit
    return None


def _layout(flags: dict[str, str], first: list[str], mapping: dict[str, str]) -> str:
    if "layout" in flags:
        return flags["layout"]
    if all(_is_number(f) for f in first):
        return "fpr2007" if len(first) == len(FPR2007_COLUMNS) + 1 else "unknown"
    names = [f.lower() for f in first]
    if set(FPR2007_COLUMNS) <= set(names[1:]):
        return "fpr2007"
    mapped = [mapping.get(f, f) for f in first]
    return "generic" if any(_split_name(f) and _split_name(f)[0] == "time" for f in mapped) \
        else "unknown"


class CsvReader:
    """Reader for CSV flight data (see the module docstring and ``docs/csv_format.md``).

    Parameters
    ----------
    mapping : dict of str -> str, optional
        Column renames for the generic layout (``{"my_gx": "gyro_x_deg_s"}``),
        applied before the file's own ``# fprlog-map:`` line.
    flags : dict of str -> str, optional
        Default unit flags (``{"length": "ft", "angle": "deg"}``) for files
        without a ``# fprlog-csv:`` line.
    """

    name = "csv"
    extensions = (".csv",)

    def __init__(self, mapping: dict[str, str] | None = None,
                 flags: dict[str, str] | None = None) -> None:
        self.mapping = dict(mapping or {})
        self.flags = {k.lower(): v.lower() for k, v in (flags or {}).items()}

    def sniff(self, head: bytes) -> bool:
        """True for text whose first data line is a header of a known layout (or 26 numbers)."""
        if b"\x00" in head:
            return False
        text = head.decode("utf-8", errors="ignore")
        if any(ord(c) < 32 and c not in "\r\n\t" for c in text):
            return False
        flags, mapping, first = _header_lines(text)
        if first is None or "," not in first:
            return False
        return _layout({**self.flags, **flags}, _fields(first), {**self.mapping, **mapping}) \
            != "unknown"

    def read(self, path: pathlib.Path) -> FlightLog:
        """Read a CSV log into a :class:`FlightLog` (SI units; time in seconds as written).

        Raises
        ------
        LogFormatError
            Not a file, not text, no known layout, bad unit flags, or no data rows.
        """
        path = pathlib.Path(path)
        text, damaged = _read_text(path)
        flags, mapping, first = _header_lines(text)
        flags = {**self.flags, **flags}
        mapping = {**self.mapping, **mapping}
        if first is None:
            raise LogFormatError("CSV file holds no header or data rows", path)
        layout = _layout(flags, _fields(first), mapping)
        _check_flags(flags, path)
        if layout == "unknown":
            raise LogFormatError("not a known CSV layout: the header needs a time column "
                                 "('time_s') or the study's 26 columns (see docs/csv_format.md)",
                                 path)
        header = not all(_is_number(f) for f in _fields(first))
        table, bad_rows = _table(text, header, path)
        if layout == "fpr2007":
            flight = _fpr2007(path, table, flags)
        else:
            flight = _generic(path, table, mapping)
        flight.corrupt_packets += bad_rows
        if bad_rows:
            flight.notes.append(f"{bad_rows} CSV rows could not be parsed and were skipped")
        if damaged:
            flight.notes.append(f"{damaged} lines held bytes that are not UTF-8 text (shown "
                                "as U+FFFD); the rows among them were skipped")
        vehicle = flags.get("vehicle", "unknown")
        flight.meta.update({"layout": layout, "flags": flags, "vehicle_type": vehicle,
                            "vehicle_class": vehicle_class(vehicle)})
        return flight


_TEXT_HEAD = 4096  # bytes at the start of a file that must be text (as the sniffer sees)


def _read_text(path: pathlib.Path) -> tuple[str, int]:
    """The file's text and the count of lines damaged by bytes that are not UTF-8 text."""
    try:
        raw = path.read_bytes()
    except IsADirectoryError as exc:
        raise LogFormatError("is a directory, not a log file", path) from exc
    except OSError as exc:
        raise LogFormatError(f"cannot read: {exc.strerror or exc}", path) from exc
    if b"\x00" in raw[:_TEXT_HEAD]:
        raise LogFormatError("binary data, not a CSV text file", path)
    try:
        return raw.decode("utf-8-sig"), 0
    except UnicodeDecodeError as exc:
        if exc.start < _TEXT_HEAD and not _mostly_text(raw[:_TEXT_HEAD]):
            raise LogFormatError(f"not UTF-8 text (byte {exc.start})", path) from exc
    # damage further in (a flipped byte, a zero-filled tail after a power loss): the
    # lines holding it are marked with U+FFFD, fail to parse and are counted as skipped
    text = re.sub("\x00+", "\ufffd", raw.decode("utf-8-sig", errors="replace"))
    return text, sum("\ufffd" in line for line in text.splitlines())


def _mostly_text(head: bytes) -> bool:
    """True when nearly all of ``head`` decodes as UTF-8 (a few damaged bytes at most)."""
    return head.decode("utf-8", errors="replace").count("\ufffd") <= max(2, len(head) // 500)


def _check_flags(flags: dict[str, str], path: pathlib.Path) -> None:
    for key, value in flags.items():
        if key not in _FLAG_VALUES:
            raise LogFormatError(f"unknown fprlog-csv flag {key!r} (known: "
                                 f"{', '.join(_FLAG_VALUES)})", path)
        allowed = _FLAG_VALUES[key]
        if allowed is not None and value not in allowed:
            raise LogFormatError(f"fprlog-csv flag {key}={value!r}: expected one of "
                                 f"{'|'.join(allowed)}", path)


def _table(text: str, header: bool, path: pathlib.Path) -> tuple[pd.DataFrame, int]:
    """All rows as float64 (NaN for empty cells) and the count of rows that were skipped."""
    import pandas as pd  # here, not at the top: detecting a log's format must not import pandas

    bad: list[int] = []

    def skip(_line: list[str]) -> None:
        bad.append(1)

    kwargs: dict[str, Any] = {"comment": "#", "skipinitialspace": True, "dtype": str,
                              "header": 0 if header else None, "keep_default_na": False}
    try:
        df = pd.read_csv(io.StringIO(text), **kwargs)
    except pd.errors.ParserError:
        df = pd.read_csv(io.StringIO(text), engine="python", on_bad_lines=skip, **kwargs)
    except pd.errors.EmptyDataError as exc:
        raise LogFormatError("CSV file holds no data rows", path) from exc
    if df.empty:
        raise LogFormatError("CSV file holds a header but no data rows", path)
    df.columns = [str(c).strip() for c in df.columns]
    raw = df.apply(lambda s: s.str.strip())
    num = raw.apply(pd.to_numeric, errors="coerce").astype(np.float64)
    unparsable = (num.isna() & (raw != "") & ~raw.isin(["nan", "NaN", "NAN"])).any(axis=1)
    num = num[~unparsable]
    if num.empty:
        raise LogFormatError("CSV file holds no numeric data rows", path)
    return num.reset_index(drop=True), len(bad) + int(unparsable.sum())


def _present(values: np.ndarray) -> bool:
    """A column group is present unless it is all NaN or all zeros (the study's "absent")."""
    finite = values[np.isfinite(values)]
    return finite.size > 0 and bool(np.any(finite != 0))


def _stream(kind: str, t: np.ndarray, cols: dict[str, np.ndarray], source: str,
            required: tuple[str, ...] | None = None, **notes: Any) -> Stream | None:
    """The rows where every required column is finite; None when the group is absent."""
    required = tuple(cols) if required is None else required
    block = np.column_stack([cols[c] for c in required])
    if not _present(block):
        return None
    rows = np.all(np.isfinite(block), axis=1)
    return Stream(kind, t[rows], {k: v[rows] for k, v in cols.items()}, source=source,
                  notes=dict(notes))


def _fpr2007_units(flags: dict[str, str]) -> tuple[float, float, float]:
    length = UNIT_FACTORS[flags.get("length", "m")]
    angle = UNIT_FACTORS[flags.get("angle", "rad")]
    latlon = UNIT_FACTORS[flags.get("latlon", flags.get("angle", "rad"))]
    return length, angle, latlon


def _fpr2007(path: pathlib.Path, table: pd.DataFrame, flags: dict[str, str]) -> FlightLog:
    if table.shape[1] != len(FPR2007_COLUMNS) + 1:
        raise LogFormatError(f"study layout needs 26 columns (time + 25), found "
                             f"{table.shape[1]}", path)
    names = [str(c).lower() for c in table.columns]
    if set(FPR2007_COLUMNS) <= set(names[1:]):  # a header: take the columns by name
        table = table.set_axis(names, axis=1)[[names[0], *FPR2007_COLUMNS]]
    table = table.set_axis(["time", *FPR2007_COLUMNS], axis=1)
    length, angle, latlon = _fpr2007_units(flags)
    col = {c: table[c].to_numpy(np.float64) for c in table.columns}
    t = col["time"]
    si = {c: col[c] * length for c in ("ax", "ay", "az", "u", "v", "w", "udot", "vdot", "wdot",
                                       "vt", "h", "odo")}
    si.update({c: col[c] * angle for c in ("p", "q", "r", "phi", "theta", "psi", "phidot",
                                           "thetadot", "psidot", "alpha", "beta")})
    lat, lon = np.degrees(col["lat"] * latlon), np.degrees(col["lgt"] * latlon)
    streams = {
        "imu": _stream("imu", t, {"gyro_x": si["p"], "gyro_y": si["q"], "gyro_z": si["r"],
                                  "accel_x": si["ax"], "accel_y": si["ay"],
                                  "accel_z": si["az"]}, "csv:p,q,r,ax,ay,az"),
        "gps": _gps_from_study(t, lat, lon, si["h"], flags),
        "attitude": _stream("attitude", t, {"roll": si["phi"], "pitch": si["theta"],
                                            "yaw": si["psi"]}, "csv:phi,theta,psi"),
        "airspeed": _stream("airspeed", t, {"airspeed": si["vt"]}, "csv:vt",
                            airspeed_kind="true"),
    }
    extra = {
        "body_velocity": _stream("body_velocity", t, {k: si[k] for k in "uvw"}, "csv:u,v,w"),
        "flow_angles": _stream("flow_angles", t, {"alpha": si["alpha"], "beta": si["beta"]},
                               "csv:alpha,beta"),
        "state_derivatives": _stream("state_derivatives", t, {
            k: si[k] for k in ("udot", "vdot", "wdot", "phidot", "thetadot", "psidot")},
            "csv:udot..psidot"),
        "odometer": _stream("odometer", t, {"odo": si["odo"]}, "csv:odo"),
    }
    return _flightlog(path, streams, extra, absent=[k for k, s in {**streams, **extra}.items()
                                                    if s is None])


def _gps_from_study(t: np.ndarray, lat: np.ndarray, lon: np.ndarray, h: np.ndarray,
                    flags: dict[str, str]) -> Stream | None:
    nan = np.full(t.shape, np.nan)
    fix = np.where(np.isfinite(lat) & np.isfinite(lon) & np.isfinite(h), 3.0, 0.0)
    cols = {"lat": lat, "lon": lon, "height": h, "vel_n": nan, "vel_e": nan, "vel_d": nan,
            "fix_type": fix, "satellites": nan, "h_acc": nan, "v_acc": nan, "s_acc": nan}
    return _stream("gps", t, cols, "csv:h,lat,lgt", required=("lat", "lon", "height"),
                   height_datum=flags.get("height", "msl"))


def _generic_columns(table: pd.DataFrame, mapping: dict[str, str], path: pathlib.Path
                     ) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """(known quantities in SI, other numeric columns as they are)."""
    known: dict[str, np.ndarray] = {}
    other: dict[str, np.ndarray] = {}
    for name in table.columns:
        split = _split_name(mapping.get(name, name))
        values = table[name].to_numpy(np.float64)
        if split is None:
            other[name] = values
            continue
        quantity, unit = split
        if quantity in known:
            raise LogFormatError(f"column {name!r} repeats quantity {quantity!r}", path)
        si = values * UNIT_FACTORS[unit]
        known[quantity] = np.degrees(si) if quantity in ("lat", "lon") and unit == "rad" else si
    return known, other


def _of_kind(known: dict[str, np.ndarray], kind: str) -> dict[str, np.ndarray]:
    return {q: v for q, v in known.items() if GENERIC_QUANTITIES[q][0] == kind}


def _generic(path: pathlib.Path, table: pd.DataFrame, mapping: dict[str, str]) -> FlightLog:
    known, other = _generic_columns(table, mapping, path)
    if "time" not in known:
        raise LogFormatError("generic CSV layout needs a time column (e.g. 'time_s')", path)
    t = known.pop("time")
    streams: dict[str, Stream | None] = {}
    bias: list[Stream] = []
    for kind, required in _REQUIRED.items():
        cols = _of_kind(known, kind)
        if cols and not set(required) <= set(cols):
            missing = ", ".join(sorted(set(required) - set(cols)))
            raise LogFormatError(f"{kind} columns incomplete: missing {missing}", path)
        notes = {"airspeed_kind": "true"} if kind == "airspeed" else {}
        streams[kind] = _stream(kind, t, cols, f"csv:{kind}", required, **notes) if cols else None
    if bias_cols := _of_kind(known, "onboard_bias"):
        stream = _stream("onboard_bias", t, bias_cols, "csv:onboard_bias",
                         required=tuple(bias_cols))
        bias = [] if stream is None else [stream]
    gps = streams.get("gps")
    if gps is not None and "fix_type" not in gps:
        gps.columns["fix_type"] = np.full(len(gps), 3.0)
        gps.notes["fix_type"] = "not in the file: every row with a position taken as a 3D fix"
    extra = {"other_columns": Stream("other", t, other, "csv")} if other else {}
    flight = _flightlog(path, streams, extra, absent=[k for k, s in streams.items() if s is None])
    flight.onboard_bias = bias
    return flight


def _flightlog(path: pathlib.Path, streams: dict[str, Stream | None],
               extra: dict[str, Stream | None], absent: list[str]) -> FlightLog:
    flight = FlightLog(
        path=str(path), format="csv",
        imu=[streams["imu"]] if streams.get("imu") is not None else [],
        gps=[streams["gps"]] if streams.get("gps") is not None else [],
        attitude=streams.get("attitude"), airspeed=streams.get("airspeed"),
        extra={k: s for k, s in extra.items() if s is not None},
        meta={"autopilot": "none", "vehicle_type": "unknown", "firmware": None},
    )
    if absent:
        flight.notes.append("not in the file (empty or all-zero columns): " + ", ".join(absent))
    _logger.debug("read %s: %s", path, ", ".join(k for k, _ in flight.streams()))
    return flight
