"""Simulated annealing with the Metropolis rule (Kirkpatrick et al. 1983; study sec. 4.9).

From the current state theta_i a trial state theta_j is drawn by a uniform random
walk of at most ``radius`` times each parameter's bound width (reflected at the
bounds); it is accepted when its energy is not higher, otherwise with
probability ``exp(-(E_j - E_i) / T)`` (eq. 4.70, Metropolis et al. 1953, k_B = 1).
After ``steps_per_temperature`` trials the temperature is multiplied by
``cooling`` (and the radius by ``radius_decay``). Optionally (``move =
"coordinate"``) one parameter moves per trial with per-parameter steps adapted
as Corana et al. (1987).

Energy: the study's single objective for non-genetic methods, the mean squared
error of all residuals concatenated (sec. 4.2), or optionally their RMSE, the
cost ``0.5 ||r||^2`` or the log of the MSE. Its scale sets the meaning of ``t0``.

Stopping rule (the study's ``maxit``): ``max_cycles`` cooling cycles, so a run
costs ``1 + max_cycles * steps_per_temperature`` simulations (401 with the
defaults, the study's I3 for SA); optionally earlier, after ``stall_cycles``
cycles in a row that lower the best energy by less than ``ftol`` (relative);
both count as success. ``max_nfev`` or a callback returning True stop it early
with ``success = False``. The result is the best state visited.
"""

from __future__ import annotations

from typing import Any, Callable

import numpy as np

from fprlog.optimizers._common import (RunRecorder, check_x0, cost_of, merge_options,
                                       resolve_bounds, variable_scale)
from fprlog.optimizers.base import Capabilities, HistoryEntry, OptimizeResult, Problem

__all__ = ["SimulatedAnnealing", "reflect", "energy_of", "metropolis", "corana_update"]

ENERGIES = ("mse", "rmse", "cost", "log_mse")


