"""Write a study run: CSV, a Markdown report laid out like the study's tables, plots.

* ``study.csv``: one row per algorithm x set x noise (:data:`CSV_COLUMNS`;
  vectors as ``;``-separated values).
* ``study.md``: the checks of the issue (best I4,% at noise 0, distance to the
  Cramér-Rao bound), a summary of I4,% per algorithm and scenario, then one
  table per algorithm and test set like the study's tables 6.1-6.64 (rows I1,%,
  I2, I3, I4, I4,%, the bound's I4,%; columns 0, sigma, 2 sigma, 4 sigma), with
  the study's published I2, I3 and I4,% beside fprlog's.
* ``fig_<algorithm>.png``: like the study's figures 6.1-6.13: I4, I4,%, I2 and
  I3 against noise, one marker per test set (needs matplotlib, extra ``report``);
  a ``/`` in a row's name (``gauss-newton/prewhitened``) becomes ``_``.
"""

from __future__ import annotations

import csv
import logging
import math
from pathlib import Path
from typing import Any, Iterable

from fprlog.atomic import atomic_write_text

__all__ = ["CSV_COLUMNS", "write_csv", "read_csv", "markdown_report", "checks", "write_plots",
           "write_all"]

_logger = logging.getLogger(__name__)

CSV_COLUMNS = ("algorithm", "set", "noise", "I1", "I1_pct", "I2", "I3", "I4", "I4_pct",
               "crlb_I4_pct", "crlb_ratio", "I2_grid", "I3_per_individual", "study_I2",
               "study_I3", "study_I4_pct", "study_table", "mode_count", "realizations",
               "converged", "seconds", "wall_seconds", "objective")
_VECTORS = ("I1", "I1_pct")
_TEXT = ("algorithm", "study_table", "objective")
_INTS = ("set", "mode_count", "realizations", "converged")


def _atomic_write(path: Path, text: str) -> None:
    atomic_write_text(path, text)


def _cell(key: str, value: Any) -> str:
    if key in _VECTORS:
        return ";".join(f"{v:.6g}" for v in value)
    if isinstance(value, float):
        return "" if math.isnan(value) else f"{value:.6g}"
    return str(value)


def write_csv(rows: Iterable[dict], path: Path) -> None:
    """One line per scenario with :data:`CSV_COLUMNS` (atomic write)."""
    import io

    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_COLUMNS)
    for r in rows:
        w.writerow([_cell(k, r.get(k, "")) for k in CSV_COLUMNS])
    _atomic_write(Path(path), buf.getvalue())


def read_csv(path: Path) -> list[dict]:
    """Rows of :func:`write_csv` back as dicts (numbers parsed, NaN for empty)."""
    out = []
    with open(path, newline="", encoding="utf-8") as fh:
        for rec in csv.DictReader(fh):
            row: dict[str, Any] = {}
            for k, v in rec.items():
                if k in _TEXT:
                    row[k] = v
                elif k in _VECTORS:
                    row[k] = [float(x) for x in v.split(";")] if v else []
                elif k in _INTS:
                    row[k] = int(v)
                else:
                    row[k] = float(v) if v != "" else float("nan")
            out.append(row)
    return out


def _f(v: float, digits: int = 3) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    if abs(v) >= 1000:
        return f"{v:.0f}"
    return f"{v:.{digits}g}"


def _noise_label(nz: float) -> str:
    return "0" if nz == 0 else ("σ" if nz == 1 else f"{nz:g}σ")


