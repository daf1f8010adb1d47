"""Output channels of the kinematic model: names, codes, units, and noise estimates.

Each observed quantity is one *channel* with a fixed integer code the numba kernel
switches on. The study's outputs (dissertation eqs. 3.8, 5.4) map to
``pos_n pos_e pos_d`` (its x_e y_e z_e), ``airspeed`` (V_T), ``alpha``,
``beta``, ``roll pitch yaw`` (phi theta psi) and ``vel_u vel_v vel_w`` (u v w);
real logs add GPS NED velocity and ground speed / course, and ``pitot_airspeed``: an
airspeed sensor's reading in true-airspeed units (the indicated airspeed times EAS2TAS),
modelled linear in dynamic pressure, ``sqrt(gain V_T^2 + bias)``, so that its gain is the
pressure scale of the configured ratio (ArduPilot ``ARSPD_RATIO``) and its bias a pressure
offset (m^2/s^2; Jategaonkar 2015, sec. 10.2).
"""

from __future__ import annotations

import numpy as np

from fprlog.noise import white_noise_sigma

__all__ = [
    "CHANNELS",
    "CHANNEL_CODES",
    "CHANNEL_UNITS",
    "ANGLE_CHANNELS",
    "SIGMA_FLOOR",
    "channel_code",
    "estimate_noise_sigma",
]

#: channel name -> (kernel code, unit, wraps at +-pi)
CHANNELS: dict[str, tuple[int, str, bool]] = {
    "pos_n": (0, "m", False),
    "pos_e": (1, "m", False),
    "pos_d": (2, "m", False),
    "vel_n": (3, "m/s", False),
    "vel_e": (4, "m/s", False),
    "vel_d": (5, "m/s", False),
    "airspeed": (6, "m/s", False),
    "alpha": (7, "rad", False),
    "beta": (8, "rad", False),
    "roll": (9, "rad", True),
    "pitch": (10, "rad", False),
    "yaw": (11, "rad", True),
    "ground_speed": (12, "m/s", False),
    "course": (13, "rad", True),
    "vel_u": (14, "m/s", False),
    "vel_v": (15, "m/s", False),
    "vel_w": (16, "m/s", False),
    "pitot_airspeed": (17, "m/s", False),
}
CHANNEL_CODES = {name: spec[0] for name, spec in CHANNELS.items()}
CHANNEL_UNITS = {name: spec[1] for name, spec in CHANNELS.items()}
ANGLE_CHANNELS = frozenset(name for name, spec in CHANNELS.items() if spec[2])

#: smallest noise level (channel unit) an estimate from the data may return: keeps
#: the weights finite on noise-free or quantised data
SIGMA_FLOOR = {"m": 1e-3, "m/s": 1e-3, "rad": 1e-4}


def channel_code(name: str) -> int:
    """Kernel code of a channel name; raises ``KeyError`` naming the valid ones."""
    try:
        return CHANNEL_CODES[name]
    except KeyError:
        raise KeyError(f"unknown output channel {name!r}; known: {', '.join(CHANNELS)}") from None


def estimate_noise_sigma(y: np.ndarray, channel: str) -> float:
    """Noise standard deviation of a sampled signal from its third differences.

    :func:`fprlog.noise.white_noise_sigma` of order 3: the third difference
    ``d3 = y[i+3] - 3 y[i+2] + 3 y[i+1] - y[i]`` removes any locally quadratic
    motion, and ``sigma = 1.4826 MAD(d3) / sqrt(20)``. Angles are differenced
    after unwrapping. The result is floored at :data:`SIGMA_FLOOR`
    for the channel's unit. This is the starting weight; the output-error practice
    of re-estimating the noise from the fit residuals (Maine & Iliff 1985,
    Klein & Morelli 2006 sec. 6.2) is :meth:`OutputErrorProblem.reweight`.

    Parameters
    ----------
    y : ndarray (n,)
        Samples in time order (NaN samples are ignored).
    channel : str
        Channel name (sets the floor and the unwrapping).

    Returns
    -------
    float
        Estimated sigma, in the channel's unit.
    """
    y = np.asarray(y, float)
    y = y[np.isfinite(y)]
    floor = SIGMA_FLOOR[CHANNEL_UNITS[channel]]
    if y.size < 8:
        return floor
    if channel in ANGLE_CHANNELS:
        y = np.unwrap(y)
    return float(max(white_noise_sigma(y, order=3), floor))
