"""The fleet report: parameter distributions across logs, per-vehicle trends, outliers.

Built from the summary table (:mod:`fprlog.batch.summary`), using only the
``ok`` rows and, per parameter, only the logs where it was identifiable (a
held parameter's nominal value says nothing about the sensor).

* **distributions**: n, median, robust sigma (1.4826 MAD), 5th / 95th
  percentiles, min, max, in display units (gyro biases deg/s, accelerometer
  biases mg, gain errors ``gain - 1`` in %);
* **outliers**: the modified z-score ``z = 0.6745 (x - median) / MAD`` of
  Iglewicz & Hoaglin (1993), flagged beyond :data:`Z_OUTLIER` = 3.5; when
  MAD = 0 the mean absolute deviation is used (``z = (x - median) / (1.2533
  MeanAD)``), and a parameter with no spread at all flags nothing; parameters
  identified in fewer than :data:`MIN_OUTLIER_LOGS` logs flag nothing;
* **per-vehicle trends**, when logs carry a ``vehicle_id``: for each vehicle
  with at least :data:`MIN_TREND_LOGS` calibrated logs, the least-squares slope
  of each parameter against flight date (per 30 days) when every log has a
  date, else against flight order (per flight).
"""

from __future__ import annotations

import datetime as dt
import html
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from fprlog.batch.summary import parameter_names
from fprlog.report.units import human_unit

__all__ = ["Z_OUTLIER", "MIN_TREND_LOGS", "MIN_OUTLIER_LOGS", "FleetStats", "robust_z",
           "fleet_stats", "render_fleet_markdown", "render_fleet_html"]

Z_OUTLIER = 3.5
MIN_TREND_LOGS = 3
MIN_OUTLIER_LOGS = 5


def robust_z(values: np.ndarray) -> np.ndarray:
    """Modified z-scores (Iglewicz & Hoaglin 1993); zeros when the values have no spread."""
    x = np.asarray(values, float)
    if x.size == 0:
        return x
    med = np.median(x)
    mad = np.median(np.abs(x - med))
    if mad > 0:
        return 0.6745 * (x - med) / mad
    mean_ad = np.mean(np.abs(x - med))
    if mean_ad > 0:
        return (x - med) / (1.253314 * mean_ad)
    return np.zeros_like(x)


@dataclass
class FleetStats:
    """What the fleet report shows (tables of display-unit values)."""

    counts: dict[str, int]
    distributions: pd.DataFrame
    outliers: pd.DataFrame
    trends: pd.DataFrame
    problems: pd.DataFrame
    values: dict[str, pd.DataFrame] = field(default_factory=dict)


def _values(df: pd.DataFrame, name: str) -> pd.DataFrame:
    ok = df[(df["status"] == "ok") & df[f"{name}_identifiable"].fillna(False).astype(bool)]
    ok = ok[np.isfinite(ok[name].astype(float))]
    unit, f, off = human_unit(name)
    return pd.DataFrame({"path": ok["path"], "vehicle_id": ok["vehicle_id"],
                         "flight_time": ok["flight_time"],
                         "value": (ok[name].astype(float) - off) * f})


def _trend_x(sub: pd.DataFrame) -> tuple[np.ndarray, str]:
    times = pd.to_datetime(sub["flight_time"], utc=True, errors="coerce")
    if times.notna().all() and times.nunique() > 1:
        days = (times - times.min()).dt.total_seconds().to_numpy() / 86400.0
        return days / 30.0, "per 30 days"
    return np.arange(len(sub), dtype=float), "per flight"


def _trends(values: dict[str, pd.DataFrame]) -> pd.DataFrame:
    rows = []
    for name, v in values.items():
        v = v[v["vehicle_id"].notna()]
        for vid, sub in v.groupby("vehicle_id", sort=True):
            if len(sub) < MIN_TREND_LOGS:
                continue
            sub = sub.assign(_t=pd.to_datetime(sub["flight_time"], utc=True, errors="coerce"))
            sub = sub.sort_values("_t", kind="stable")
            x, per = _trend_x(sub)
            slope = float(np.polyfit(x, sub["value"].to_numpy(), 1)[0])
            rows.append({"vehicle_id": vid, "parameter": name, "unit": human_unit(name)[0],
                         "n": len(sub), "first": float(sub["value"].iloc[0]),
                         "last": float(sub["value"].iloc[-1]),
                         "median": float(sub["value"].median()), "slope": slope, "per": per})
    return pd.DataFrame(rows, columns=["vehicle_id", "parameter", "unit", "n", "first", "last",
                                       "median", "slope", "per"])


