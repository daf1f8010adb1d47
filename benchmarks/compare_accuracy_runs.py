"""Two runs of ``bench_accuracy.py --json`` side by side, flight by flight: are the estimates the same?

Run: ``python benchmarks/compare_accuracy_runs.py BEFORE.json AFTER.json``

For every flight both runs calibrated, the largest change of an estimate in units of the
after run's sigma (the absolute change where it has none), the largest relative change of an
IMU estimate's sigma, and whether the sets of parameters flagged not identifiable are the
same. The IMU estimates count, and the air-data ones where both runs have them (``fprlog.air``: the airspeed sensor's pressure scale, the wind, the vanes'
gains and biases). A refactoring that keeps behaviour gives zeros.

Then the 95th percentile of |error| per parameter class, before and after, for fprlog and the
baseline over the flights both runs scored: over the parameters each reports identifiable and
over all parameters, one not identifiable counted at |nominal - truth| (``bench_accuracy.score``,
the one scoring implementation).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_accuracy import CLASSES, _fmt, score  # noqa: E402


def air_estimates(run: dict) -> dict[str, tuple[float, float | None]]:
    """name -> (value, sigma) of a bench_accuracy fprlog row's air-data estimates (none in the
    runs from before issue 22)."""
    air = run.get("air") or {}
    out = {}
    ps = air.get("pressure_scale") or {}
    if ps.get("value") is not None:
        out["pressure_scale"] = (ps["value"], ps.get("sigma"))
    w = air.get("wind") or {}
    for a in ("n", "e"):
        if w.get(a) is not None:
            out[f"wind_{a}"] = (w[a], w.get(f"sigma_{a}"))
    for ch, v in (air.get("vanes") or {}).items():
        for k in ("gain", "bias"):
            out[f"{ch}_{k}"] = (v[k], v.get(f"{k}_sigma"))
    return out


def changes(before: dict, after: dict) -> list[tuple[str, float | None, bool | None, str]]:
    """(flight, max |change| / sigma, same flagged set, note) per flight of ``after``."""
    rows_b = {r["flight"]: r for r in before["rows"]}
    out = []
    for r in after["rows"]:
        a, b = r.get("fprlog") or {}, (rows_b.get(r["flight"]) or {}).get("fprlog") or {}
        if "estimates" not in a or "estimates" not in b:
            out.append((r["flight"], None, None,
                        f"before: {b.get('status', 'absent')[:60]}; after: {a.get('status', '-')[:60]}"))
            continue
        worst = 0.0
        for n, v in a["estimates"].items():
            if n not in b["estimates"]:
                continue
            s = a["sigmas"].get(n)
            d = abs(v - b["estimates"][n])
            worst = max(worst, d / s if s else d)
        air_b = air_estimates(b)
        for n, (v, s) in air_estimates(a).items():
            if n in air_b:
                d = abs(v - air_b[n][0])
                worst = max(worst, d / s if s else d)
        out.append((r["flight"], worst, set(a["flagged"]) == set(b["flagged"]), ""))
    return out


def percentiles(before: dict, after: dict) -> tuple[int, list[str]]:
    """(flights, Markdown rows): per estimator and class, p95 (identified) and p95 all, before
    and after, over the flights whose fprlog result both runs scored."""
    def scored(run):
        return {r["flight"] for r in run["rows"] if "errors" in (r.get("fprlog") or {})}

    both = scored(before) & scored(after)
    rows_b = [r for r in before["rows"] if r["flight"] in both]
    rows_a = [r for r in after["rows"] if r["flight"] in both]
    out = ["| estimator | class | p95 before | p95 after | p95 all before | p95 all after |",
           "|---|---|---|---|---|---|"]
    for est in ("fprlog", "baseline"):
        sb, sa = score(rows_b, est), score(rows_a, est)
        if not (sb["flights"] and sa["flights"]):
            continue
        for c in CLASSES:
            out.append(f"| {est} | {c} | {_fmt(c, sb[c]['p95'])} | {_fmt(c, sa[c]['p95'])} | "
                       f"{_fmt(c, sb[c]['p95_all'])} | {_fmt(c, sa[c]['p95_all'])} |")
    return len(both), out


def sigma_changes(before: dict, after: dict) -> dict[str, float]:
    """flight -> the largest relative change of an IMU estimate's sigma,
    ``abs(sigma_after / sigma_before - 1)``, over the parameters both runs give a sigma."""
    rows_b = {r["flight"]: r for r in before["rows"]}
    out = {}
    for r in after["rows"]:
        a = (r.get("fprlog") or {}).get("sigmas") or {}
        b = ((rows_b.get(r["flight"]) or {}).get("fprlog") or {}).get("sigmas") or {}
        ratios = [abs(a[n] / b[n] - 1.0) for n in a if a.get(n) and b.get(n)]
        if ratios:
            out[r["flight"]] = max(ratios)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("before")
    ap.add_argument("after")
    args = ap.parse_args(argv)
    with open(args.before) as f:
        before = json.load(f)
    with open(args.after) as f:
        after = json.load(f)
    rows = changes(before, after)
    dsig = sigma_changes(before, after)
    print("| flight | max abs(change) / sigma | max relative change of a sigma | same flagged "
          "| note |")
    print("|---|---|---|---|---|")
    for name, worst, same, note in sorted(rows, key=lambda t: -(t[1] or 0.0)):
        ds = dsig.get(name)
        print(f"| {name} | {'-' if worst is None else f'{worst:.3g}'} | "
              f"{'-' if ds is None else f'{ds:.3g}'} | {'-' if same is None else same} | {note} |")
    both = [t for t in rows if t[1] is not None]
    same = [t for t in both if t[1] == 0.0 and t[2]]
    print(f"\n{len(same)} of {len(both)} flights calibrated by both runs give identical estimates "
          "and flagged sets.")
    n, table = percentiles(before, after)
    print(f"\n95th percentile of |error| over the {n} flights whose fprlog result both runs "
          "scored; p95 all counts a parameter not identifiable at |nominal - truth|:\n")
    print("\n".join(table))
    return 0


if __name__ == "__main__":
    sys.exit(main())
