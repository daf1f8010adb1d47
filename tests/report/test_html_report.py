"""HTML report: every section and inline image present, valid HTML, headless Chromium."""

from __future__ import annotations

import base64
import shutil
import subprocess

import html5lib
import numpy as np
import pytest

from fprlog.calibrate.histories import build_histories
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
    assert {"pos_n", "pos_e", "pos_d", "roll", "pitch", "yaw", "airspeed"} <= set(channels)
    # track + the references-vs-estimates comparison + one per output channel + UKF biases
    # (+ UKF gains when the UKF estimated any: it estimates what the flight identified);
    # the simulator logs no onboard EKF
    gains = any("_gain_" in n for n in hist.ukf.values)
    assert len(images) == 2 + len(channels) + 1 + gains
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
    # track + comparison + outputs + one per EKF3 core (XKF1/XKF2 bias histories); no UKF
    assert len(hist.onboard) == 3
    assert len(images) == 2 + len(hist.channels()) + 3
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
