"""The compass in the reports: terminal lines, the section's table rows and figures, and
its lines of the autopilot parameter file.

Renders a result's ``magnetometer`` list (:mod:`fprlog.calibrate.compass`); computes
nothing but unit changes. Field in mGauss, angles in deg, soft iron as its error in %
(``A - I``) where the table shows it.
"""

from __future__ import annotations

from typing import Any, Mapping, Sequence

__all__ = ["render_compass", "compass_rows", "compass_tables", "compass_export",
           "NO_COMPASS"]

#: the one line for a result whose log has no compass
NO_COMPASS = "compass: none in the log, not calibrated (the rest of the calibration is not affected)"
_BASELINE_NAMES = {"sphere": "sphere fit (no attitude)",
                   "ellipsoid": "ellipsoid fit (ArduPilot-style, no attitude)",
                   "logged_attitude": "linear fit, logged attitude (MagFit WMM)",
                   "onboard": "calibration in effect"}


def _pm(e: Mapping[str, Any] | None, digits: int = 4, factor: float = 1.0) -> str:
    if not e or e.get("value") is None:
        return "–"
    v = float(e["value"]) * factor
    if e.get("held", not e.get("identifiable")):
        return f"held at {v:.{digits}g}"
    if not e.get("identifiable"):
        return f"{v:.{digits}g} (not determined)"
    s = e.get("sigma")
    return f"{v:.{digits}g}" + ("" if s is None else f" ± {float(s) * factor:.2g}")


def _vec(params: Mapping[str, Any], prefix: str, factor: float = 1.0, digits: int = 4) -> str:
    return ", ".join(_pm(params.get(f"{prefix}_{a}"), digits, factor) for a in "xyz")


def render_compass(result: Mapping[str, Any]) -> list[str]:
    """The terminal lines: per compass its hard iron, soft-iron diagonal, motor
    interference, the field residual and heading error before -> after, the reference
    field; none for a result written before compasses were calibrated, one line
    (:data:`NO_COMPASS`) when the log had none."""
    if "magnetometer" not in result:
        return []
    mags = result.get("magnetometer")
    if not mags:
        return ["", NO_COMPASS]
    out = [""]
    ref = (mags[0].get("reference_field") or {})
    out.append(f"compass (reference {ref.get('model')} {ref.get('date')}: "
               f"{float(ref.get('total_mgauss', 0)):.0f} mGauss, declination "
               f"{float(ref.get('declination_deg', 0)):+.1f} deg, inclination "
               f"{float(ref.get('inclination_deg', 0)):+.1f} deg):")
    for m in mags:
        p = m.get("parameters") or {}
        b, a = m.get("before") or {}, m.get("after") or {}
        out.append(f"  compass {m.get('instance')} ({m.get('source')}): hard iron "
                   f"{_vec(p, 'hard_iron', digits=4)} mGauss; soft iron diagonal "
                   + ", ".join(_pm(p.get(f"soft_iron_{a}{a}"), 4) for a in "xyz"))
        load = (m.get("load") or {}).get("kind")
        if load:
            unit = "mGauss at full throttle" if load == "throttle" else "mGauss/A"
            out.append(f"    motor ({load}): {_vec(p, 'motor', digits=3)} {unit}")
        out.append(f"    field residual {float(b.get('field_rms_mgauss') or 0):.3g} -> "
                   f"{float(a.get('field_rms_mgauss') or 0):.3g} mGauss RMS; heading error "
                   f"RMS {float(b.get('heading_error_rms_deg') or 0):.2g} -> "
                   f"{float(a.get('heading_error_rms_deg') or 0):.2g} deg, worst "
                   f"{float(b.get('heading_error_max_deg') or 0):.2g} -> "
                   f"{float(a.get('heading_error_max_deg') or 0):.2g} deg (against the "
                   "reconstructed heading, noise included)")
        base = m.get("baselines") or {}
        shown = [f"{k} {float(v['field_rms_mgauss']):.3g}" for k, v in base.items()
                 if k in ("sphere", "ellipsoid", "logged_attitude")
                 and v.get("field_rms_mgauss") is not None]
        if shown:
            out.append("    baselines, field residual mGauss RMS: " + ", ".join(shown))
    return out


