"""The air-data result: the airspeed sensor's pressure scale and offset, the wind, the vanes.

Flight path reconstruction gives the true airspeed ``V_T = |v - w|`` along the flight
from the reconstructed velocity ``v`` and attitude and the wind ``w``; with the airspeed
sensor's reading in the fit (:mod:`fprlog.model.channels` ``pitot_airspeed``) the
sensor's calibration follows (Jategaonkar 2015, *Flight Vehicle System Identification*,
sec. 10.2; Klein & Morelli 2006, sec. 10.2).

The pitot model is linear in pressure. An autopilot logs the indicated airspeed
``IAS = sqrt(ratio_logged * dp)`` from the measured differential pressure ``dp``
(ArduPilot ``ARSPD_RATIO``; PX4 ``IAS = sqrt(2 dp / rho0)`` before its scale
``ASPD_SCALE_1``). With the true ratio ``EAS^2 = ratio_true * (dp - offset)``, so

    IAS^2 = pressure_scale * EAS^2 + ratio_logged * offset,
    pressure_scale = ratio_logged / ratio_true,

and in true-airspeed units (``EAS2TAS^2 = rho0 / rho``, :mod:`fprlog.air_density`) the
fitted channel is ``(IAS EAS2TAS)^2 = gain V_T^2 + bias`` with ``gain = pressure_scale``
(measured = gain * true + bias, as for the IMU). The corrected parameters are then
``ARSPD_RATIO = ratio_logged / pressure_scale`` (ArduPilot) and
``ASPD_SCALE_1 = 1 / sqrt(pressure_scale)`` (PX4: CAS = scale x IAS, the logged
indicated airspeed being the one before the scale).

Every estimate carries the identifiability decision of
:func:`fprlog.calibrate.identify.identify` with its reason; the airspeed's
pressure scale carries a second 1-sigma ``sigma_with_density`` that adds the assumed
error of the air density (:data:`fprlog.air_density.DENSITY_SIGMA_REL`), which scales it
one to one.
"""

from __future__ import annotations

import math
from typing import Any, Mapping, Sequence

import numpy as np

from fprlog.calibrate.identify import nuisance_entry
from fprlog.model.segment import VANE_CHANNELS, airspeed_channel

__all__ = ["air_data_block", "air_data_warnings", "ratio_parameter", "baseline_block",
           "AIR_DATA_PARAMS", "PX4_SCALE_NAMES"]

#: ArduPilot's and PX4's airspeed-calibration parameters, as the export names them
AIR_DATA_PARAMS = {"ardupilot": "ARSPD_RATIO", "px4": "ASPD_SCALE_1"}
#: PX4's airspeed-scale parameter, newest name first (``ASPD_SCALE`` before PX4 1.13)
PX4_SCALE_NAMES = ("ASPD_SCALE_1", "ASPD_SCALE")


def _entry(name: str, values: Mapping[str, float], assessment, unit: str,
           free: Sequence[str]) -> dict[str, Any]:
    """{value, sigma, unit, identifiable, held[, reason]} of one parameter; ``held``: not
    among the ``free`` ones (the identifiability rule held it at its nominal value)."""
    sig = assessment.sigma.get(name)
    ok = bool(assessment.identifiable.get(name, sig is not None)) and sig is not None
    out: dict[str, Any] = {"value": float(values[name]), "sigma": None, "unit": unit,
                           "identifiable": ok, "held": name not in free}
    if ok:
        out["sigma"] = float(sig["sigma"])
    else:
        out["reason"] = assessment.reasons.get(name, "not determined by this flight")
    return out


def _median_in(stream, column: str, windows: Sequence[tuple[float, float]]) -> float | None:
    """Median of a stream's column over the windows (s), or None."""
    if stream is None or column not in stream or len(stream) == 0:
        return None
    t = stream.time
    m = np.zeros(t.size, bool)
    for a, b in windows:
        m |= (t >= a) & (t <= b)
    x = np.asarray(stream[column], dtype=np.float64)[m]
    x = x[np.isfinite(x)]
    return float(np.median(x)) if x.size else None


