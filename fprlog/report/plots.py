"""The report's figures: matplotlib (Agg, no display), returned as inline ``data:`` URIs.

Each function takes :class:`fprlog.calibrate.result.Histories` (or one of its
traces) and returns ``data:image/png;base64,...``, so the HTML report needs no
other file and no network. Figures are built on ``matplotlib.figure.Figure``
directly (no pyplot state), so report generation is safe in library code.
Display units are for people: angles and rates in degrees, positions in m;
the data stay SI. The air-data figures (:func:`airspeed_figure`, :func:`wind_figure`,
:func:`flow_angle_figure`) also take the result's ``air_data`` block
(:mod:`fprlog.calibrate.air_data`) for the fitted constants.
"""

from __future__ import annotations

import base64
import io

import numpy as np

from typing import Any, Mapping

from fprlog.calibrate.result import BiasTrace, Histories
from fprlog.report.rows.parameters import PARAM_ORDER, estimator_parameters
from fprlog.report.units import channel_unit, human_unit

__all__ = ["to_data_uri", "track_figure", "output_figure", "bias_figure", "comparison_figure",
           "airspeed_figure", "wind_figure", "flow_angle_figure", "AIRSPEED_CHANNELS",
           "allan_figure"]

#: the airspeed channels of the fit (a pitot's reading, a true airspeed)
AIRSPEED_CHANNELS = ("pitot_airspeed", "airspeed")

_DPI = 110


def _figure(w: float, h: float, rows: int = 1, cols: int = 1, **kw):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(w, h), dpi=_DPI, layout="constrained")
    axes = fig.subplots(rows, cols, squeeze=False, **kw)
    return fig, axes


def to_data_uri(fig, fmt: str = "png") -> str:
    """Render a figure to a ``data:image/png;base64,`` (or ``svg+xml``) URI."""
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt)
    mime = "image/svg+xml" if fmt == "svg" else f"image/{fmt}"
    return f"data:{mime};base64," + base64.b64encode(buf.getvalue()).decode("ascii")


def _colors(n: int) -> list:
    from matplotlib import colormaps

    cmap = colormaps["tab10"]
    return [cmap(i % 10) for i in range(n)]


def _legend_outside(fig, handles: list, labels: list[str], loc: str = "outside upper center",
                    max_cols: int = 6) -> None:
    """One figure legend beside the axes (constrained layout makes room for it), in as many
    columns as fit, so that it never covers data whatever the number of segments."""
    if handles:
        fig.legend(handles, labels, loc=loc, ncols=min(len(handles), max_cols), fontsize=7,
                   frameon=False)


def track_figure(h: Histories) -> str:
    """North-east track and height over time, the used segments coloured by their maneuver
    (one legend entry per maneuver kind, whatever the number of segments)."""
    from matplotlib.lines import Line2D

    fig, ax = _figure(10, 4.2, 1, 2, width_ratios=[1, 1.4])
    t, ned = h.track_time, h.track_ned
    ax[0, 0].plot(ned[:, 1], ned[:, 0], color="0.75", lw=1)
    ax[0, 1].plot(t, -ned[:, 2], color="0.75", lw=1)
    used = [w for w in h.segments if w.used]
    kinds = list(dict.fromkeys(w.kind for w in used))
    color = dict(zip(kinds, _colors(len(kinds))))
    for w in used:
        m = (t >= w.t_start) & (t <= w.t_end)
        c = color[w.kind]
        ax[0, 0].plot(ned[m, 1], ned[m, 0], color=c, lw=2)
        ax[0, 1].plot(t[m], -ned[m, 2], color=c, lw=2)
        ax[0, 1].axvspan(w.t_start, w.t_end, color=c, alpha=0.12)
    handles = [Line2D([], [], color="0.75", lw=1)] + [Line2D([], [], color=color[k], lw=2)
                                                      for k in kinds]
    labels = ["flight"] + [f"{k} ({sum(w.kind == k for w in used)})" for k in kinds]
    if ned.shape[0]:
        ax[0, 0].plot(ned[0, 1], ned[0, 0], "k^", ms=7)
        handles.append(Line2D([], [], color="k", marker="^", ms=7, ls=""))
        labels.append("first fix")
    ax[0, 0].set(xlabel="east (m)", ylabel="north (m)", title="track (NED about the first fix)")
    ax[0, 0].set_aspect("equal", adjustable="datalim")
    ax[0, 1].set(xlabel="time (s)", ylabel="height above first fix (m)",
                 title="height; used segments shaded")
    for a in ax.flat:
        a.grid(alpha=0.3)
    _legend_outside(fig, handles, labels, loc="outside lower center", max_cols=8)
    return to_data_uri(fig)


