"""Imports go one way: every fprlog module imports only its own layer and the layers below.

Every module's imports are read with :mod:`ast` (those inside functions and
``if TYPE_CHECKING`` blocks too; relative imports resolved) and checked against the
table below, so a back-import (a reader importing ``fprlog.prepare``, the model importing
the simulator, ...) fails here rather than creeping in. To add a module, give its name
(or its package's) a layer in :data:`LAYER_OF`; to add a dependency between layers, add
it to :data:`MAY_IMPORT`, which has to stay free of circles.

The layers, bottom to top (README, Architecture)::

    base        errors, flightlog, geodesy, atomic, timestamps, rotations, noise, threads,
                jit, plugins, thresholds, atmosphere, compass_calibration, fprlog/__init__
    io          readers (registry, tlog, dataflash, ulog, csvlog, fast/)
    prepare     timestamp cleaning re-exported, outliers, gaps, GPS -> NED, air density
    segments    segments/, faults
    optimizers  the plugin contract and the methods (they know nothing of the model)
    model       model/ (kernels, problem, fit, uncertainty, joint: several segments as one
                problem, fitted by an optimizer plugin)
    ukf         the UKF + RTS baseline
    sim         the own simulator and log writers (truth only; above base)
    simdata     sim/simdata.py: segments from the simulator (model + sim)
    estimators  rest, rest_fusion, imu_noise, onboard, wind_triangle, magnetometer/
    inspect     the log summary of ``fprlog inspect``
    calibrate   the orchestration of ``fprlog calibrate``
    report_rows the report's display units, rows and figures (report/units.py, rows/, plots.py):
                result -> what a report shows, laid out by the renderers above
    report      the renderers (text, html, markdown), json, params export
    batch       fleet runs
    bench       the study's scenarios and indices
    testing     the optimizer conformance check for plugin authors
    plan        calibration flight design (plan/; its advice table plan/advice.py is base)
    cli         the click commands, __main__
"""

from __future__ import annotations

import ast
import pathlib


PACKAGE = pathlib.Path(__file__).resolve().parents[1] / "fprlog"

#: module or package -> its layer (the longest matching name wins; ``fprlog`` itself is
#: only the package's ``__init__``)
LAYER_OF: dict[str, str] = {
    "fprlog": "base",
    "fprlog.errors": "base",
    "fprlog.flightlog": "base",
    "fprlog.geodesy": "base",
    "fprlog.atomic": "base",
    "fprlog.timestamps": "base",
    "fprlog.rotations": "base",      # Euler/DCM/quaternion functions (being merged now)
    "fprlog.noise": "base",          # IMU-noise estimators (being merged now)
    "fprlog.plugins": "base",
    "fprlog.threads": "base",        # numba/BLAS thread limits, the GIL-free kernel pool
    "fprlog.jit": "base",            # numba compilation with fprlog's on-disk cache
    "fprlog.thresholds": "base",
    "fprlog.atmosphere": "base",     # ISA, air density, EAS -> TAS
    "fprlog.compass_calibration": "base",  # ArduPilot / PX4 compass parameters, their inverse
    "fprlog.io": "io",
    "fprlog.prepare": "prepare",
    "fprlog.air_density": "prepare",   # density at the airspeed samples (log, ISA)
    "fprlog.segments": "segments",
    "fprlog.faults": "segments",
    "fprlog.model": "model",
    "fprlog.optimizers": "optimizers",
    "fprlog.ukf": "ukf",
    "fprlog.sim": "sim",
    "fprlog.sim.simdata": "simdata",
    "fprlog.rest": "estimators",
    "fprlog.rest_fusion": "estimators",
    "fprlog.imu_noise": "estimators",   # Allan deviation, random walk, temperature slope
    "fprlog.onboard": "estimators",
    "fprlog.wind_triangle": "estimators",  # the plain air-data baseline (GPS wind triangle)
    "fprlog.magnetometer": "estimators",   # the compass: reference field, fit, baselines
    "fprlog.inspect": "inspect",
    "fprlog.calibrate": "calibrate",
    "fprlog.report": "report",
    "fprlog.report.units": "report_rows",   # display units and number text
    "fprlog.report.rows": "report_rows",    # result -> display rows, a module per section
    "fprlog.report.plots": "report_rows",   # the figures
    "fprlog.batch": "batch",
    "fprlog.bench": "bench",
    "fprlog.testing": "testing",
    "fprlog.plan": "plan",           # calibration flight design (``fprlog plan``)
    "fprlog.plan.advice": "base",    # its precomputed table, read by calibrate
    "fprlog.cli": "cli",
    "fprlog.__main__": "cli",
}

#: layer -> the layers right beneath it that it may import (and, through them, what they
#: may import); a layer may always import itself
MAY_IMPORT: dict[str, set[str]] = {
    "base": set(),
    "io": {"base"},
    "prepare": {"io"},
    "segments": {"prepare"},
    "model": {"segments", "optimizers"},
    "optimizers": {"base"},
    "ukf": {"prepare"},
    "sim": {"base"},
    "simdata": {"model", "sim"},
    "estimators": {"model", "optimizers", "ukf"},
    "inspect": {"io"},
    "calibrate": {"estimators", "inspect"},
    "report_rows": {"calibrate"},
    "report": {"report_rows"},
    "batch": {"report"},
    "bench": {"report", "simdata"},
    "testing": {"bench"},
    "plan": {"calibrate", "simdata", "report_rows"},
    "cli": {"batch", "bench", "testing", "plan"},
}