def reflect(x: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Fold ``x`` back into ``[lo, hi]`` by mirror reflection at the bounds.

    Unlike clipping this does not pile trial points on the bounds (the study's
    SA estimates sat on the instrument limits, tables 6.11-6.15). Infinite
    bounds leave their side free.
    """
    width = hi - lo
    finite = np.isfinite(width) & (width > 0)
    w = np.where(finite, width, 1.0)
    y = np.mod(x - lo, 2.0 * w)
    y = np.where(y > w, 2.0 * w - y, y)
    out = np.where(finite, lo + y, x)
    return np.where(np.isfinite(lo) & ~finite & (width == 0), lo, out)


def energy_of(r: np.ndarray, kind: str) -> float:
    """Energy of a residual vector.

    ``mse`` mean(r^2); ``rmse`` its root; ``cost`` 0.5 r.r; ``log_mse`` the
    natural log of the MSE, so that the temperature measures cost *ratios*
    (accepting a trial that doubles the MSE with probability ``2**(-1/T)``)
    whatever the residuals' scale.
    """
    r = np.asarray(r, float)
    ss = float(r @ r)
    if not np.isfinite(ss):
        return np.inf
    if kind == "cost":
        return 0.5 * ss
    mse = ss / max(r.size, 1)
    if kind == "log_mse":
        return float(np.log(mse)) if mse > 0 else -np.inf
    return mse if kind == "mse" else float(np.sqrt(mse))


class SimulatedAnnealing:
    """Metropolis simulated annealing with the study's settings.

    Follows sec. 4.9 and fig. 4.27 of the source study (``psimann``, sec. 5.4)
    and S. Kirkpatrick, C. D. Gelatt & M. P. Vecchi, "Optimization by simulated
    annealing", Science 220, 1983.

    Options:

    t0 : float
        Initial temperature (10).
    cooling : float
        Temperature factor per cycle (0.92).
    steps_per_temperature : int
        Trials per temperature (10).
    radius : float
        Random-walk half-width as a fraction of each parameter's bound width
        (0.1); unbounded parameters use ``max(1, |x0|)`` as width.
    radius_decay : float
        Radius factor per cycle (1: constant, the study).
    max_cycles : int
        Cooling cycles (40, giving the study's 401 simulations).
    energy : {"mse", "rmse", "cost", "log_mse"}
        See :func:`energy_of` ("mse", the study's objective).
    move : {"box", "coordinate"}
        ``box`` (the study): all parameters at once, uniform within
        ``+-radius * width``. ``coordinate``: one parameter per trial, in turn,
        each with its own half-width adapted by :func:`corana_update` (Corana et
        al., ACM TOMS 13(3), 1987) once it has had ``adapt_trials`` trials; this
        follows ill-conditioned valleys that fixed box moves cannot.
    adapt_trials : int
        Trials per parameter between step adaptations (10; ``coordinate`` only).
    stall_cycles : int or None
        Stop after this many cycles without relative improvement ``ftol`` of the
        best energy (None: never).
    ftol : float
        Relative improvement counted as progress (1e-9).
    max_nfev : int or None
        Simulation budget.
    """

    name = "annealing"
    summary = "Simulated annealing (Metropolis), T0=10, cooling 0.92, 10 steps/T (study 4.9)"
    capabilities = Capabilities(stochastic=True)
    defaults: dict[str, Any] = {"t0": 10.0, "cooling": 0.92, "steps_per_temperature": 10,
                                "radius": 0.1, "radius_decay": 1.0, "max_cycles": 40,
                                "energy": "mse", "move": "box", "adapt_trials": 10,
                                "stall_cycles": None,
                                "ftol": 1e-9, "max_nfev": None}

    def default_options(self) -> dict[str, Any]:
        return dict(self.defaults)

    @staticmethod
    def _check(o: dict[str, Any]) -> None:
        if o["energy"] not in ENERGIES:
            raise ValueError(f"annealing: energy must be one of {ENERGIES}")
        if o["move"] not in ("box", "coordinate"):
            raise ValueError("annealing: move must be 'box' or 'coordinate'")
        if not (o["t0"] > 0 and 0 < o["cooling"] <= 1 and o["radius"] > 0
                and 0 < o["radius_decay"] <= 1):
            raise ValueError("annealing: need t0 > 0, 0 < cooling <= 1, radius > 0, "
                             "0 < radius_decay <= 1")
        if (int(o["steps_per_temperature"]) < 1 or int(o["max_cycles"]) < 0
                or int(o["adapt_trials"]) < 1):
            raise ValueError("annealing: steps_per_temperature >= 1, max_cycles >= 0 and "
                             "adapt_trials >= 1")

    def minimize(self, problem: Problem, x0, *, bounds=None, rng: np.random.Generator,
                 options: dict[str, Any] | None = None,
                 callback: Callable[[HistoryEntry], Any] | None = None) -> OptimizeResult:
        """Anneal from ``x0`` within ``bounds`` (default the problem's)."""
        o = merge_options(self.name, self.defaults, options)
        self._check(o)
        lo, hi = resolve_bounds(problem, bounds)
        x = check_x0(x0, lo, hi)
        width = variable_scale("bounds", lo, hi, x)
        half_width = o["radius"] * width
        rec = RunRecorder(problem, callback, o["max_nfev"])
        r = problem.residuals(x)
        energy = energy_of(r, o["energy"])
        rec.offer(x, cost_of(r))
        best_energy, temperature = energy, float(o["t0"])
        accepted = stall = cycles = 0
        message, success = f"completed {o['max_cycles']} cooling cycles", True
        coordinate = o["move"] == "coordinate"
        tried, taken = np.zeros(x.size), np.zeros(x.size)
        for cycles in range(1, int(o["max_cycles"]) + 1):
            if cycles > 1:
                temperature *= o["cooling"]
                half_width = half_width * o["radius_decay"]
            before = best_energy
            for step in range(int(o["steps_per_temperature"])):
                if rec.budget_exhausted():
                    break
                if coordinate:
                    k = (cycles * int(o["steps_per_temperature"]) + step) % x.size
                    move = np.zeros(x.size)
                    move[k] = half_width[k] * rng.uniform(-1.0, 1.0)
                    tried[k] += 1
                else:
                    move = half_width * rng.uniform(-1.0, 1.0, x.size)
                y = reflect(x + move, lo, hi)
                ry = problem.residuals(y)
                e_y = energy_of(ry, o["energy"])
                rec.offer(y, cost_of(ry))
                best_energy = min(best_energy, e_y)
                if metropolis(e_y - energy, temperature, rng) or not np.isfinite(energy):
                    x, energy = y, e_y
                    accepted += 1
                    taken += move != 0
            if coordinate and tried.min() >= o["adapt_trials"]:
                half_width = np.minimum(corana_update(half_width, tried, taken), width)
                tried[:], taken[:] = 0.0, 0.0
            if rec.iteration(rec.best_x, rec.best_cost):
                message, success = "stopped by callback", False
                break
            if rec.budget_exhausted():
                message, success = f"simulation budget max_nfev={o['max_nfev']} reached", False
                break
            stall = stall + 1 if before - best_energy <= o["ftol"] * abs(before) else 0
            if o["stall_cycles"] is not None and stall >= int(o["stall_cycles"]):
                message = f"best energy unchanged for {stall} cooling cycles"
                break
        trials = max(rec.nfev - 1, 1)
        return rec.result(rec.best_x, rec.best_cost, success, message, nit=cycles,
                          extra={"final_temperature": temperature,
                                 "acceptance_rate": accepted / trials,
                                 "best_energy": best_energy, "energy": o["energy"],
                                 "final_half_width": half_width})


def metropolis(delta: float, temperature: float, rng: np.random.Generator) -> bool:
    """Metropolis acceptance (eq. 4.70): always if ``delta <= 0``, else w.p. exp(-delta/T)."""
    if delta <= 0:
        return True
    if not np.isfinite(delta):
        return False
    return bool(rng.random() < np.exp(-delta / temperature))


def corana_update(half_width: np.ndarray, tried: np.ndarray, taken: np.ndarray,
                  c: float = 2.0) -> np.ndarray:
    """Per-parameter step adjustment of Corana et al. (1987), eq. 5 of their paper.

    With acceptance ratio ``a`` of a parameter's trials over the last
    temperature: ``v *= 1 + c (a - 0.6) / 0.4`` if a > 0.6, ``v /= 1 + c (0.4 - a) / 0.4``
    if a < 0.4; parameters not tried keep their step.
    """
    a = np.divide(taken, tried, out=np.full_like(half_width, 0.5), where=tried > 0)
    grow = 1.0 + c * (a - 0.6) / 0.4
    shrink = 1.0 + c * (0.4 - a) / 0.4
    return np.where(a > 0.6, half_width * grow, np.where(a < 0.4, half_width / shrink, half_width))