def checks(rows: list[dict], bound_checks: bool = True) -> list[dict]:
    """Per (set, noise): the best algorithm by I4,%, its bound and their ratio.

    The check (``pass``: True, False, or None where none applies): at noise 0 on sets 2-5,
    I4,% < 1 % (the machinery recovers the truth from noise-free data); at noise > 0,
    I4,% <= 2 x the bound's I4,% (the algorithms' full budgets reach the bound's
    neighbourhood). ``bound_checks=False`` (``--quick``: budgets of a few iterations,
    which stop short of the bound by design) leaves the second one unchecked.
    """
    out = []
    keys = sorted({(r["set"], r["noise"]) for r in rows})
    for s, nz in keys:
        cand = [r for r in rows if r["set"] == s and r["noise"] == nz]
        best = min(cand, key=lambda r: r["I4_pct"])
        study = [r for r in cand if r.get("objective", "output-error") in ("output-error", "")]
        best_oe = min(study, key=lambda r: r["I4_pct"]) if study else None
        bound = best["crlb_I4_pct"]
        n = len(best["I1_pct"]) if best.get("I1_pct") is not None else 0
        rec = {"set": s, "noise": nz, "best": best["algorithm"], "I4_pct": best["I4_pct"],
               "crlb_I4_pct": bound, "ratio": best["I4_pct"] / bound if bound > 0 else math.nan,
               # RMS I4,% of a point drawn uniformly in the box: what no information gives
               "uniform_I4_pct": 100.0 * math.sqrt(n / 12.0), "pass": None,
               "best_output_error": best_oe["algorithm"] if best_oe else None,
               "output_error_ratio": (best_oe["I4_pct"] / bound
                                      if best_oe is not None and bound > 0 else math.nan)}
        if nz == 0 and s >= 2:
            rec["pass"] = best["I4_pct"] < 1.0
        elif nz > 0 and bound_checks:
            rec["pass"] = best["I4_pct"] <= 2.0 * bound
        out.append(rec)
    return out


def markdown_report(rows: list[dict], header: str = "", bound_checks: bool = True) -> str:
    """The Markdown report (see the module docstring); ``bound_checks`` as :func:`checks`."""
    lines = ["# fprlog bench: the source study's comparison", ""]
    if header:
        lines += [header, ""]
    lines += ["Indices as the study's sec. 3.3 (percentages of the full width 2 x range, as its "
              "tables); bound: the known-trajectory Cramér-Rao bound (`fprlog.bench.crlb`, "
              "exact for outputs y2, a lower bound for y1). Study values from its tables "
              "6.1-6.64 (`fprlog.bench.published`). Rows named `<algorithm>/prewhitened` "
              "minimise the prewhitened (generalised least squares) objective of "
              "`fprlog.bench.whitening` instead of the study's output error.", "",
              "## Checks", "",
              "A bound near the uniform-guess I4,% (the RMS I4,% of a point drawn uniformly "
              "in the box, 100 sqrt(n/12)) means the data add little to the instrument ranges; "
              "a 'pass' there says little. The last column is the best row on the study's "
              "own output-error objective and its ratio to the bound. For outputs y1 "
              "(sets 1-2) the bound is the known-trajectory one, a lower bound only: the "
              "true bound of those data is larger."
              + ("" if bound_checks else " The bound checks are not made with --quick, "
                 "whose budgets of a few iterations stop short of the bound by design."),
              "",
              "| set | noise | best algorithm | I4,% | bound I4,% | ratio | uniform-guess I4,% "
              "| check | best output error (ratio) |",
              "|---|---|---|---|---|---|---|---|---|"]
    for c in checks(rows, bound_checks):
        verdict = {None: "-", True: "pass", False: "FAIL"}[c["pass"]]
        if c["pass"] is None and c["noise"] > 0:
            verdict = "not checked (--quick)"
        what = "I4,% < 1 %" if c["noise"] == 0 else "<= 2x bound"
        lines.append(f"| {c['set']} | {_noise_label(c['noise'])} | {c['best']} | "
                     f"{_f(c['I4_pct'])} | {_f(c['crlb_I4_pct'])} | {_f(c['ratio'])} | "
                     f"{_f(c['uniform_I4_pct'])} | "
                     f"{verdict if c['pass'] is None else verdict + ' (' + what + ')'} | "
                     f"{c['best_output_error'] or '-'} ({_f(c['output_error_ratio'])}) |")
    algs = list(dict.fromkeys(r["algorithm"] for r in rows))
    cols = sorted({(r["set"], r["noise"]) for r in rows})
    by = {(r["algorithm"], r["set"], r["noise"]): r for r in rows}
    lines += ["", "## I4,% per algorithm (fprlog / study)", "",
              "| algorithm | " + " | ".join(f"set {s} {_noise_label(n)}" for s, n in cols) + " |",
              "|---|" + "---|" * len(cols)]
    for a in algs:
        cells = []
        for s, n in cols:
            r = by.get((a, s, n))
            cells.append("" if r is None else f"{_f(r['I4_pct'])} / {_f(r['study_I4_pct'])}")
        lines.append(f"| {a} | " + " | ".join(cells) + " |")
    lines += ["", "## Tables per algorithm and test set", ""]
    for a in algs:
        for s in sorted({r["set"] for r in rows if r["algorithm"] == a}):
            lines += _table(a, s, [by[k] for k in sorted(by) if k[0] == a and k[1] == s])
    return "\n".join(lines) + "\n"


