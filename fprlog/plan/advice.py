"""What ``calibrate`` says to fly for a parameter it could not identify: the plan's block.

A precomputed table (``advice_table.json`` beside this module, written by
``python benchmarks/bench_plan.py --write-advice``, which designs the plan of each vehicle
class with :func:`fprlog.plan.design.design_plan`) gives, per vehicle class and IMU
parameter, the plan's block it depends on most (:func:`fprlog.plan.design.advice_entries`)
and the 1-sigma the whole plan is predicted to give. Reading it costs a file read once per
process: ``calibrate`` does not get slower. This module imports nothing from fprlog, so the pipeline may use it.
"""

from __future__ import annotations

import json
from functools import lru_cache
from pathlib import Path
from typing import Any, Mapping, MutableMapping

__all__ = ["ADVICE_FILE", "load_table", "advice", "add_plan_advice", "write_table"]

#: the table's file
ADVICE_FILE = Path(__file__).with_name("advice_table.json")


@lru_cache(maxsize=4)
def load_table(path: str = str(ADVICE_FILE)) -> dict[str, Any]:
    """The table: ``{"vehicles": {class: {parameter: {block, text, sigma, shown, plan_s}}},
    ...}`` (empty when the file is missing or unreadable)."""
    try:
        return json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}


def advice(vehicle: str | None, name: str, table: Mapping[str, Any] | None = None) -> str:
    """The 'fly' text for ``name`` on a ``vehicle`` class (``fixed_wing``, ``multirotor``),
    e.g. ``one loiter turn left, then one right, ... (block loiter_pair of the 328 s flight
    of `fprlog plan --vehicle fixed_wing`, which predicts 1-sigma 0.13 %)``; '' when the
    table has none (the parameter is out of the plan's reach, or another class)."""
    t = load_table() if table is None else table
    e = ((t.get("vehicles") or {}).get(vehicle or "") or {}).get(name)
    if not e:
        return ""
    return (f"{e['text']} (block {e['block']} of the {e['plan_s']:.0f} s flight of `fprlog "
            f"plan --vehicle {vehicle}`, which predicts 1-sigma {e['shown']})")


def add_plan_advice(parameters: MutableMapping[str, Any], vehicle: str | None) -> None:
    """Put :func:`advice` as ``fly`` into each not-identifiable parameter entry that has
    one (the report's "to identify it, fly: ..." prefers it to the generic hint)."""
    for n, p in parameters.items():
        if isinstance(p, MutableMapping) and not p.get("identifiable", True):
            text = advice(vehicle, n)
            if text:
                p["fly"] = text


def write_table(vehicles: Mapping[str, Mapping[str, Any]], provenance: Mapping[str, Any],
                path: str | Path = ADVICE_FILE) -> None:
    """Write the table (``vehicles`` as :func:`load_table` documents, ``provenance``: date,
    commit, command)."""
    Path(path).write_text(json.dumps({"provenance": dict(provenance),
                                      "vehicles": vehicles}, indent=1, sort_keys=True) + "\n",
                          encoding="utf-8")
    load_table.cache_clear()