def fleet_stats(df: pd.DataFrame) -> FleetStats:
    """Distributions, outliers, trends and problem logs of a summary table."""
    counts = {s: int((df["status"] == s).sum()) for s in ("ok", "failed", "skipped")}
    counts["total"] = len(df)
    dist, outl = [], []
    values: dict[str, pd.DataFrame] = {}
    for name in parameter_names(df.columns):
        v = _values(df, name)
        if v.empty:
            continue
        values[name] = v
        x = v["value"].to_numpy()
        med = float(np.median(x))
        dist.append({"parameter": name, "unit": human_unit(name)[0], "n": len(x), "median": med,
                     "robust_sigma": float(1.4826 * np.median(np.abs(x - med))),
                     "p05": float(np.percentile(x, 5)), "p95": float(np.percentile(x, 95)),
                     "min": float(x.min()), "max": float(x.max())})
        z = robust_z(x) if len(x) >= MIN_OUTLIER_LOGS else np.zeros_like(x)
        for i in np.flatnonzero(np.abs(z) > Z_OUTLIER):
            outl.append({"path": v["path"].iloc[i], "vehicle_id": v["vehicle_id"].iloc[i],
                         "parameter": name, "unit": human_unit(name)[0],
                         "value": float(x[i]), "fleet_median": med, "robust_z": float(z[i])})
    bad = df[df["status"] != "ok"][["path", "status", "error_type", "error"]]
    return FleetStats(
        counts=counts,
        distributions=pd.DataFrame(dist, columns=["parameter", "unit", "n", "median",
                                                  "robust_sigma", "p05", "p95", "min", "max"]),
        outliers=pd.DataFrame(outl, columns=["path", "vehicle_id", "parameter", "unit", "value",
                                             "fleet_median", "robust_z"]),
        trends=_trends(values), problems=bad.reset_index(drop=True), values=values)


# ---------------------------------------------------------------- rendering
def _cell(v: Any) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "–"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def _md_table(df: pd.DataFrame) -> str:
    if df.empty:
        return "_none_\n"
    esc = lambda v: _cell(v).replace("|", "\\|").replace("\n", " ")  # noqa: E731
    lines = ["| " + " | ".join(df.columns) + " |", "|" + "---|" * len(df.columns)]
    lines += ["| " + " | ".join(esc(v) for v in row) + " |"
              for row in df.itertuples(index=False)]
    return "\n".join(lines) + "\n"


def _header(stats: FleetStats) -> str:
    c = stats.counts
    return (f"{c['total']} logs: {c['ok']} calibrated, {c['failed']} failed, "
            f"{c['skipped']} skipped (cannot give a calibration or duplicate)")


_SECTIONS = (("Parameter distributions", "distributions",
              "Logs where the parameter was identifiable; display units (gyro bias deg/s, "
              "accelerometer bias mg, gain error %)."),
             ("Outliers", "outliers",
              f"Modified z-score (Iglewicz & Hoaglin 1993) beyond {Z_OUTLIER}, for parameters "
              f"identified in at least {MIN_OUTLIER_LOGS} logs."),
             ("Per-vehicle trends", "trends",
              f"Vehicles with at least {MIN_TREND_LOGS} calibrated logs: least-squares slope "
              "of each parameter against flight date (or order)."),
             ("Failed and skipped logs", "problems", ""))


def render_fleet_markdown(stats: FleetStats, *, title: str = "fprlog fleet summary") -> str:
    """The fleet report as Markdown."""
    parts = [f"# {title}\n", _header(stats) + "\n"]
    for head, attr, note in _SECTIONS:
        parts.append(f"## {head}\n")
        if note:
            parts.append(note + "\n")
        parts.append(_md_table(getattr(stats, attr)))
    return "\n".join(parts)


def _html_table(df: pd.DataFrame) -> str:
    if df.empty:
        return "<p><em>none</em></p>"
    head = "".join(f"<th>{html.escape(str(c))}</th>" for c in df.columns)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(_cell(v))}</td>" for v in row) + "</tr>"
                   for row in df.itertuples(index=False))
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def _histograms(stats: FleetStats) -> str | None:
    """One PNG (data URI) of every parameter's histogram, or None without matplotlib."""
    try:
        from matplotlib.figure import Figure

        from fprlog.report.plots import to_data_uri
    except ImportError:
        return None
    names = list(stats.values)
    if not names:
        return None
    cols = min(3, len(names))
    rows = math.ceil(len(names) / cols)
    fig = Figure(figsize=(3.6 * cols, 2.4 * rows), dpi=80, layout="constrained")
    axes = fig.subplots(rows, cols, squeeze=False)
    for ax, name in zip(axes.flat, names):
        ax.hist(stats.values[name]["value"], bins="auto", color="#4477aa")
        ax.set_title(f"{name} ({human_unit(name)[0]})", fontsize=9)
        ax.tick_params(labelsize=7)
    for ax in list(axes.flat)[len(names):]:
        ax.set_visible(False)
    return to_data_uri(fig)


def render_fleet_html(stats: FleetStats, *, title: str = "fprlog fleet summary") -> str:
    """The fleet report as one self-contained HTML page (histograms inline when matplotlib
    is installed; no scripts, no network)."""
    when = dt.datetime.now(dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    parts = [f"<h1>{html.escape(title)}</h1>",
             f"<p id='counts'>{html.escape(_header(stats))} &middot; written {when}</p>"]
    for head, attr, note in _SECTIONS:
        parts.append(f"<section id='{attr}'><h2>{html.escape(head)}</h2>")
        if note:
            parts.append(f"<p>{html.escape(note)}</p>")
        if attr == "distributions":
            uri = _histograms(stats)
            if uri:
                parts.append(f"<img alt='parameter histograms' src='{uri}'>")
        parts.append(_html_table(getattr(stats, attr)) + "</section>")
    style = ("body{font-family:sans-serif;margin:2em;max-width:80em}table{border-collapse:"
             "collapse;font-size:90%}td,th{border:1px solid #ccc;padding:2px 6px;text-align:"
             "right}th{background:#eee}img{max-width:100%}")
    return (f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>"
            f"{html.escape(title)}</title><style>{style}</style></head><body>"
            + "\n".join(parts) + "</body></html>\n")
