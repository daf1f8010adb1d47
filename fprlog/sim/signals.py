"""Smooth scalar signals of time with exact derivatives, the building blocks of the profiles.

A :class:`Signal` is ``base + slope * t + sum_k a_k(t)`` where each ``a_k`` is a
:class:`Transition`: either a *step* (the value moves by ``amplitude`` over
``duration`` seconds along the septic smoothstep) or a *ramp* (the *rate*
moves by ``amplitude`` per second over ``duration``, so the value keeps
growing linearly afterwards).

The septic smoothstep

    S(tau) = 35 tau^4 - 84 tau^5 + 70 tau^6 - 20 tau^7,   0 <= tau <= 1,

has S(0) = 0, S(1) = 1 and zero first, second and third derivatives at both
ends, so a step is C3 and a ramp C4: the gyro signals (first derivatives of
angles built from second derivatives of headings) stay continuous and the
integrators used in the tests keep their order. Derivatives are evaluated from
the polynomial's exact coefficients (numpy.polynomial), never by differencing.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.polynomial import Polynomial

__all__ = ["SMOOTHSTEP", "Transition", "Signal", "step", "ramp", "doublet"]

#: the septic smoothstep S(tau) on [0, 1]
SMOOTHSTEP = Polynomial([0, 0, 0, 0, 35, -84, 70, -20])
_S = [SMOOTHSTEP.deriv(k) for k in range(5)]
_I = SMOOTHSTEP.integ()          # I(tau) = int_0^tau S, I(1) = 1/2
_I1 = float(_I(1.0))
MAX_ORDER = 3


@dataclass(frozen=True)
class Transition:
    """One smooth change starting at ``t0`` (s) and lasting ``duration`` (s).

    Parameters
    ----------
    t0 : float
        Start time (s).
    duration : float
        Length of the change (s), > 0.
    amplitude : float
        Change of the value (``kind="step"``, signal units) or of its rate
        (``kind="ramp"``, signal units per second).
    kind : {"step", "ramp"}
    """

    t0: float
    duration: float
    amplitude: float
    kind: str = "step"

    def __post_init__(self) -> None:
        if self.duration <= 0:
            raise ValueError(f"transition duration must be > 0, got {self.duration}")
        if self.kind not in ("step", "ramp"):
            raise ValueError(f"transition kind must be 'step' or 'ramp', got {self.kind!r}")

    def derivatives(self, t: np.ndarray, order: int = MAX_ORDER) -> np.ndarray:
        """Value and time derivatives 0..order at ``t`` (s), shape (order + 1, n)."""
        t = np.asarray(t, dtype=np.float64)
        T = self.duration
        tau = (t - self.t0) / T
        inside = (tau > 0.0) & (tau < 1.0)
        ti = np.clip(tau, 0.0, 1.0)
        out = np.zeros((order + 1,) + t.shape)
        if self.kind == "step":
            out[0] = np.where(tau >= 1.0, 1.0, np.where(inside, _S[0](ti), 0.0))
            for k in range(1, order + 1):
                out[k] = np.where(inside, _S[k](ti), 0.0) / T**k
        else:
            after = tau >= 1.0
            out[0] = T * np.where(after, _I1 + (tau - 1.0), np.where(inside, _I(ti), 0.0))
            if order >= 1:
                out[1] = np.where(after, 1.0, np.where(inside, _S[0](ti), 0.0))
            for k in range(2, order + 1):
                out[k] = np.where(inside, _S[k - 1](ti), 0.0) / T ** (k - 1)
        return self.amplitude * out

    @property
    def breakpoints(self) -> tuple[float, float]:
        """Start and end time (s): where the piecewise polynomial changes piece."""
        return (self.t0, self.t0 + self.duration)


@dataclass(frozen=True)
class Signal:
    """``base + slope * t + sum(transitions)``, smooth (C3), with exact derivatives.

    Parameters
    ----------
    base : float
        Value at t = 0 before any transition (signal units).
    slope : float
        Constant rate (signal units per second).
    transitions : tuple of Transition
    """

    base: float = 0.0
    slope: float = 0.0
    transitions: tuple[Transition, ...] = field(default_factory=tuple)

    def derivatives(self, t: np.ndarray, order: int = 2) -> np.ndarray:
        """Value and derivatives 0..order (order <= 3) at times ``t`` (s), shape (order + 1, n)."""
        if not 0 <= order <= MAX_ORDER:
            raise ValueError(f"order must be 0..{MAX_ORDER}, got {order}")
        t = np.asarray(t, dtype=np.float64)
        out = np.zeros((order + 1,) + t.shape)
        out[0] = self.base + self.slope * t
        if order >= 1:
            out[1] = self.slope
        for tr in self.transitions:
            out += tr.derivatives(t, order)
        return out

    def __call__(self, t: np.ndarray) -> np.ndarray:
        return self.derivatives(t, 0)[0]

    def __add__(self, other: "Signal") -> "Signal":
        return Signal(self.base + other.base, self.slope + other.slope,
                      self.transitions + other.transitions)

    @property
    def breakpoints(self) -> list[float]:
        """Every time (s) at which a transition starts or ends."""
        return sorted({b for tr in self.transitions for b in tr.breakpoints})


def step(t0: float, duration: float, amplitude: float) -> Signal:
    """A signal that moves by ``amplitude`` between ``t0`` and ``t0 + duration`` (s)."""
    return Signal(transitions=(Transition(t0, duration, amplitude, "step"),))


def ramp(t0: float, duration: float, rate: float, hold: float | None = None) -> Signal:
    """A signal whose rate rises by ``rate`` over ``duration`` (s) from ``t0``.

    With ``hold`` (s), the rate is held for that long after the rise and then
    brought back to zero over another ``duration``: the value changes by
    ``rate * (duration + hold)`` in total (a smooth turn of that many units).
    """
    trs = [Transition(t0, duration, rate, "ramp")]
    if hold is not None:
        trs.append(Transition(t0 + duration + hold, duration, -rate, "ramp"))
    return Signal(transitions=tuple(trs))


def doublet(t0: float, half_period: float, amplitude: float, rise: float) -> Signal:
    """A doublet: +amplitude at ``t0``, -amplitude after ``half_period``, 0 after two (s).

    Each edge is a smooth step lasting ``rise`` (s), ``rise < half_period``.
    """
    if not 0 < rise < half_period:
        raise ValueError("doublet needs 0 < rise < half_period")
    return Signal(transitions=(Transition(t0, rise, amplitude),
                               Transition(t0 + half_period, rise, -2.0 * amplitude),
                               Transition(t0 + 2.0 * half_period, rise, amplitude)))
