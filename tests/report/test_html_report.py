"""HTML report: every section and inline image present, valid HTML, headless Chromium."""

from __future__ import annotations

import base64
import dataclasses
import json
import shutil
import subprocess

import html5lib
import numpy as np
import pytest

from fprlog.calibrate.histories import build_histories, histories_of
from fprlog.calibrate.result import AirTrace, BiasTrace, Histories, OutputTrace, SegmentWindow
from fprlog.report import plots
from fprlog.report.html import SECTION_IDS, render_html
from report_fixtures import fit_result, shared_dir, simulated_log

NS = "{http://www.w3.org/1999/xhtml}"


@pytest.fixture(scope="module")
def sim_report():
    path, truth = simulated_log(shared_dir())
    result, ukf = fit_result(path, ukf=True)
    hist = build_histories(result, ukf_result=ukf)
    return result, hist, render_html(result, hist)


def _parse(page: str):
    """Strict html5lib parse: raises on any HTML parse error."""
    return html5lib.HTMLParser(strict=True).parse(page)


def _images(doc) -> list[bytes]:
    out = []
    for img in doc.iter(f"{NS}img"):
        src = img.get("src")
        head, data = src.split(",", 1)
        assert head in ("data:image/png;base64", "data:image/svg+xml;base64"), head
        raw = base64.b64decode(data, validate=True)
        assert raw.startswith(b"\x89PNG\r\n\x1a\n") or b"<svg" in raw[:400]
        assert img.get("alt")
        out.append(raw)
    return out


def _section_ids(doc) -> list[str]:
    return [s.get("id") for s in doc.iter(f"{NS}section")]


def test_simulated_flight_report_has_every_section_and_image(sim_report):
    result, hist, page = sim_report
    doc = _parse(page)
    assert _section_ids(doc) == list(SECTION_IDS)
    images = _images(doc)
    channels = hist.channels()
    assert {"pos_n", "pos_e", "pos_d", "roll", "pitch", "yaw"} <= set(channels)
    # track + the references-vs-estimates comparison + one per output channel + UKF biases
    # (+ UKF gains when the UKF estimated any: it estimates what the flight identified)
    # + the air data's airspeed, wind and flow-angle figures (the simulated plane has a
    # pitot); the simulator logs no onboard EKF
    gains = any("_gain_" in n for n in hist.ukf.values)
    assert "pitot_airspeed" in channels and result["air_data"]["wind"]
    # this simulated DataFlash log has no compass: its section says so, and no figure
    assert result["magnetometer"] is None and not hist.compass
    assert "The log has no magnetometer" in page
    assert len(images) == 2 + len(channels) + 1 + gains + 3
    assert "The log holds no onboard IMU bias estimates" in page
    assert "http://" not in page.replace("http://www.w3.org", "") and "<script" not in page


def test_reconstruction_fits_the_measurements(sim_report):
    """The re-simulated model follows the measured outputs (residuals at the noise level)."""
    _, hist, _ = sim_report
    used = [w.index for w in hist.segments if w.used]
    assert sorted({o.segment for o in hist.outputs}) == used
    rms = {o.channel: o.rmse for o in hist.outputs if o.segment == used[0]}
    assert rms["pos_n"] < 5.0 and rms["pos_e"] < 5.0          # m
    assert rms["roll"] < np.radians(1.0) and rms["pitch"] < np.radians(1.0)
    for o in hist.outputs:
        span = np.ptp(o.measured)
        if o.channel in ("pos_n", "pos_e", "vel_n", "vel_e") and span > 0:
            assert o.rmse < 0.05 * span


def test_parameter_table_and_escaping(sim_report):
    result, _, page = sim_report
    doc = _parse(page)
    table = next(s for s in doc.iter(f"{NS}section") if s.get("id") == "parameters")
    rows = [r for r in table.iter(f"{NS}tr")][1:]
    names = ["".join(r.find(f"{NS}td").itertext()) for r in rows if r.find(f"{NS}td") is not None]
    assert names[:12] == [f"{k}_{a}" for k in ("gyro_bias", "accel_bias", "gyro_gain",
                                                "accel_gain") for a in "xyz"]
    # the fixture's warning holds markup characters: they must arrive as text
    assert "test fixture &lt;not from fprlog calibrate&gt; &amp; escaped" in page
    sigma = result["parameters"]["gyro_bias_x"]["sigma"]
    assert f"<td class=\"num\">{np.degrees(sigma):.2g}</td>" in page         # the 1σ column


def test_real_log_report(real_log):
    path = real_log("uob_2023-07-06_10-12-18.bin")
    result, _ = fit_result(path, max_segments=1)
    hist = build_histories(result)
    page = render_html(result, hist)
    doc = _parse(page)
    assert _section_ids(doc) == list(SECTION_IDS)
    images = _images(doc)
    # track + comparison + outputs + one per EKF3 core (XKF1/XKF2 bias histories); no UKF,
    # and a quadrotor without airspeed has no air-data figure
    assert len(hist.onboard) == 3
    # + three figures per compass (intensity, heading error, the samples on the sphere)
    assert len(hist.compass) == len(result["magnetometer"]) == 2
    # + the Allan deviation of its rest window
    assert result["imu_noise"]["axes"]
    assert len(images) == 2 + len(hist.channels()) + 3 + 3 * len(hist.compass) + 1
    assert result.get("air_data") is None and hist.air == []
    assert "This result has no air-data block" in page
    health = next(s for s in doc.iter(f"{NS}section") if s.get("id") == "health")
    assert len(list(health.iter(f"{NS}tr"))) - 1 == len(hist.summary["streams"])