def ratio_parameter(autopilot: str, params: Mapping[str, float], gain: dict[str, Any],
                 density_rel: float, onboard: dict[str, Any] | None) -> dict[str, Any] | None:
    """The autopilot parameter that carries the pressure scale ``gain`` (an ``air_data``
    entry: value, sigma, identifiable[, reason]), old and new.

    ArduPilot (``autopilot`` anything but ``"px4"``): ``ARSPD_RATIO = logged / gain``, None
    when the log has no ``ARSPD_RATIO``. PX4: ``ASPD_SCALE_1`` (or the older ``ASPD_SCALE``)
    ``= 1 / sqrt(gain)``. ``sigma`` by first-order propagation; ``sigma_with_density`` adds
    the density's relative error ``density_rel`` to the gain's in quadrature. ``onboard``:
    the autopilot's own estimate, passed through.
    """
    g, sg = gain["value"], gain["sigma"]
    if autopilot == "px4":
        name = next((n for n in PX4_SCALE_NAMES if n in params), "ASPD_SCALE_1")
        new = 1.0 / math.sqrt(g)
        dnew = 0.5 * new / g            # d(g^-1/2)/dg
        out = {"parameter": name, "logged": params.get(name), "estimate": new}
    else:
        name = "ARSPD_RATIO"
        old = params.get(name)
        if old is None:
            return None
        new = float(old) / g
        dnew = new / g
        out = {"parameter": name, "logged": float(old), "estimate": new}
    out["sigma"] = None if sg is None else dnew * sg
    out["sigma_with_density"] = None if sg is None else dnew * math.hypot(sg, density_rel * g)
    out["identifiable"] = bool(gain["identifiable"])
    if not gain["identifiable"]:
        out["estimate"] = None
        out["reason"] = gain.get("reason")
    out["onboard"] = onboard
    return out


def _airspeed(log, prep, problem, values, assessment, fit_block, windows
              ) -> dict[str, Any] | None:
    ch = airspeed_channel(prep)
    if ch is None or f"out.{ch}.gain" not in values:
        return None
    block: dict[str, Any] = {"source": log.airspeed.source if log.airspeed is not None else None,
                             "kind": prep.airspeed_kind or "true", "channel": ch,
                             "rmse_mps": (fit_block.get(ch) or {}).get("rmse")}
    if ch != "pitot_airspeed":
        block["note"] = ("a true airspeed (not a pitot's indicated one): fitted with gain 1 "
                         "and offset 0, the wind its only parameter")
        return block
    dens = prep.airspeed_density
    free = list(problem.param_names)
    gain = _entry("out.pitot_airspeed.gain", values, assessment, "1", free)
    bias = _entry("out.pitot_airspeed.bias", values, assessment, "m^2/s^2", free)
    f2 = float(np.mean(dens.eas2tas ** 2))
    block["density"] = {"source": dens.source, "sigma_rel": dens.sigma_rel,
                        "mean_kgpm3": float(np.mean(dens.density_kgpm3)),
                        "eas2tas_mean": float(np.mean(dens.eas2tas))}
    gain["sigma_with_density"] = (None if gain["sigma"] is None else
                                  math.hypot(gain["sigma"], dens.sigma_rel * gain["value"]))
    block["pressure_scale"] = gain
    speed = {"value": math.sqrt(max(gain["value"], 0.0)), "unit": "1",
             "identifiable": gain["identifiable"],
             "sigma": None if gain["sigma"] is None else
             gain["sigma"] / (2.0 * math.sqrt(max(gain["value"], 1e-12)))}
    block["airspeed_scale"] = speed
    block["offset_ias2"] = {**bias, "value": bias["value"] / f2,
                            "sigma": None if bias["sigma"] is None else bias["sigma"] / f2}
    autopilot = "px4" if log.format == "ulog" else "ardupilot"
    ratio_logged = log.params.get("ARSPD_RATIO") if autopilot == "ardupilot" else None
    if ratio_logged:
        off = block["offset_ias2"]
        block["offset_pa"] = {**off, "unit": "Pa", "value": off["value"] / float(ratio_logged),
                              "sigma": None if off["sigma"] is None else
                              off["sigma"] / float(ratio_logged)}
    onboard = None
    est = log.extra.get("onboard_airspeed_scale")
    if est is not None:
        col = "ratio" if "ratio" in est else "tas_scale" if "tas_scale" in est else None
        v = _median_in(est, col, windows) if col else None
        if v is not None:
            onboard = {"value": v, "what": col, "source": est.source,
                       "note": est.notes.get("what", "")}
    block["ratio"] = ratio_parameter(autopilot, log.params, gain, dens.sigma_rel, onboard)
    block["baseline"] = baseline_block(prep, windows, autopilot, log.params)
    return block