def _table(alg: str, s: int, rs: list[dict]) -> list[str]:
    rs = sorted(rs, key=lambda r: r["noise"])
    tab = rs[0].get("study_table") or "none"
    out = [f"### {alg}, test set {s} (study table {tab})", "",
           "| index | " + " | ".join(_noise_label(r["noise"]) for r in rs) + " |",
           "|---|" + "---|" * len(rs)]

    def row(name, fn):
        out.append(f"| {name} | " + " | ".join(fn(r) for r in rs) + " |")

    row("I1,% (%)", lambda r: "[" + "; ".join(f"{v:.3g}" for v in r["I1_pct"]) + "]")
    row("I2 (%)", lambda r: _f(r["I2"]))
    row("I2 study (%)", lambda r: _f(r["study_I2"]))
    row("I3", lambda r: _f(r["I3"], 4))
    row("I3 study", lambda r: _f(r["study_I3"], 4))
    row("I4", lambda r: _f(r["I4"]))
    row("I4,% (%)", lambda r: _f(r["I4_pct"]))
    row("I4,% study (%)", lambda r: _f(r["study_I4_pct"]))
    row("bound I4,% (%)", lambda r: _f(r["crlb_I4_pct"]))
    row("realizations (converged)", lambda r: f"{r['realizations']} ({r['converged']})")
    return out + [""]


def write_plots(rows: list[dict], out_dir: Path) -> list[Path]:
    """One figure per algorithm like the study's figures 6.1-6.13; [] without matplotlib."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        _logger.warning("matplotlib is not installed (it is in the main install: pip install -e .): no plots")
        return []
    markers = {1: "o", 2: "x", 3: "+", 4: "s", 5: "^"}
    panels = (("I4", "a) I4 (parameter units)"),
              ("I4_pct", "b) I4,% (%); dashed: Cramér-Rao bound"),
              ("I2", "c) I2 (%)"), ("I3", "d) I3 (simulations)"))
    paths = []
    for alg in dict.fromkeys(r["algorithm"] for r in rows):
        fig, axes = plt.subplots(2, 2, figsize=(8, 6))
        for ax, (key, title) in zip(axes.flat, panels):
            for s in sorted({r["set"] for r in rows if r["algorithm"] == alg}):
                rs = sorted((r for r in rows if r["algorithm"] == alg and r["set"] == s),
                            key=lambda r: r["noise"])
                line, = ax.plot([r["noise"] for r in rs], [r[key] for r in rs],
                                marker=markers.get(s, "."), label=f"set {s}")
                if key == "I4_pct":   # the Cramér-Rao bound's I4,%, dashed, same colour
                    ax.plot([r["noise"] for r in rs], [r["crlb_I4_pct"] for r in rs], "--",
                            color=line.get_color(), linewidth=0.8)
            if key == "I4_pct":   # the bound of set 5 (gains) can be ~10x the data
                top = max(r["I4_pct"] for r in rows if r["algorithm"] == alg)
                ax.set_ylim(0, 1.3 * top if top > 0 else 1.0)
            ax.set_title(title, fontsize=9)
            ax.set_xlabel("noise (x sigma)", fontsize=8)
        axes.flat[0].legend(fontsize=7)
        fig.suptitle(f"{alg}: indices per test set", fontsize=10)
        fig.tight_layout()
        path = Path(out_dir) / f"fig_{alg.replace('/', '_')}.png"
        fig.savefig(path, dpi=90)
        plt.close(fig)
        paths.append(path)
    return paths


def write_all(rows: list[dict], out_dir: Path, header: str = "",
              plots: bool = True, bound_checks: bool = True) -> dict[str, Any]:
    """CSV, Markdown and (optionally) plots into ``out_dir``; returns the paths
    (``bound_checks`` as :func:`checks`)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    write_csv(rows, out_dir / "study.csv")
    _atomic_write(out_dir / "study.md", markdown_report(rows, header, bound_checks))
    figs = write_plots(rows, out_dir) if plots else []
    return {"csv": out_dir / "study.csv", "markdown": out_dir / "study.md", "plots": figs}
