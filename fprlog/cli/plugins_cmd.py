"""``fprlog plugins``: list the optimizer plugins and those that failed to load."""

from __future__ import annotations

import json
import logging

import click

from fprlog.optimizers import DEFAULT_METHOD, describe, load_errors

__all__ = ["plugins"]

_FLAGS = (("needs_jacobian", "jacobian"), ("multi_objective", "multi-objective"),
          ("batch_evaluation", "batch"), ("stochastic", "stochastic"))


def _caps_text(caps: dict[str, bool]) -> str:
    return ",".join(label for key, label in _FLAGS if caps.get(key)) or "-"


@click.command("plugins")
@click.option("--json", "as_json", is_flag=True,
              help="Print a JSON list, one object per optimizer (failures go to stderr).")
def plugins(as_json: bool) -> None:
    """List the optimizer plugins: name, summary, capabilities, distribution, version.

    Plugins that failed to load are listed with the reason; they never stop the
    others from loading.
    """
    registry_log = logging.getLogger("fprlog.optimizers.registry")
    previous = registry_log.level
    registry_log.setLevel(logging.ERROR)  # the failures are printed below, not logged twice
    try:
        infos = [info.as_dict() for info in describe()]
        errors = load_errors()
    finally:
        registry_log.setLevel(previous)
    if as_json:
        for info in infos:
            info["default"] = info["name"] == DEFAULT_METHOD
        click.echo(json.dumps(infos, indent=2))
        for err in errors:
            click.echo(f"fprlog: warning: {err}", err=True)
        return
    rows = [(i["name"] + (" *" if i["name"] == DEFAULT_METHOD else ""),
             _caps_text(i["capabilities"]), f"{i['distribution']} {i['version']}", i["summary"])
            for i in infos]
    header = ("name", "capabilities", "distribution", "summary")
    widths = [max(len(r[k]) for r in rows + [header]) for k in range(3)]
    for row in [header] + rows:
        click.echo("  ".join(c.ljust(w) for c, w in zip(row[:3], widths)) + "  " + row[3])
    click.echo(f"{len(infos)} optimizer(s); * = default method of `fprlog calibrate`")
    if errors:
        click.echo(f"\n{len(errors)} plugin(s) failed to load:")
        for err in errors:
            click.echo(f"  {err}")