def output_figure(h: Histories, channel: str) -> str:
    """Measured (dots) vs reconstructed (line) of one channel over the used segments, and
    the residual below."""
    traces = [o for o in h.outputs if o.channel == channel]
    unit, f = channel_unit(traces[0].unit if traces else "1")
    fig, ax = _figure(10, 3.6, 2, 1, sharex=True, height_ratios=[2, 1])
    for o, c in zip(traces, _colors(len(traces))):
        meas = np.unwrap(o.measured) if o.channel in ("yaw", "roll", "course") else o.measured
        model = meas + o.residual
        ax[0, 0].plot(o.time, meas * f, ".", color="0.35", ms=2.5)
        ax[0, 0].plot(o.time, model * f, "-", color=c, lw=1.4, label=f"seg {o.segment}")
        ax[1, 0].plot(o.time, o.residual * f, "-", color=c, lw=0.9)
    ax[0, 0].set(ylabel=f"{channel} ({unit})", title=f"{channel}: measured (dots) and "
                 "reconstructed (lines)")
    ax[1, 0].axhline(0.0, color="k", lw=0.6)
    ax[1, 0].set(xlabel="time (s)", ylabel=f"residual ({unit})")
    for a in ax.flat:
        a.grid(alpha=0.3)
    return to_data_uri(fig)