@pytest.mark.skipif(shutil.which("chromium") is None, reason="chromium is not installed")
def test_headless_chromium_renders_everything(sim_report, tmp_path):
    _, _, page = sim_report
    html = tmp_path / "report.html"
    html.write_text(page, encoding="utf-8")
    base = ["chromium", "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars"]
    dom = subprocess.run(base + ["--dump-dom", html.as_uri()], capture_output=True, text=True,
                         timeout=120, check=True).stdout
    for sid in SECTION_IDS:
        assert f'id="{sid}"' in dom
    assert dom.count("<img ") == page.count("<img ")
    shot = tmp_path / "shot.png"
    subprocess.run(base + ["--window-size=1200,3000", f"--screenshot={shot}", html.as_uri()],
                   capture_output=True, timeout=120, check=True)
    from PIL import Image

    im = np.asarray(Image.open(shot).convert("L"), dtype=float)
    assert im.shape == (3000, 1200)
    assert im.std() > 10          # not a blank page


# ------------------------------------------------------------------ air data
def test_older_result_without_air_data_still_renders(sim_report):
    """A result of fprlog before air data (no ``air_data`` key, histories without air
    traces) renders with the air section saying so and none of its figures."""
    result, hist, page = sim_report
    old = {k: v for k, v in result.items() if k != "air_data"}
    bare = dataclasses.replace(hist, air=[], onboard_wind=None)
    doc = _parse(render_html(old, bare))
    assert _section_ids(doc) == list(SECTION_IDS)
    air = next(s for s in doc.iter(f"{NS}section") if s.get("id") == "air")
    assert "no air-data block" in "".join(air.itertext())
    assert list(air.iter(f"{NS}img")) == []
    assert len(_images(doc)) == len(_images(_parse(page))) - 3


def _synthetic_histories(onboard_wind: bool) -> Histories:
    t = np.linspace(10.0, 40.0, 301)
    alpha, beta = np.radians(3.0 + np.sin(t / 3)), np.radians(0.5 * np.cos(t / 5))
    reading = 1.02 * alpha + np.radians(0.4)
    outputs = [OutputTrace("alpha", "rad", 0, t, reading, reading + 1e-3, np.full(t.size, 1e-3)),
               OutputTrace("pitot_airspeed", "m/s", 0, t, np.full(t.size, 25.5),
                           np.full(t.size, 25.4), np.full(t.size, -0.1))]
    wind = BiasTrace("WIND", t, {"wind_n": np.full(t.size, 2.9), "wind_e": np.full(t.size, -4.1)})
    return Histories(track_time=t, track_ned=np.zeros((t.size, 3)),
                     segments=[SegmentWindow(0, 10.0, 40.0, "turn", True)], outputs=outputs,
                     ukf=None, onboard=[], summary={}, air=[AirTrace(0, t, np.full(t.size, 24.0),
                                                                     alpha, beta)],
                     onboard_wind=wind if onboard_wind else None)


def _png(uri: str | None) -> bytes:
    assert uri is not None and uri.startswith("data:image/png;base64,")
    raw = base64.b64decode(uri.split(",", 1)[1])
    assert raw.startswith(b"\x89PNG")
    return raw


def test_air_figures_on_synthetic_histories():
    h = _synthetic_histories(onboard_wind=True)
    wind = {"wind_n": {"value": 3.0, "sigma": 0.05}, "wind_e": {"value": -4.0, "sigma": None}}
    vanes = {"alpha": {"gain": {"value": 1.02}, "bias": {"value": float(np.radians(0.4))}}}
    with_onboard = _png(plots.wind_figure(h, wind))
    without = _png(plots.wind_figure(_synthetic_histories(onboard_wind=False), wind))
    assert with_onboard != without
    assert plots.wind_figure(h, None) is None
    drift = {**wind, "epoch_s": 25.0, "wind_n_rate": {"value": 0.01, "sigma": 0.001},
             "wind_e_rate": {"value": 0.0, "sigma": 0.001},
             "segments": [{"t_mid": 25.0, "wind_n": 3.0, "wind_e": -4.0}]}
    assert _png(plots.wind_figure(h, drift)) != with_onboard
    _png(plots.flow_angle_figure(h, vanes))
    _png(plots.airspeed_figure(h))
    bare = dataclasses.replace(h, air=[], outputs=[o for o in h.outputs if o.channel == "alpha"])
    assert plots.flow_angle_figure(bare, vanes) is None and plots.airspeed_figure(bare) is None