def baseline_block(prep, windows: Sequence[tuple[float, float]] | None, autopilot: str,
                   params: Mapping[str, float]) -> dict[str, Any] | None:
    """The plain baseline beside the estimate: :func:`fprlog.wind_triangle.wind_triangle`
    over ``windows`` (pressure scale, wind, their sigmas) and the ratio parameter it gives
    (:func:`ratio_parameter`); None where it cannot run."""
    from fprlog.calibrate.identify import REL_SIGMA_MAX
    from fprlog.model.parameters import nuisance_spec
    from fprlog.wind_triangle import wind_triangle

    tri = wind_triangle(prep, windows)
    if tri is None:
        return None
    half = nuisance_spec("out_gain", "out.pitot_airspeed.gain", 1.0).scale
    ok = tri.pressure_scale_sigma <= REL_SIGMA_MAX * half
    gain = {"value": tri.pressure_scale, "sigma": tri.pressure_scale_sigma if ok else None,
            "identifiable": ok}
    if not ok:
        gain["reason"] = (f"1-sigma is {tri.pressure_scale_sigma / half:.2g} x its range "
                          f"(limit {REL_SIGMA_MAX:g})")
    rel = prep.airspeed_density.sigma_rel if prep.airspeed_density else 0.0
    return {**tri.as_json(),
            "pressure_scale_sigma_with_density": math.hypot(tri.pressure_scale_sigma,
                                                            rel * tri.pressure_scale),
            "ratio": ratio_parameter(autopilot, params, gain, rel, None)}


def _wind(log, values, assessment, problem, windows) -> dict[str, Any] | None:
    if "wind_n" not in values or "wind_n" not in assessment.sigma:
        return None
    drift = "wind_n_rate" in assessment.sigma and "wind_e_rate" in assessment.sigma
    out: dict[str, Any] = {"mode": "linear drift over the flight, constant within each segment"
                           if drift else "constant over the flight"}
    for n in ("wind_n", "wind_e"):
        out[n] = nuisance_entry(n, float(values[n]), float(assessment.sigma[n]["sigma"]),
                                problem, "m/s")
    if drift:
        epoch = float(problem.problems[0].wind_epoch)
        out["epoch_s"] = epoch
        for n in ("wind_n_rate", "wind_e_rate"):
            out[n] = nuisance_entry(n, float(values[n]), float(assessment.sigma[n]["sigma"]),
                                    problem, "m/s^2")
        out["segments"] = [
            {"t_mid": 0.5 * (a + b),
             "wind_n": values["wind_n"] + values["wind_n_rate"] * (0.5 * (a + b) - epoch),
             "wind_e": values["wind_e"] + values["wind_e_rate"] * (0.5 * (a + b) - epoch)}
            for a, b in windows]
    wn, we = out["wind_n"]["value"], out["wind_e"]["value"]
    out["speed_mps"] = math.hypot(wn, we)
    out["from_deg"] = math.degrees(math.atan2(-we, -wn)) % 360.0
    s = log.extra.get("onboard_wind")
    onboard = None
    if s is not None:
        n, e = _median_in(s, "wind_n", windows), _median_in(s, "wind_e", windows)
        if n is not None and e is not None:
            onboard = {"wind_n": n, "wind_e": e, "source": s.source}
    out["onboard"] = onboard
    return out