#: (importing module or package, imported module or package) -> why the back-import stays.
#: Each one must still exist (a test says when it can go).
EXCEPTIONS: dict[tuple[str, str], str] = {}


def _modules() -> dict[str, pathlib.Path]:
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = ("fprlog",) + path.relative_to(PACKAGE).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


MODULES = _modules()


def _imports(name: str, path: pathlib.Path) -> set[str]:
    """The fprlog modules (or packages) ``name`` imports anywhere in its source."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[:len(package.split(".")) - (node.level - 1)]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            for alias in node.names:       # ``from pkg import submodule`` imports the submodule
                sub = f"{module}.{alias.name}"
                found.add(sub if sub in MODULES else module)
    return {m for m in found if m == "fprlog" or m.startswith("fprlog.")}


IMPORTS = {name: _imports(name, path) for name, path in MODULES.items()}


def _match(name: str, table) -> str | None:
    """The longest key of ``table`` that is ``name`` or a package containing it."""
    best = None
    for key in table:
        if (name == key or (key != "fprlog" and name.startswith(key + "."))) and \
                (best is None or len(key) > len(best)):
            best = key
    return best


def _layer(name: str) -> str | None:
    key = _match(name, LAYER_OF)
    return None if key is None else LAYER_OF[key]


def _allowed(layer: str) -> set[str]:
    seen, todo = {layer}, [layer]
    while todo:
        for below in MAY_IMPORT[todo.pop()]:
            if below not in seen:
                seen.add(below)
                todo.append(below)
    return seen


def _excepted(importer: str, imported: str) -> tuple[str, str] | None:
    for a, b in EXCEPTIONS:
        if _match(importer, {a: 0}) and _match(imported, {b: 0}):
            return a, b
    return None


def test_the_table_is_a_hierarchy():
    assert set(LAYER_OF.values()) <= set(MAY_IMPORT)
    for layer, below in MAY_IMPORT.items():
        assert below <= set(MAY_IMPORT), f"{layer} names an unknown layer"
        assert layer not in set().union(*(_allowed(b) for b in below)), \
            f"layer {layer!r} is in a circle of MAY_IMPORT"


def test_every_module_has_a_layer():
    missing = sorted(m for m in MODULES if _layer(m) is None)
    assert not missing, f"give these modules a layer in tests/test_layers.py LAYER_OF: {missing}"


def test_imports_go_down_the_layers():
    wrong = []
    for name, imported in sorted(IMPORTS.items()):
        if _layer(name) is None:
            continue                    # test_every_module_has_a_layer names it
        allowed = _allowed(_layer(name))
        for target in sorted(imported):
            if _layer(target) not in allowed and not _excepted(name, target):
                wrong.append(f"{name} ({_layer(name)}) imports {target} ({_layer(target)})")
    assert not wrong, "imports against the layers (tests/test_layers.py):\n" + "\n".join(wrong)


def test_every_exception_is_still_needed():
    used = {_excepted(name, t) for name, imported in IMPORTS.items() for t in imported
            if _layer(name) is not None and _layer(t) not in _allowed(_layer(name))}
    stale = sorted(set(EXCEPTIONS) - used)
    assert not stale, f"no longer needed, remove from EXCEPTIONS: {stale}"


def test_no_import_circles_but_the_exceptions():
    graph = {name: {t for t in imported if t in MODULES and t != name
                    and not _excepted(name, t)}
             for name, imported in IMPORTS.items()}
    done: set[str] = set()
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        stack.append(node)
        for nxt in sorted(graph[node]):
            if nxt in stack:
                return stack[stack.index(nxt):] + [nxt]
            if nxt not in done and (circle := visit(nxt)):
                return circle
        stack.pop()
        done.add(node)
        return None

    circle = None
    for start in sorted(graph):
        if start not in done and (circle := visit(start)):
            break
    assert circle is None, "import circle: " + " -> ".join(circle or [])


def test_the_layer_fixes_of_issue_20_hold():
    """The three back-imports this test was written against stay gone."""
    assert not any(t.startswith("fprlog.prepare") for m, ts in IMPORTS.items()
                   if m.startswith("fprlog.io") for t in ts)
    assert not any(t.startswith("fprlog.sim") for m, ts in IMPORTS.items()
                   if m.startswith("fprlog.model") for t in ts)
    assert "fprlog.sim.profiles" not in IMPORTS["fprlog.sim.trajectory"]


#: what the report layer may use from the layers below it: the result types, no pipeline
REPORT_MAY_USE = ("fprlog.calibrate.result", "fprlog.calibrate.summary")


def test_the_report_renders_a_result():
    """Issue 20: ``report/`` imports the result types and the base layer only, never the
    readers, the preparation, the model, the UKF or the pipeline (it renders, not recomputes)."""
    wrong = []
    for name, imported in sorted(IMPORTS.items()):
        if _layer(name) not in ("report", "report_rows"):
            continue
        for target in sorted(imported):
            if _layer(target) in ("report", "report_rows", "base") or target in REPORT_MAY_USE:
                continue
            wrong.append(f"{name} imports {target}")
    assert not wrong, "the report recomputes:\n" + "\n".join(wrong)


#: the report's renderers: each lays out rows (``report/rows``) and figures, none borrows
#: from another (issue 29)
RENDERERS = ("fprlog.report.html", "fprlog.report.markdown", "fprlog.report.text")


def test_the_renderers_only_lay_out():
    wrong = [f"{r} imports {t}" for r in RENDERERS for t in sorted(IMPORTS[r])
             if t in RENDERERS and t != r]
    assert not wrong, "a renderer borrows from another:\n" + "\n".join(wrong)