def compass_rows(result: Mapping[str, Any]) -> list[dict[str, Any]]:
    """Per compass: its parameter rows (name, unit, estimate, note) and its score rows
    (method, field residual, worst heading error, intensity mean and spread) for the
    HTML and Markdown tables."""
    out = []
    for m in result.get("magnetometer") or []:
        p = m.get("parameters") or {}
        rows = []
        for n, e in p.items():
            unit = e.get("unit", "")
            note = e.get("reason") or e.get("note") or ""
            if e.get("fly"):
                note += f" To identify it, fly: {e['fly']}."
            rows.append({"name": n, "unit": unit, "estimate": _pm(e, 5), "note": note.strip()})
        scores = [_score("fprlog (reconstructed attitude)", m.get("after") or {})]
        for k, v in (m.get("baselines") or {}).items():
            scores.append(_score(_BASELINE_NAMES.get(k, k), v))
        ap = m.get("ardupilot") or {}
        logged = m.get("logged") or {}
        params = [{"name": k, "new": f"{float(v):.5g}",
                   "logged": f"{float(logged[k]):.5g}" if k in logged else "–"}
                  for k, v in ap.items()]
        ref = m.get("reference_field") or {}
        att = m.get("attitude") or {}
        samples = m.get("samples") or {}
        info = [f"reference field {ref.get('model')} at {float(ref.get('lat_deg', 0)):.5f}, "
                f"{float(ref.get('lon_deg', 0)):.5f} on {ref.get('date')} "
                f"({ref.get('date_source')}): north {float(ref.get('north_mgauss', 0)):.1f}, "
                f"east {float(ref.get('east_mgauss', 0)):.1f}, down "
                f"{float(ref.get('down_mgauss', 0)):.1f} mGauss; total "
                f"{float(ref.get('total_mgauss', 0)):.1f} mGauss, declination "
                f"{float(ref.get('declination_deg', 0)):.2f} deg, inclination "
                f"{float(ref.get('inclination_deg', 0)):.2f} deg (estimated from the flight: "
                f"{float(ref.get('estimated_inclination_deg', 0)):.2f} deg)",
                *[str(n) for n in ref.get("notes") or []],
                f"attitude: {att.get('source')}; its error at a segment's start "
                + ", ".join(f"{float(v):.2f}" for v in att.get("error_deg") or [])
                + " deg (tilt north, tilt east, heading; found in the data), random walk "
                + f"{float(att.get('walk_deg_per_30s') or 0):.2g} deg per 30 s",
                f"samples: {samples.get('fitted')} fitted of {samples.get('total')} "
                f"({samples.get('spikes', 0)} spikes and {samples.get('saturated', 0)} saturated kept "
                f"out, {samples.get('dropouts', 0)} dropouts; the reader dropped "
                + (", ".join(f"{v} {k.replace('_', ' ')}" for k, v in
                             (samples.get("reader") or {}).items()) or "none")
                + "); white noise "
                f"{float(m.get('noise_mgauss') or 0):.2f} mGauss per axis",
                f"motor load: {(m.get('load') or {}).get('source')}"]
        out.append({"title": f"compass {m.get('instance')} ({m.get('source')})",
                    "params": rows, "scores": scores, "autopilot": params, "info": info})
    return out


def _score(method: str, s: Mapping[str, Any]) -> dict[str, str]:
    def f(key: str, fmt: str) -> str:
        v = s.get(key)
        return "–" if v is None else format(float(v), fmt)

    return {"method": method, "field_rms": f("field_rms_mgauss", ".3g"),
            "heading_max": f("heading_error_max_deg", ".3g"),
            "heading_rms": f("heading_error_rms_deg", ".3g"),
            "magnitude": f"{f('magnitude_mean_mgauss', '.1f')} ± {f('magnitude_std_mgauss', '.2g')}"}


def compass_tables(result: Mapping[str, Any]) -> dict[str, Any]:
    """The section's context without figures: whether the result has the block (``present``),
    whether the log had no compass (``none``), and :func:`compass_rows`."""
    present = "magnetometer" in result
    return {"present": present, "none": present and not result.get("magnetometer"),
            "compasses": compass_rows(result)}


def compass_export(magnetometer: Sequence[Mapping[str, Any]] | None, autopilot: str
                   ) -> tuple[dict[str, float], list[str]]:
    """The compass parameters to write (ArduPilot ``COMPASS_OFS*/DIA*/ODI*/MOT*``,
    ``COMPASS_SCALE*``, ``COMPASS_MOTCT``; PX4 ``CAL_MAG{n}_*``, ``CAL_MAG_COMP_TYP``) and
    the header lines with the logged values beside the new ones. A compass whose parameters
    were held is written all the same (held ones at their nominal values), with a line
    saying which, and one naming those the flight did not determine but whose estimates are
    written."""
    values: dict[str, float] = {}
    lines: list[str] = []
    key = "px4" if autopilot.lower() == "px4" else "ardupilot"
    for m in magnetometer or []:
        new = m.get(key) or {}
        if not new:
            continue
        logged = m.get("logged") or {}
        a = m.get("after") or {}
        b = m.get("before") or {}
        lines.append(f"compass {m.get('instance')} ({m.get('source')}): field residual "
                     f"{float(b.get('field_rms_mgauss') or 0):.3g} -> "
                     f"{float(a.get('field_rms_mgauss') or 0):.3g} mGauss RMS, worst heading "
                     f"error {float(b.get('heading_error_max_deg') or 0):.2g} -> "
                     f"{float(a.get('heading_error_max_deg') or 0):.2g} deg")
        if key == "ardupilot":
            lines.append("  ArduPilot: corrected = M (raw + OFS) + MOT * load; M = DIA/ODI, "
                         "COMPASS_SCALE 1 (M carries the scale)")
        else:
            lines.append("  PX4: corrected = S ((raw + COMP * load) - OFF), gauss; rotation "
                         "CAL_MAG{n}_ROT taken as identity")
        params = m.get("parameters") or {}
        held = [n for n, p in params.items() if p.get("held", not p.get("identifiable"))]
        if held:
            lines.append("  not identifiable, written at nominal: " + ", ".join(held))
        loose = [n for n, p in params.items() if not p.get("identifiable") and n not in held]
        if loose:
            lines.append("  not determined by the flight, written at the estimate: "
                         + ", ".join(loose))
        for n, v in new.items():
            old = logged.get(n)
            lines.append(f"  {n}: logged {'not in the log' if old is None else f'{float(old):.6g}'}"
                         f" -> {float(v):.6g}")
            values[n] = float(v)
    return values, lines
