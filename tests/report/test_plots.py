"""The report's figures hold from 1 to 120 segments (issue 29 item 7): every legend inside
its figure and off every axes it does not belong to, no axes collapsed, no matplotlib
warning; the UKF's histories break their line between segments."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from fprlog.report import plots
from fprlog.report.html import render_html
from figure_layout import capture_figures as _capture, layout_problems
from many_segments import many_segments, ukf_result


@pytest.mark.parametrize("n", [1, 40, 120])
def test_legends_and_layouts_hold_for_any_number_of_segments(n, monkeypatch):
    result, hist = many_segments(n)
    figs = _capture(monkeypatch)
    with warnings.catch_warnings():
        warnings.simplefilter("error")          # constrained_layout not applied, ...
        render_html(result, hist)
    # comparison, airspeed, wind, flow angles, track, 4 outputs, UKF biases
    assert len(figs) == 10
    assert sum(len(f.legends) + sum(a.get_legend() is not None for a in f.axes)
               for f in figs) >= 4
    problems = [p for f in figs for p in layout_problems(f)]
    assert problems == []


def test_legend_entries_do_not_grow_with_the_segments(monkeypatch):
    """One entry per kind (of trace, of maneuver), not per segment: 40 and 120 segments
    (every maneuver kind present in both) give the same legends."""
    sizes = {}
    for n in (40, 120):
        result, hist = many_segments(n)
        figs = _capture(monkeypatch)
        render_html(result, hist)
        sizes[n] = [sum(len(leg.get_texts()) for leg in f.legends) for f in figs]
        monkeypatch.undo()
    assert sizes[40] == sizes[120]


def test_ukf_histories_break_between_segments():
    """A NaN row in each gap between the UKF's segments, at the gap's middle, so the line
    is not drawn straight across time the filter did not see."""
    from fprlog.calibrate.histories import _ukf_trace

    ukf = ukf_result(6)
    trace = _ukf_trace(ukf)
    v = trace.values["gyro_bias_x"]
    gaps = np.flatnonzero(np.isnan(v))
    assert len(gaps) == len(ukf.segments) - 1
    for k, (a, b) in zip(gaps, zip(ukf.segments, ukf.segments[1:])):
        assert trace.time[k] == pytest.approx(0.5 * (a[1] + b[0]))
        assert trace.time[k - 1] < trace.time[k] < trace.time[k + 1]
        assert trace.time[k - 1] == pytest.approx(a[1]) and trace.time[k + 1] == pytest.approx(b[0])
        assert np.isnan(trace.sigma["gyro_bias_x"][k])
    assert np.all(np.diff(trace.time) > 0)
    assert np.count_nonzero(np.isfinite(v)) == ukf.times.size
    # contiguous segments (no gap): nothing inserted
    ukf.segments = [(10.0, 18.0), (18.0, 26.0)]
    ukf.times = np.arange(10.0, 26.0, 0.1)
    ukf.bias_history = ukf.bias_history[:ukf.times.size]
    ukf.bias_sigma_history = ukf.bias_sigma_history[:ukf.times.size]
    assert not np.isnan(_ukf_trace(ukf).values["gyro_bias_x"]).any()


def test_the_ukf_figure_draws_no_line_across_a_gap(monkeypatch):
    _, hist = many_segments(6)
    figs = _capture(monkeypatch)
    plots.bias_figure(hist.ukf, ["gyro_bias_x"])
    line = figs[0].axes[0].get_lines()[0]
    x, y = np.asarray(line.get_xdata(), float), np.asarray(line.get_ydata(), float)
    ok = np.isfinite(y)
    run = np.cumsum(~ok)                      # the run each point belongs to
    runs = [(x[ok & (run == k)][0], x[ok & (run == k)][-1]) for k in np.unique(run[ok])]
    want = ukf_result(6).segments
    assert len(runs) == len(want) == 3
    assert np.ravel(runs) == pytest.approx(np.ravel(want), abs=0.11)
