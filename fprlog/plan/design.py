"""The design of a calibration flight: library blocks chosen greedily by the predicted bound.

1. *Library flight*: every block of the vehicle class (:data:`fprlog.plan.library.BLOCKS`)
   flown once in JSBSim (:func:`fly_steps`), the calibrate problem built on it with each
   block cut into windows of at most the pipeline's segment length, and its information per
   block (:func:`fprlog.plan.predict.segment_information`, summed over the block's windows).
   The full prediction on that flight (:func:`fprlog.plan.predict.predict`) gives each
   parameter's *inflation* ``c_i = sigma_i / sigma_white_i``: how much the Gauss-Markov
   errors and the IMU noise widen the white-noise sigma.
2. *Greedy choice*: with ``n_b`` copies of block ``b`` the predicted sigma is
   ``c_i sqrt([(P + sum_b n_b I_b)^-1]_ii)`` (``P`` the prior of each parameter uniform over
   its range, sigma = range / sqrt(3), the consider prior of a held parameter). Each step
   adds the block that most lowers ``sum_i log max(sigma_i / (margin t_i), 1)`` per second of
   flight (``t_i`` the identifiability threshold), until every reachable parameter is below
   ``margin t_i`` or the flight is ``max_s`` long. A parameter is *unreachable* when
   ``max_s`` of flight would leave it above ``t_i``; it is left out of the sum and
   reported. Reachable is judged on the mix of every block in equal shares of ``max_s``.
3. *Check*: the chosen plan is flown (:func:`fly_steps`) and predicted with the segments
   ``calibrate`` would choose; while a reachable parameter is still above ``check_margin``
   of its threshold and time is left, the block with the most information on it is added and the check repeated.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from fprlog.calibrate.options import CalibrationOptions
from fprlog.model.parameters import IMU_PARAMS
from fprlog.plan.library import (AIRCRAFT_OF, BLOCKS, LEAD_IN_S, VEHICLES, schedule_from_steps,
                                 steps_duration)
from fprlog.plan.predict import Prediction, predict

__all__ = ["Plan", "LibraryInformation", "fly_steps", "library_information", "design_plan",
           "advice_entries", "logged", "LOG_FORMATS",
           "plan_steps", "block_spans", "MAX_FLIGHT_S"]

#: the longest plan (s): the issue's six minutes
MAX_FLIGHT_S = 360.0


@dataclass
class LibraryInformation:
    """Each block's information on the common parameters and the parameters' inflation."""

    vehicle: str
    information: dict[str, np.ndarray]
    duration_s: dict[str, float]
    common: list[str]
    inflation: dict[str, float]
    threshold: dict[str, float]
    prior: np.ndarray


@dataclass
class Plan:
    """A designed calibration flight.

    Attributes
    ----------
    vehicle : str
    home : (float, float, float)
        lat deg, lon deg, height m (WGS-84).
    blocks : list of str
        Library blocks in flying order.
    prediction : Prediction
        Of the plan flown in JSBSim (noise as ``fprlog simulate``'s default).
    unreachable : list of str
        Parameters no block combination of at most ``max_s`` brings below their threshold.
    duration_s : float
        The flight's length, lead-in included (s).
    best_block : dict of str -> str
        For each IMU parameter, the plan's block without which its predicted sigma would
        widen most (:func:`_key_blocks`).
    """

    vehicle: str
    home: tuple[float, float, float]
    blocks: list[str]
    prediction: Prediction
    unreachable: list[str] = field(default_factory=list)
    duration_s: float = 0.0
    best_block: dict[str, str] = field(default_factory=dict)

    @property
    def steps(self) -> list[tuple]:
        """The mission-level steps of :attr:`blocks`."""
        return plan_steps(self.blocks)


def plan_steps(blocks: Sequence[str]) -> list[tuple]:
    """The steps of ``blocks`` one after the other."""
    return [s for b in blocks for s in BLOCKS[b].steps]


def block_spans(blocks: Sequence[str], vehicle: str, t0: float = 0.0
                ) -> list[tuple[str, float, float]]:
    """(block, start, end) of each block on the flight's clock (s; ``t0`` = the log's start)."""
    out, t = [], LEAD_IN_S
    for b in blocks:
        d = steps_duration(BLOCKS[b].steps, vehicle) - LEAD_IN_S
        out.append((b, t0 + t, t0 + t + d))
        t += d
    return out


def fly_steps(steps: Sequence[tuple], vehicle: str, home: tuple[float, float, float], *,
              seed: int = 0, turbulence: str = "light", **kwargs):
    """The JSBSim flight of ``steps`` (:func:`fprlog.sim.jsbsim_engine.simulate_jsbsim_flight`
    with the schedule of :func:`fprlog.plan.library.schedule_from_steps`)."""
    from fprlog.sim.jsbsim_engine import simulate_jsbsim_flight

    schedule = schedule_from_steps(steps, vehicle)
    return simulate_jsbsim_flight(AIRCRAFT_OF[vehicle], seed=seed,
                                  duration_s=schedule[-1].t_end, turbulence=turbulence,
                                  home=tuple(home), schedule=schedule, **kwargs)


#: the log formats a plan can be predicted for (``fprlog simulate``'s writers)
LOG_FORMATS = ("bin", "tlog", "ulg")


def logged(flight, fmt: str = "bin"):
    """``flight``'s log as ``calibrate`` would read it after ``fprlog simulate`` wrote it in
    ``fmt`` (``bin`` DataFlash, ``tlog`` MAVLink telemetry, ``ulg`` ULog): what each format
    keeps matters (a tlog's GPS_RAW_INT has no vertical velocity, and a multirotor's
    accelerometer z then stays held on a flight whose .bin log identifies it)."""
    import tempfile
    from pathlib import Path

    from fprlog.io import read_log
    from fprlog.sim.writers import write_log

    if fmt not in LOG_FORMATS:
        raise ValueError(f"unknown log format {fmt!r}; choose {', '.join(LOG_FORMATS)}")
    with tempfile.TemporaryDirectory(prefix="fprlog_plan_") as tmp:
        path, _ = write_log(flight, Path(tmp) / f"plan.{fmt}", fmt)
        return read_log(str(path))


def _windows(t0: float, t1: float, length: float) -> list[tuple[float, float]]:
    n = max(1, int(math.ceil((t1 - t0) / length - 1e-9)))
    edges = np.linspace(t0, t1, n + 1)
    return [(float(a), float(b)) for a, b in zip(edges[:-1], edges[1:])]


def library_information(vehicle: str, home: tuple[float, float, float], *, seed: int = 0,
                        turbulence: str = "light", replays: int | None = None,
                        log_format: str = "bin") -> LibraryInformation:
    """Step 1 of the module docstring: every block of ``vehicle`` flown once, logged in
    ``log_format`` (:func:`logged`)."""
    names = [b for b, blk in BLOCKS.items() if blk.vehicle == vehicle]
    log = logged(fly_steps(plan_steps(names), vehicle, home, seed=seed, turbulence=turbulence),
                 log_format)
    t_log0 = float(log.imu[0].time[0])
    length = CalibrationOptions().segment_length
    spans = block_spans(names, vehicle, t_log0)
    windows, owner = [], []
    for b, a, e in spans:
        for w in _windows(a, e, length):
            windows.append(w)
            owner.append(b)
    pred = predict(log, windows=windows, replays=replays)
    nc = len(pred.common)
    info = {b: np.zeros((nc, nc)) for b in names}
    for b, I in zip(owner, pred.information):
        info[b] += I
    inflation = {n: pred.sigma[n] / pred.white_sigma[n] if pred.white_sigma.get(n) else 1.0
                 for n in pred.common if n in pred.sigma}
    prior = np.array([3.0 / pred.scale[n] ** 2 for n in pred.common])
    return LibraryInformation(vehicle, info, {b: e - a for b, a, e in spans}, pred.common,
                              inflation, pred.threshold, prior)


def _predicted(lib: LibraryInformation, counts: dict[str, int]) -> dict[str, float]:
    total = np.diag(lib.prior).astype(float)
    for b, n in counts.items():
        total = total + n * lib.information[b]
    d = np.sqrt(np.clip(np.diag(total), 1e-300, None))
    cov = np.linalg.pinv(total / np.outer(d, d), hermitian=True) / np.outer(d, d)
    return {n: lib.inflation.get(n, 1.0) * float(np.sqrt(max(cov[i, i], 0.0)))
            for i, n in enumerate(lib.common) if n in lib.threshold}


def _excess(sig: dict[str, float], lib: LibraryInformation, names: Sequence[str],
            margin: float) -> float:
    return float(sum(max(math.log(sig[n] / (margin * lib.threshold[n])), 0.0) for n in names))


def _best_block(lib: LibraryInformation, name: str) -> str:
    i = lib.common.index(name)
    return max(lib.information, key=lambda b: lib.information[b][i, i] / lib.duration_s[b])


def _key_blocks(lib: LibraryInformation, counts: dict[str, int]) -> dict[str, str]:
    """For each parameter, the block of the plan ``counts`` whose removal would widen its
    predicted sigma most (the manoeuvre that identifies it; a gain and its bias share it),
    or the block with the most information per second when the plan has none."""
    base = _predicted(lib, counts)
    used = [b for b, c in counts.items() if c]
    out = {}
    for n in lib.threshold:
        if not used:
            out[n] = _best_block(lib, n)
            continue
        out[n] = max(used, key=lambda b: _predicted(lib, dict(counts, **{b: 0}))[n] / base[n])
    return out


def _greedy(lib: LibraryInformation, max_s: float, margin: float
            ) -> tuple[dict[str, int], list[str]]:
    budget = max_s - LEAD_IN_S
    # every block in equal shares of the whole budget: what no mix can beat by much
    share = budget / sum(lib.duration_s.values())
    mix = _predicted(lib, {b: share for b in lib.information})
    unreachable = [n for n in lib.threshold if mix[n] > lib.threshold[n]]
    target = [n for n in lib.threshold if n not in unreachable]
    counts = {b: 0 for b in lib.information}
    used = 0.0
    while True:
        now = _excess(_predicted(lib, counts), lib, target, margin)
        if now <= 0.0:
            break
        best, gain = None, 0.0
        for b in counts:
            if used + lib.duration_s[b] > budget:
                continue
            trial = dict(counts, **{b: counts[b] + 1})
            g = (now - _excess(_predicted(lib, trial), lib, target, margin)) / lib.duration_s[b]
            if g > gain:
                best, gain = b, g
        if best is None:
            break
        counts[best] += 1
        used += lib.duration_s[best]
    return counts, unreachable


def _order(counts: dict[str, int]) -> list[str]:
    """The chosen blocks interleaved (one of each in turn), so that repeats spread out."""
    out, left = [], dict(counts)
    while any(left.values()):
        for b in list(left):
            if left[b] > 0:
                out.append(b)
                left[b] -= 1
    return out


def design_plan(vehicle: str, home: tuple[float, float, float], *, max_s: float = MAX_FLIGHT_S,
                seed: int = 0, turbulence: str = "light", margin: float = 0.8,
                check_rounds: int = 3, replays: int | None = None,
                log_format: str = "bin", check_margin: float = 0.75) -> Plan:
    """The shortest plan (module docstring) of at most ``max_s`` s for ``vehicle`` from
    ``home`` (lat deg, lon deg, height m).

    ``margin`` (< 1) is the share of the threshold the greedy step aims for, so that the
    check (a flown prediction with the pipeline's own segments) passes; the check asks for
    ``check_margin`` x the threshold, since the achieved sigma of one flight scatters about
    the predicted one by up to 20-50 % (wind, turbulence, how the autopilot flies); ``seed`` and
    ``turbulence`` are the predicted flights' (:func:`fly_steps`), ``log_format`` the log
    they are predicted from (:func:`logged`).

    Raises
    ------
    ValueError
        An unknown vehicle class or a ``max_s`` too short for any block.
    """
    if vehicle not in VEHICLES:
        raise ValueError(f"unknown vehicle class {vehicle!r}; choose {', '.join(VEHICLES)}")
    lib = library_information(vehicle, home, seed=seed, turbulence=turbulence, replays=replays,
                              log_format=log_format)
    if min(lib.duration_s.values()) + LEAD_IN_S > max_s:
        raise ValueError(f"--max-s {max_s:g} s is shorter than the shortest block "
                         f"({min(lib.duration_s.values()) + LEAD_IN_S:.0f} s with the lead-in)")
    counts, unreachable = _greedy(lib, max_s, margin)
    if not any(counts.values()):
        counts[max(lib.duration_s, key=lambda b: -lib.duration_s[b])] = 1
    for _ in range(check_rounds + 1):
        blocks = _order(counts)
        flight = fly_steps(plan_steps(blocks), vehicle, home, seed=seed, turbulence=turbulence)
        pred = predict(logged(flight, log_format), replays=replays)
        over = [n for n in pred.threshold if n not in unreachable
                and pred.sigma[n] > check_margin * pred.threshold[n]]
        length = steps_duration(plan_steps(blocks), vehicle)
        if not over:
            break
        worst = max(over, key=lambda n: pred.sigma[n] / pred.threshold[n])
        b = _key_blocks(lib, counts)[worst]
        if length + lib.duration_s[b] > max_s:
            break
        counts[b] += 1
    return Plan(vehicle, tuple(home), blocks, pred,
                [n for n in IMU_PARAMS if n in unreachable or not pred.identifiable(n)],
                length, _key_blocks(lib, counts))


def advice_entries(plan: Plan) -> dict[str, dict]:
    """The advice table's entries of ``plan`` (:mod:`fprlog.plan.advice`): for each IMU
    parameter the plan identifies, its best block, that block's text, and the plan's
    predicted 1-sigma (SI and for people)."""
    from fprlog.report.units import human_unit

    out = {}
    for n, b in plan.best_block.items():
        if n in plan.unreachable:
            continue
        s = plan.prediction.sigma[n]
        unit, f, _ = human_unit(n)
        out[n] = {"block": b, "text": BLOCKS[b].text, "sigma": s, "shown": f"{s * f:.2g} {unit}",
                  "plan_s": round(plan.duration_s, 1)}
    return out