@pytest.fixture(scope="module")
def vane_flight():
    """A 100 s simulated plane ULog with wind, a pitot and vanes, calibrated here."""
    from fprlog.calibrate import CalibrationOptions, calibrate
    from fprlog.sim import simulate_flight
    from fprlog.sim.writers import write_log

    flight = simulate_flight("plane", seed=7, noise="mems", duration_s=100.0,
                             wind_ned=(4.0, -3.0, 0.0), vanes=True)
    path, tpath = write_log(flight, shared_dir() / "plane_vanes_7.ulg")
    cal = calibrate(str(path), CalibrationOptions(max_segments=3, ukf=False))
    return cal, json.loads(tpath.read_text())


def test_air_traces_follow_the_sensors(vane_flight):
    """The model's true airspeed and flow angles agree with the calibrated sensors: the pitot
    reading inverted through the fitted pressure scale and offset, the vane readings
    through the fitted gain and bias; the rebuild from the JSON result gives the same."""
    cal, truth = vane_flight
    hist = histories_of(cal)
    air = cal.report["air_data"]
    assert [a.segment for a in hist.air] == [w.index for w in hist.segments if w.used]
    vals = cal.problem.full_parameters(np.atleast_2d(cal.x)[0])
    g, b = vals["out.pitot_airspeed.gain"], vals["out.pitot_airspeed.bias"]
    by_seg = {a.segment: a for a in hist.air}
    for o in hist.outputs:
        a = by_seg[o.segment]
        if o.channel == "pitot_airspeed":
            v = np.sqrt((o.measured ** 2 - b) / g)
            assert np.sqrt(np.mean((np.interp(o.time, a.time, a.airspeed) - v) ** 2)) < 0.3
        elif o.channel in ("alpha", "beta"):
            cal_ch = air["flow_angles"][o.channel]
            true = (o.measured - cal_ch["bias"]["value"]) / cal_ch["gain"]["value"]
            model = np.interp(o.time, a.time, getattr(a, o.channel))
            assert np.degrees(np.sqrt(np.mean((model - true) ** 2))) < 0.5, o.channel
    rebuilt = build_histories(json.loads(json.dumps(cal.report)), prepared=cal.prepared)
    for a, r in zip(hist.air, rebuilt.air):
        assert np.sqrt(np.mean((a.airspeed - r.airspeed) ** 2)) < 0.3
        assert np.degrees(np.sqrt(np.mean((a.alpha - r.alpha) ** 2))) < 0.3
        assert np.degrees(np.sqrt(np.mean((a.beta - r.beta) ** 2))) < 0.3
    # the fitted wind is the simulated one
    assert air["wind"]["wind_n"]["value"] == pytest.approx(truth["air_data"]["wind_ned_mps"][0],
                                                           abs=0.3)


def test_air_section_with_vanes(vane_flight):
    cal, _ = vane_flight
    page = render_html(cal.report, histories_of(cal))
    doc = _parse(page)
    air = next(s for s in doc.iter(f"{NS}section") if s.get("id") == "air")
    text = " ".join(air.itertext())
    assert len(list(air.iter(f"{NS}img"))) == 3
    assert "ASPD_SCALE" in text and "sideslip vane bias" in text
    assert "corrected by the fitted gain and bias" in text
    assert "the log holds no onboard wind estimate" in text


# ------------------------------------------------------------------ issue 29 items 7, 13
def test_method_and_options_is_a_table_with_units():
    from many_segments import many_segments

    result, hist = many_segments(3)
    doc = _parse(render_html(result, hist))
    versions = next(s for s in doc.iter(f"{NS}section") if s.get("id") == "versions")
    assert list(versions.iter(f"{NS}pre")) == []               # no raw JSON dump
    rows = {}
    for tr in versions.iter(f"{NS}tr"):
        cells = ["".join(td.itertext()) for td in tr.findall(f"{NS}td")]
        if len(cells) == 4:
            rows[cells[3]] = cells[:3]
    assert rows["elapsed_s"] == ["fit time", "3.2", "s"]
    assert rows["options.max_iter"][1] == "40" and rows["success"][1] == "yes"
    assert rows["robust.reject_beyond"][1:] == ["6", "robust sigmas"]
    assert rows["outputs"][1] == "position, attitude, airspeed"
    ukf = next(s for s in doc.iter(f"{NS}section") if s.get("id") == "ukf")
    assert list(ukf.iter(f"{NS}pre")) == []
    assert "options.rate_hz" in "".join(ukf.itertext())


def test_a_render_stays_in_the_html_renderer():
    """Issue 29 item 13: following a result through render_html enters neither the
    Markdown nor the text renderer (the rows and units have their own home)."""
    import sys

    from many_segments import many_segments

    result, hist = many_segments(2)
    entered: set[str] = set()

    def watch(frame, event, arg):
        if event == "call":
            entered.add(frame.f_code.co_filename)

    sys.setprofile(watch)
    try:
        render_html(result, hist)
    finally:
        sys.setprofile(None)
    report = {f.rsplit("fprlog/report/", 1)[1] for f in entered if "fprlog/report/" in f}
    assert "html.py" in report and "rows/parameters.py" in report
    assert not {"markdown.py", "text.py"} & report, report