def _vanes(problem, values, assessment) -> dict[str, Any] | None:
    out = {}
    free = list(problem.param_names)
    for ch in VANE_CHANNELS:
        if f"out.{ch}.gain" in values and f"out.{ch}.gain" in assessment.identifiable:
            out[ch] = {"gain": _entry(f"out.{ch}.gain", values, assessment, "1", free),
                       "bias": _entry(f"out.{ch}.bias", values, assessment, "rad", free)}
    return out or None


def air_data_block(*, log, prepared, problem, x, assessment, fit_block: Mapping[str, Any],
                   windows: Sequence[tuple[float, float]]) -> dict[str, Any] | None:
    """The report's ``air_data``: ``airspeed``, ``wind`` and ``flow_angles`` (each null when
    the flight has none); None without airspeed and vanes in the fit.

    ``airspeed``: source, kind (indicated / true), channel, rmse_mps, ``density``
    (source, sigma_rel, mean_kgpm3, eas2tas_mean), ``pressure_scale`` (the fitted gain,
    1: IAS^2 per EAS^2, with ``sigma_with_density``), ``airspeed_scale`` (its square root,
    IAS/EAS at zero offset), ``offset_ias2`` (m^2/s^2 of indicated airspeed squared),
    ``offset_pa`` (ArduPilot: Pa at the logged ratio) and ``ratio`` (the autopilot
    parameter: parameter, logged, estimate, sigma, sigma_with_density, onboard: the
    autopilot's own in-flight estimate over the used segments) and ``baseline`` (the plain
    GPS wind triangle over the same segments, :func:`baseline_block`). ``wind``: wind_n, wind_e
    (m/s, toward), speed_mps, from_deg, onboard. ``flow_angles``: per vane its gain (1) and
    bias (rad), measured = gain * true + bias. With a drifting wind (flights spanning 10
    minutes or more, :data:`fprlog.calibrate.problem.WIND_DRIFT_SPAN_S`) ``wind`` also has
    ``epoch_s`` (the time wind_n|e refer to), ``wind_n_rate``, ``wind_e_rate`` (m/s^2) and
    ``segments`` (t_mid, wind_n, wind_e of each used segment).
    """
    values = problem.full_parameters(x)
    block = {"airspeed": _airspeed(log, prepared, problem, values, assessment, fit_block,
                                   windows),
             "wind": _wind(log, values, assessment, problem, windows),
             "flow_angles": _vanes(problem, values, assessment)}
    return block if any(v is not None for v in block.values()) else None


def air_data_warnings(air: Mapping[str, Any] | None) -> list[str]:
    """One line per air-data calibration the flight could not give, with the reason."""
    if not air:
        return []
    out = []
    asp = air.get("airspeed") or {}
    for key, what in (("pressure_scale", "pressure scale"), ("offset_ias2", "zero offset")):
        e = asp.get(key)
        if e is not None and not e["identifiable"]:
            how = "held" if e.get("held") else "estimated"
            out.append(f"airspeed sensor {what} not identifiable from this flight, {how} at "
                       f"{e['value']:g}: {e.get('reason', '')}")
    for ch, vane in (air.get("flow_angles") or {}).items():
        for key, e in vane.items():
            if not e["identifiable"]:
                out.append(f"{ch} vane {key} not identifiable from this flight, estimated "
                           f"at {e['value']:g}: {e.get('reason', '')}")
    return out
