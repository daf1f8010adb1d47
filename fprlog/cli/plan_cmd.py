"""``fprlog plan``: design a calibration flight and write it as a mission.

Exit codes: 0 written; 2 bad options (home, vehicle, suffix), an unwritable output, or JSBSim
missing (the plan is predicted with it).
"""

from __future__ import annotations

import json
from pathlib import Path

import click

from fprlog.cli._options import check_outputs
from fprlog.cli.sections import SectionedCommand

__all__ = ["plan", "render_plan"]

SECTIONS = (
    ("Flight", ["vehicle", "home", "max_s"]),
    ("Prediction", ["log_format", "seed", "turbulence"]),
    ("Output", ["out", "json_file"]),
)


def _home(ctx, param, value: str):
    try:
        lat, lon, alt = (float(v) for v in value.split(","))
    except ValueError:
        raise click.BadParameter(f"expected LAT,LON,ALT (deg, deg, m), got {value!r}") from None
    if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0 and abs(alt) < 1e4):
        raise click.BadParameter(f"LAT in -90..90, LON in -180..180, ALT in m; got {value!r}")
    return lat, lon, alt


def render_plan(p, out: Path, log_format: str = "bin") -> str:
    """The terminal text of a designed plan ``p`` (:class:`fprlog.plan.design.Plan`)."""
    from fprlog.calibrate.identify import REL_SIGMA_MAX
    from fprlog.model.parameters import GPS_LEVER_PARAMS
    from fprlog.plan.library import BLOCKS
    from fprlog.report.units import human_unit

    pred = p.prediction
    lines = [f"calibration plan for a {p.vehicle.replace('_', ' ')}: "
             f"{p.duration_s:.0f} s of flight ({p.duration_s / 60:.1f} min), "
             f"{len(p.blocks)} manoeuvre blocks", ""]
    for k, b in enumerate(p.blocks, 1):
        lines.append(f"  {k:2d}. {b:<14} {BLOCKS[b].text}")
    lines += ["", f"{'parameter':<15}{'unit':<7}{'predicted 1-sigma':>18}"
              f"{'threshold':>11}  identifiable"]
    for n, th in pred.threshold.items():
        unit, f, _ = human_unit(n)
        ok = "yes" if pred.identifiable(n) else "no"
        lines.append(f"{n:<15}{unit:<7}{pred.sigma[n] * f:>18.3g}{th * f:>11.3g}  {ok}")
    if "out.pitot_airspeed.gain" in pred.sigma:
        lines.append(f"{'pitot scale':<15}{'%':<7}"
                     f"{pred.sigma['out.pitot_airspeed.gain'] * 100:>18.3g}")
    for n in GPS_LEVER_PARAMS:
        if n in pred.sigma:
            th = REL_SIGMA_MAX * pred.scale[n]
            ok = "yes" if pred.sigma[n] <= th else "no (held at the configured value)"
            lines.append(f"{n:<15}{'cm':<7}{pred.sigma[n] * 100:>18.3g}{th * 100:>11.3g}  {ok}")
    n_ok = sum(pred.identifiable(n) for n in pred.threshold)
    if p.unreachable:
        lines += ["", "not identifiable with this library in the time allowed: "
                  + ", ".join(p.unreachable)]
    lines += ["", f"{n_ok} of {len(pred.threshold)} predicted identifiable (1-sigma at most "
                  f"0.1 x the instrument range),",
              f"predicted for a JSBSim flight of the plan logged as .{log_format}, MEMS IMU "
              f"noise",
              f"mission written to {out}"]
    return "\n".join(lines)


@click.command("plan", cls=SectionedCommand, sections=SECTIONS)
@click.option("--vehicle", type=click.Choice(["fixed_wing", "multirotor"]), required=True,
              help="Vehicle class (predicted with JSBSim's c172p or F450).")
@click.option("--home", callback=_home, required=True, metavar="LAT,LON,ALT",
              help="Take-off point: deg, deg, m above the WGS-84 ellipsoid.")
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path), required=True,
              help="Mission file: .waypoints (QGC WPL 110, ArduPilot) or .plan "
                   "(QGroundControl JSON).")
@click.option("--max-s", "max_s", type=float, default=360.0, show_default=True,
              help="Longest flight to plan, s.")
@click.option("--seed", type=int, default=0, show_default=True,
              help="Seed of the simulated flights the prediction is made on.")
@click.option("--turbulence", type=click.Choice(["none", "light", "moderate"]),
              default="light", show_default=True, help="Turbulence of those flights.")
@click.option("--log-format", "log_format", type=click.Choice(["bin", "tlog", "ulg"]),
              default="bin", show_default=True,
              help="The log the calibration will read: bin (the autopilot's DataFlash log), "
                   "tlog (telemetry: no GPS vertical velocity, weaker on vertical "
                   "accelerometer terms), ulg.")
@click.option("--json", "json_file", type=click.Path(dir_okay=False, path_type=Path),
              default=None, help="Also write the plan and its prediction as JSON (SI units).")
def plan(vehicle: str, home, out: Path, max_s: float, seed: int, turbulence: str,
         log_format: str, json_file: Path | None) -> None:
    """Design the shortest calibration flight from the simulator's manoeuvre library by the
    predicted 1-sigma of the 12 IMU parameters, and write it as a mission."""
    from fprlog.atomic import atomic_write_text
    from fprlog.plan.mission import SUFFIXES, items_from_steps, write_mission

    if out.suffix.lower() not in SUFFIXES:
        raise click.BadParameter(f"{out}: must end in .waypoints or .plan", param_hint="--out")
    if not max_s > 0:
        raise click.BadParameter("must be > 0 s", param_hint="--max-s")
    check_outputs(("--out", out), ("--json", json_file))
    from fprlog.plan.design import design_plan
    from fprlog.sim.jsbsim_engine import JsbsimUnavailable

    try:
        p = design_plan(vehicle, home, max_s=max_s, seed=seed, turbulence=turbulence,
                        log_format=log_format)
    except JsbsimUnavailable as exc:
        click.echo(f"fprlog: error: {exc}", err=True)
        raise click.exceptions.Exit(2) from None
    except ValueError as exc:
        raise click.UsageError(str(exc)) from None
    atomic_write_text(out, write_mission(out, items_from_steps(p.steps, vehicle, home), vehicle))
    if json_file is not None:
        doc = {"schema": "fprlog.plan/1", "vehicle": vehicle, "home": list(home),
               "log_format": log_format, "turbulence": turbulence, "seed": seed,
               "blocks": p.blocks, "duration_s": p.duration_s, "unreachable": p.unreachable,
               "predicted": {n: {"sigma": p.prediction.sigma[n],
                                 "threshold": p.prediction.threshold.get(n),
                                 "identifiable": p.prediction.identifiable(n)}
                             for n in p.prediction.sigma}}
        atomic_write_text(json_file, json.dumps(doc, indent=1) + "\n")
    click.echo(render_plan(p, out, log_format))