def bias_figure(trace: BiasTrace, names: list[str] | None = None) -> str:
    """Parameter histories of one estimator, one panel per parameter, 1-sigma bands where
    known, in the table's units: gyro biases deg/s, accelerometer biases mg, gains as the
    gain error (gain - 1) in %."""
    names = [n for n in (names or list(trace.values)) if n in trace.values]
    cols = 3
    rows = max(1, -(-len(names) // cols))
    fig, ax = _figure(10, 1.9 * rows + 0.6, rows, cols, sharex=True)
    for a in ax.flat[len(names):]:
        a.set_visible(False)
    for a, name in zip(ax.flat, names):
        du, f, off = human_unit(name)
        v = (np.asarray(trace.values[name], float) - off) * f
        a.plot(trace.time, v, lw=1.1, color="C0")
        s = trace.sigma.get(name)
        if s is not None:
            a.fill_between(trace.time, v - s * f, v + s * f, color="C0", alpha=0.25, lw=0,
                           label="±1σ")
        a.set_title(f"{name} ({du}{' error' if du == '%' else ''})", fontsize=9)
        a.grid(alpha=0.3)
    for a in ax[-1]:
        a.set_xlabel("time (s)")
    fig.suptitle(trace.source, fontsize=10)
    return to_data_uri(fig)


def comparison_figure(result) -> str | None:
    """The references against fprlog's estimates, one row per sensor parameter: the UKF's
    value (with its 2-sigma bar), the onboard estimator's and the rest windows' (with its
    2-sigma bar, :mod:`fprlog.rest`), minus fprlog's estimate, about
    fprlog's own 2-sigma band, in the table's units; one panel per group (gyro biases deg/s,
    accelerometer biases mg, gain errors %). Where the bars overlap zero the methods agree.
    Held parameters are marked ``held``. None when the result has no sensor parameter."""
    oe = result.get("parameters") or {}
    ukf = estimator_parameters(result.get("ukf"))
    onb = estimator_parameters(result.get("onboard"))
    rest = estimator_parameters((result.get("references") or {}).get("rest"))
    groups = [(title, [n for n in PARAM_ORDER if n.startswith(prefix) and n in oe])
              for title, prefix in (("gyro biases", "gyro_bias"), ("accelerometer biases",
                                    "accel_bias"), ("gain errors", ("gyro_gain", "accel_gain")))]
    groups = [(t, names) for t, names in groups if names]
    if not groups:
        return None
    fig, ax = _figure(10, 0.42 * sum(len(n) for _, n in groups) + 1.1 * len(groups),
                      len(groups), 1, height_ratios=[len(n) + 1 for _, n in groups])
    labelled: set[str] = set()

    def label(name: str) -> str | None:
        if name in labelled:
            return None
        labelled.add(name)
        return name

    for a, (title, names) in zip(ax[:, 0], groups):
        unit = human_unit(names[0])[0]
        ys = np.arange(len(names))[::-1].astype(float)
        for y, n in zip(ys, names):
            _, f, off = human_unit(n)
            p = oe[n]
            ref = float(p.get("value", off))
            if p.get("identifiable") and p.get("sigma") is not None:
                s2 = 2 * float(p["sigma"]) * f
                a.barh(y, 2 * s2, left=-s2, height=0.7, color="C0", alpha=0.22, lw=0,
                       label=label("fprlog ±2σ"))
            else:
                a.annotate("held", (0.0, y), xytext=(4, 0), textcoords="offset points",
                           color="0.4", fontsize=8, va="center")
            u = ukf.get(n)
            if u and u.get("value") is not None:
                s = u.get("sigma")
                a.errorbar((float(u["value"]) - ref) * f, y + 0.12,
                           xerr=None if s is None else 2 * float(s) * f, fmt="s", color="C1",
                           ms=4, capsize=3, label=label("UKF ±2σ"))
            o = onb.get(n)
            if o and o.get("value") is not None:
                a.plot((float(o["value"]) - ref) * f, y - 0.15, "D", color="C2", ms=5,
                       label=label("onboard EKF"))
            r = rest.get(n)
            if r and r.get("value") is not None:
                s = r.get("sigma")
                a.errorbar((float(r["value"]) - ref) * f, y - 0.32,
                           xerr=None if s is None else 2 * float(s) * f, fmt="^", color="C3",
                           ms=5, capsize=3, label=label("rest windows ±2σ"))
        a.axvline(0.0, color="C0", lw=1.0)
        a.set_yticks(ys, names, fontsize=8)
        a.set_ylim(-0.8, len(names) - 0.2)
        a.set_xlabel(f"{title}: reference - fprlog ({unit})", fontsize=9)
        a.grid(alpha=0.3, axis="x")
    handles, labels = [], []
    for a in ax[:, 0]:
        h, lab = a.get_legend_handles_labels()
        handles += h
        labels += lab
    if handles:
        fig.legend(handles, labels, loc="outside upper right", ncols=len(handles), fontsize=8)
    fig.suptitle("references minus fprlog's estimate (0 = agreement)", fontsize=10, x=0.3)
    return to_data_uri(fig)


def airspeed_figure(h: Histories) -> str | None:
    """The airspeed sensor over the used segments: its reading in true-airspeed units
    (dots), the model of that reading (lines: ``sqrt(gain V_T^2 + bias)`` for a pitot), the
    reconstructed true airspeed ``V_T`` (dashed) and the residual below (model - reading);
    None without an airspeed channel in the fit."""
    traces = [o for o in h.outputs if o.channel in AIRSPEED_CHANNELS]
    if not traces:
        return None
    fig, ax = _figure(10, 4.0, 2, 1, sharex=True, height_ratios=[2, 1])
    colors = dict(zip(sorted({o.segment for o in traces}), _colors(len(traces))))
    true = {a.segment: a for a in h.air}
    for o in traces:
        c = colors[o.segment]
        ax[0, 0].plot(o.time, o.measured, ".", color="0.35", ms=2.5)
        ax[0, 0].plot(o.time, o.model, "-", color=c, lw=1.4, label=f"seg {o.segment}")
        a = true.get(o.segment)
        if a is not None and o.channel == "pitot_airspeed":
            ax[0, 0].plot(a.time, a.airspeed, "--", color=c, lw=1.0)
        ax[1, 0].plot(o.time, o.residual, "-", color=c, lw=0.9)
    what = ("the sensor's reading (dots, TAS units), the model of the reading (lines), "
            "the true airspeed (dashed)" if traces[0].channel == "pitot_airspeed" else
            "measured (dots) and reconstructed (lines) true airspeed")
    ax[0, 0].set(ylabel="airspeed (m/s)", title=f"airspeed: {what}")
    ax[0, 0].title.set_fontsize(9)
    ax[1, 0].axhline(0.0, color="k", lw=0.6)
    ax[1, 0].set(xlabel="time (s)", ylabel="residual (m/s)")
    for a in ax.flat:
        a.grid(alpha=0.3)
    return to_data_uri(fig)


def wind_figure(h: Histories, wind: Mapping[str, Any] | None) -> str | None:
    """The fitted wind (north and east, m/s toward) beside the autopilot's own wind estimate
    over time where the log has it; None without a fitted wind.

    A constant wind is a line with its 1-sigma band over the used segments; a drifting one
    (``wind_n_rate``, ``wind_e_rate`` about ``epoch_s``, :mod:`fprlog.calibrate.air_data`)
    its linear drift (dashed, the band its 1-sigma at the epoch) and the constant value each
    used segment was fitted with (solid steps)."""
    if not wind or "wind_n" not in wind or "wind_e" not in wind:
        return None
    used = [w for w in h.segments if w.used]
    span = ((min(w.t_start for w in used), max(w.t_end for w in used)) if used else
            (float(h.track_time[0]), float(h.track_time[-1])) if h.track_time.size else (0, 1))
    tt = np.linspace(span[0], span[1], 50)
    epoch = wind.get("epoch_s")
    fig, ax = _figure(10, 3.8, 2, 1, sharex=True)
    onb = h.onboard_wind
    for a, key, axis in ((ax[0, 0], "wind_n", "north"), (ax[1, 0], "wind_e", "east")):
        e = wind[key]
        v, sig = float(e["value"]), e.get("sigma")
        rate = (wind.get(f"{key}_rate") or {}).get("value")
        drift = rate is not None and epoch is not None
        line = v + float(rate) * (tt - float(epoch)) if drift else np.full(tt.size, v)
        a.plot(tt, line, "--" if drift else "-", color="C0", lw=1.4 if drift else 2,
               label="fprlog (linear drift)" if drift else "fprlog (constant)")
        if sig is not None:
            a.fill_between(tt, line - float(sig), line + float(sig), color="C0", alpha=0.25,
                           lw=0, label="±1σ" + (" at the epoch" if drift else ""))
        if drift:
            for w, sv in zip(used, wind.get("segments") or []):
                a.plot([w.t_start, w.t_end], [sv[key]] * 2, "-", color="C0", lw=2.2,
                       label="per segment" if w is used[0] else None)
        if onb is not None and key in onb.values:
            a.plot(onb.time, onb.values[key], "-", color="C2", lw=1.0,
                   label=f"autopilot ({onb.source})")
        a.set_ylabel(f"wind {axis} (m/s)")
        a.grid(alpha=0.3)
    _legend_outside(fig, *ax[0, 0].get_legend_handles_labels(), loc="outside upper right")
    ax[0, 0].set_title("wind (NED components, the direction it blows toward): fprlog's over "
                       "the used segments, the autopilot's over time", fontsize=9)
    ax[1, 0].set_xlabel("time (s)")
    return to_data_uri(fig)


def flow_angle_figure(h: Histories, vanes: Mapping[str, Any] | None = None) -> str | None:
    """The reconstructed angle of attack and sideslip (deg) over the used segments (lines:
    the model's air-relative body velocity), with the vanes' readings where logged (grey
    dots) and, where the fit calibrated a vane, its reading corrected by the fitted gain and
    bias, ``(reading - bias) / gain`` (coloured dots); None without
    :attr:`Histories.air`."""
    from matplotlib.lines import Line2D

    if not h.air:
        return None
    f = 180.0 / np.pi
    fig, ax = _figure(10, 4.2, 2, 1, sharex=True)
    colors = dict(zip(sorted({a.segment for a in h.air}), _colors(len(h.air))))
    for a in h.air:
        c = colors[a.segment]
        ax[0, 0].plot(a.time, a.alpha * f, "-", color=c, lw=1.3)
        ax[1, 0].plot(a.time, a.beta * f, "-", color=c, lw=1.3)
    calibrated = False
    for k, ch in enumerate(("alpha", "beta")):
        cal = (vanes or {}).get(ch) or {}
        gain = float((cal.get("gain") or {}).get("value", 1.0))
        bias = float((cal.get("bias") or {}).get("value", 0.0))
        for o in (o for o in h.outputs if o.channel == ch):
            c = colors.get(o.segment, "C0")
            ax[k, 0].plot(o.time, o.measured * f, ".", color="0.55", ms=2.0)
            if cal:
                ax[k, 0].plot(o.time, (o.measured - bias) / gain * f, ".", color=c, ms=2.0)
                calibrated = True
    ax[0, 0].set(ylabel="angle of attack (deg)")
    ax[1, 0].set(ylabel="sideslip (deg)", xlabel="time (s)")
    vane = any(o.channel in ("alpha", "beta") for o in h.outputs)
    ax[0, 0].set_title("reconstructed flow angles over the used segments" + (
        "" if vane else "; no vanes logged"), fontsize=9)
    handles = [Line2D([], [], color="C0", lw=1.3)]
    labels = [f"reconstructed, a colour per segment ({len(h.air)})"]
    if vane:
        handles.append(Line2D([], [], color="0.55", marker=".", ls=""))
        labels.append("vane reading")
    if calibrated:
        handles.append(Line2D([], [], color="C0", marker=".", ls=""))
        labels.append("vane reading corrected by the fitted gain and bias")
    for a in ax.flat:
        a.grid(alpha=0.3)
    _legend_outside(fig, handles, labels, loc="outside upper right")
    return to_data_uri(fig)


def allan_figure(block: Mapping[str, Any] | None) -> str | None:
    """Log-log overlapping Allan deviation of each axis, one panel per sensor (gyro in
    deg/h, accelerometer in mg), from the result's ``imu_noise`` block: solid over the
    reliable range (tau <= T/10), dotted beyond; the slope -1/2 line of the random walk
    read at tau = 1 s (dashed) and the bias instability's floor 0.664 B (a marker at its
    tau). None without a measurement."""
    from matplotlib.lines import Line2D

    if not block or not block.get("axes"):
        return None
    axes_b = block["axes"]
    tmax = float(block.get("reliable_tau_max_s") or 0.0)
    fig, ax = _figure(10, 3.8, 1, 2)
    panels = (("gyro", np.degrees(1.0) * 3600.0, "Allan deviation (deg/h)"),
              ("accel", 1000.0 / 9.80665, "Allan deviation (mg)"))
    for k, (sensor, scale, label) in enumerate(panels):
        a = ax[0, k]
        for c, axis in zip(_colors(3), (f"{sensor}_{x}" for x in "xyz")):
            v = axes_b.get(axis)
            if not v:
                continue
            tau = np.asarray(v["allan"]["tau_s"], float)
            adev = np.asarray(v["allan"]["adev"], float) * scale
            ok = tau <= tmax * (1.0 + 1e-9)
            a.loglog(tau[ok], adev[ok], "-o", color=c, ms=3, lw=1.3, label=axis[-1])
            beyond = np.flatnonzero(~ok)
            if beyond.size:
                j = np.arange(max(beyond[0] - 1, 0), tau.size)
                a.loglog(tau[j], adev[j], ":", color=c, lw=1.0)
            if v.get("random_walk") is not None:
                n = float(v["random_walk"]) * scale
                a.loglog(tau, n / np.sqrt(tau), "--", color=c, lw=0.8, alpha=0.8)
                a.plot([1.0], [n], "s", color=c, ms=4, mfc="none")
            if v.get("bias_instability") is not None:
                b = float(v["bias_instability"]) * 0.664 * scale
                a.plot([float(v["bias_instability_tau_s"])], [b], "v", color=c, ms=6)
        if tmax > 0:
            a.axvline(tmax, color="0.6", lw=0.8)
        a.set(xlabel="tau (s)", ylabel=label)
        a.set_title(f"{sensor}: rest window {block.get('window_s', 0):.0f} s", fontsize=9)
        a.grid(alpha=0.3, which="both")
    handles = [Line2D([], [], color=c, lw=1.3) for c in _colors(3)] + [
        Line2D([], [], color="0.3", ls="--", lw=0.8),
        Line2D([], [], color="0.3", marker="s", mfc="none", ls=""),
        Line2D([], [], color="0.3", marker="v", ls=""),
        Line2D([], [], color="0.6", lw=0.8)]
    labels = ["x", "y", "z", "slope -1/2 (random walk)", "random walk N at tau = 1 s",
              "bias instability floor 0.664 B", "tau = T/10 (reliable to here)"]
    _legend_outside(fig, handles, labels, max_cols=7)
    return to_data_uri(fig)
