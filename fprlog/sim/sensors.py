"""IMU corruption: per-axis gains and biases, white noise, bias drift.

The sensor model is the source study's eq. 3.6, per axis:

    measured = gain * true + bias (+ noise),

with gains dimensionless, gyro biases in rad/s and accelerometer biases in
m/s^2. Parameter names follow the JSON report (ARCHITECTURE.md):
``gyro_bias_x`` ... ``accel_gain_z``.

Ranges (half-widths, uniform draws about gain 1 / bias 0):

* ``"study"``: the source study's instrument ranges (dissertation sec. 3, read
  with the gyro bias in deg/s): gyro gain 0.01, gyro bias 0.6 deg/s, accel
  gain 0.01, accel bias 0.02 m/s^2;
* ``"mems"``: an uncalibrated consumer MEMS IMU (MPU-6000 / ICM-20602 class,
  no factory or start-up correction applied): gyro gain
  0.02, gyro bias 1 deg/s, accel gain 0.02, accel bias 0.3 m/s^2 (about 30 mg,
  inside the datasheets' +-60 mg zero-g offset).

White-noise levels are the study's sigma_acc = 0.12 m/s^2 and
sigma_gyro = 0.07 rad/s times a factor K (0, 1, 2, 4 in the study), or the
``mems`` preset (0.003 rad/s, 0.03 m/s^2 per sample, typical of a
20 Hz-filtered MEMS IMU at 50 Hz).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["SensorErrors", "ImuNoise", "apply_errors", "corrupt_imu", "PARAM_NAMES",
           "PARAM_UNITS", "ERROR_RANGES", "STUDY_SIGMA_ACC", "STUDY_SIGMA_GYRO",
           "ImuEnvironment", "flicker_noise", "apply_imu_environment"]

#: the study's white-noise standard deviations (m/s^2, rad/s)
STUDY_SIGMA_ACC = 0.12
STUDY_SIGMA_GYRO = 0.07

_AXES = ("x", "y", "z")
_FIELDS = ("gyro_bias", "gyro_gain", "accel_bias", "accel_gain")
#: report parameter names, in report order
PARAM_NAMES = tuple(f"{f}_{a}" for f in _FIELDS for a in _AXES)
#: unit of each parameter name
PARAM_UNITS = {n: {"gyro_bias": "rad/s", "accel_bias": "m/s^2"}.get(n[:-2], "1")
               for n in PARAM_NAMES}
#: half-widths of the uniform draws of :meth:`SensorErrors.random`
ERROR_RANGES = {
    "study": {"gyro_gain": 0.01, "gyro_bias": np.radians(0.6),
              "accel_gain": 0.01, "accel_bias": 0.02},
    "mems": {"gyro_gain": 0.02, "gyro_bias": np.radians(1.0),
             "accel_gain": 0.02, "accel_bias": 0.3},
}


def _vec3(v) -> np.ndarray:
    a = np.asarray(v, dtype=np.float64).reshape(-1)
    if a.shape == (1,):
        a = np.repeat(a, 3)
    if a.shape != (3,):
        raise ValueError(f"expected 3 values, got {a.shape[0]}")
    return a


@dataclass
class SensorErrors:
    """Per-axis IMU gains and biases (measured = gain * true + bias).

    Attributes
    ----------
    gyro_gain : ndarray (3,)
        1.
    gyro_bias : ndarray (3,)
        rad/s.
    accel_gain : ndarray (3,)
        1.
    accel_bias : ndarray (3,)
        m/s^2.
    """

    gyro_gain: np.ndarray = field(default_factory=lambda: np.ones(3))
    gyro_bias: np.ndarray = field(default_factory=lambda: np.zeros(3))
    accel_gain: np.ndarray = field(default_factory=lambda: np.ones(3))
    accel_bias: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        for f in _FIELDS:
            setattr(self, f, _vec3(getattr(self, f)))

    def as_params(self) -> dict[str, float]:
        """``{"gyro_bias_x": rad/s, ..., "accel_gain_z": 1}`` in :data:`PARAM_NAMES` order."""
        return {f"{f}_{a}": float(getattr(self, f)[i]) for f in _FIELDS
                for i, a in enumerate(_AXES)}

    @classmethod
    def none(cls) -> "SensorErrors":
        """A perfect IMU: gains 1, biases 0."""
        return cls()

    @classmethod
    def random(cls, rng: np.random.Generator, scale: float = 1.0,
               ranges: str = "mems") -> "SensorErrors":
        """Uniform draws in gain 1 +- scale * range, bias 0 +- scale * range.

        Parameters
        ----------
        rng : numpy.random.Generator
        scale : float
            Multiplies the half-widths of ``ranges``.
        ranges : {"mems", "study"}
            See :data:`ERROR_RANGES` and the module docstring.
        """
        if ranges not in ERROR_RANGES:
            raise ValueError(f"unknown error ranges {ranges!r}; choose {', '.join(ERROR_RANGES)}")
        r = ERROR_RANGES[ranges]
        draw = {f: scale * r[f] * rng.uniform(-1.0, 1.0, 3) for f in _FIELDS}
        return cls(gyro_gain=1.0 + draw["gyro_gain"], gyro_bias=draw["gyro_bias"],
                   accel_gain=1.0 + draw["accel_gain"], accel_bias=draw["accel_bias"])

    @classmethod
    def from_params(cls, d: dict) -> "SensorErrors":
        """From ``{name: value}`` or ``{name: {"value": v, ...}}`` (a truth or report file).

        Missing names keep their nominal value (gain 1, bias 0); unknown names
        raise ``ValueError``.
        """
        unknown = sorted(set(d) - set(PARAM_NAMES))
        if unknown:
            raise ValueError(f"unknown sensor parameter(s): {', '.join(unknown)}")
        out = cls()
        for name, v in d.items():
            value = float(v["value"] if isinstance(v, dict) else v)
            if not np.isfinite(value):
                raise ValueError(f"sensor parameter {name} is not finite")
            getattr(out, name[:-2])[_AXES.index(name[-1])] = value
        return out


@dataclass
class ImuNoise:
    """IMU noise: white noise per sample and bias random walk.

    Attributes
    ----------
    gyro_sigma : float
        rad/s, standard deviation per sample.
    accel_sigma : float
        m/s^2, standard deviation per sample.
    gyro_bias_walk : float
        rad/s/sqrt(s): bias random-walk intensity (0 = constant bias).
    accel_bias_walk : float
        m/s^2/sqrt(s).
    """

    gyro_sigma: float = 0.0
    accel_sigma: float = 0.0
    gyro_bias_walk: float = 0.0
    accel_bias_walk: float = 0.0

    @classmethod
    def study(cls, k: float = 1.0) -> "ImuNoise":
        """``k`` times the study's sigma_gyro = 0.07 rad/s and sigma_acc = 0.12 m/s^2."""
        if not k >= 0:
            raise ValueError(f"noise factor must be >= 0, got {k}")
        return cls(gyro_sigma=k * STUDY_SIGMA_GYRO, accel_sigma=k * STUDY_SIGMA_ACC)

    @classmethod
    def mems(cls, drift: bool = False) -> "ImuNoise":
        """A consumer MEMS IMU at 50 Hz; with ``drift`` a bias random walk of
        1e-4 rad/s/sqrt(s) (gyro) and 1e-3 m/s^2/sqrt(s) (accel)."""
        return cls(gyro_sigma=0.003, accel_sigma=0.03,
                   gyro_bias_walk=1e-4 if drift else 0.0, accel_bias_walk=1e-3 if drift else 0.0)

    def as_dict(self) -> dict[str, float]:
        """JSON-ready view (SI units as the attribute docs say)."""
        return {"gyro_sigma": self.gyro_sigma, "accel_sigma": self.accel_sigma,
                "gyro_bias_walk": self.gyro_bias_walk, "accel_bias_walk": self.accel_bias_walk}


def apply_errors(errors: SensorErrors, gyro_true: np.ndarray,
                 accel_true: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """measured = gain * true + bias, per axis (study eq. 3.6).

    Parameters
    ----------
    errors : SensorErrors
    gyro_true : ndarray (n, 3)
        rad/s.
    accel_true : ndarray (n, 3)
        m/s^2.

    Returns
    -------
    gyro_meas, accel_meas : ndarray (n, 3)
    """
    gyro = np.asarray(gyro_true, dtype=np.float64) * errors.gyro_gain + errors.gyro_bias
    accel = np.asarray(accel_true, dtype=np.float64) * errors.accel_gain + errors.accel_bias
    return gyro, accel


def _random_walk(rng: np.random.Generator, time: np.ndarray, intensity: float) -> np.ndarray:
    """Zero-start random walk (n, 3) with increments N(0, intensity^2 dt)."""
    n = time.shape[0]
    if intensity == 0.0 or n == 0:
        return np.zeros((n, 3))
    dt = np.diff(time, prepend=time[0])
    return np.cumsum(rng.standard_normal((n, 3)) * intensity * np.sqrt(dt)[:, None], axis=0)


def corrupt_imu(errors: SensorErrors, noise: ImuNoise, time: np.ndarray, gyro_true: np.ndarray,
                accel_true: np.ndarray, rng: np.random.Generator
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Measured IMU signals: gain * true + (bias + drift(t)) + white noise.

    Parameters
    ----------
    errors : SensorErrors
        Gains and the initial biases.
    noise : ImuNoise
    time : ndarray (n,)
        s, sample times (for the drift increments).
    gyro_true, accel_true : ndarray (n, 3)
        rad/s, m/s^2.
    rng : numpy.random.Generator
        Draw order: gyro noise, accel noise, gyro drift, accel drift.

    Returns
    -------
    gyro_meas, accel_meas : ndarray (n, 3)
        rad/s, m/s^2.
    gyro_drift, accel_drift : ndarray (n, 3)
        The bias change from its initial value at each sample (rad/s, m/s^2).
    """
    time = np.asarray(time, dtype=np.float64)
    gyro, accel = apply_errors(errors, gyro_true, accel_true)
    n = gyro.shape[0]
    gyro = gyro + noise.gyro_sigma * rng.standard_normal((n, 3))
    accel = accel + noise.accel_sigma * rng.standard_normal((n, 3))
    gdrift = _random_walk(rng, time, noise.gyro_bias_walk)
    adrift = _random_walk(rng, time, noise.accel_bias_walk)
    return gyro + gdrift, accel + adrift, gdrift, adrift


# ---------------------------------------------------------------- temperature, bias instability
@dataclass
class ImuEnvironment:
    """Optional IMU temperature and bias instability, added to a finished flight's IMU
    (:func:`apply_imu_environment`); the default adds nothing.

    The temperature warms exponentially from ``start_c`` towards ``end_c`` with time
    constant ``time_constant_s`` from the log's first IMU sample (a board heating after
    power-on), and shifts each bias by ``slope * (T(t) - T(t_flight))``, so the truth's
    ``parameters`` stay the biases at the flight's first IMU sample. The bias instability
    is flicker noise of two-sided density ``B^2 / (2 pi f)`` (IEEE Std 952-1997, annex C:
    an Allan floor of 0.664 B), per axis, generated by :func:`flicker_noise`.

    Attributes
    ----------
    start_c, end_c, time_constant_s : float
        degC, degC, s.
    gyro_temp_slope, accel_temp_slope : ndarray (3,)
        rad/s/degC, m/s^2/degC.
    gyro_bias_instability, accel_bias_instability : float
        ``B``: rad/s, m/s^2.
    """

    start_c: float = 40.0
    end_c: float = 40.0
    time_constant_s: float = 300.0
    gyro_temp_slope: np.ndarray = field(default_factory=lambda: np.zeros(3))
    accel_temp_slope: np.ndarray = field(default_factory=lambda: np.zeros(3))
    gyro_bias_instability: float = 0.0
    accel_bias_instability: float = 0.0

    def __post_init__(self) -> None:
        self.gyro_temp_slope = _vec3(self.gyro_temp_slope)
        self.accel_temp_slope = _vec3(self.accel_temp_slope)

    def temperature(self, time: np.ndarray) -> np.ndarray:
        """degC at ``time`` (s, from its first element)."""
        dt = np.asarray(time, float) - float(time[0])
        return self.end_c + (self.start_c - self.end_c) * np.exp(-dt / self.time_constant_s)

    def as_dict(self) -> dict:
        """JSON-ready view (the truth's ``imu_environment``; units as the attributes')."""
        return {"start_c": self.start_c, "end_c": self.end_c,
                "time_constant_s": self.time_constant_s,
                "gyro_temp_slope": [float(v) for v in self.gyro_temp_slope],
                "accel_temp_slope": [float(v) for v in self.accel_temp_slope],
                "gyro_bias_instability": self.gyro_bias_instability,
                "accel_bias_instability": self.accel_bias_instability,
                "units": {"temp_slope": "rad/s/degC, m/s^2/degC",
                          "bias_instability": "rad/s, m/s^2"}}


def flicker_noise(rng: np.random.Generator, n: int, rate_hz: float, b: float) -> np.ndarray:
    """``n`` samples (n, 3) of flicker noise with two-sided density ``b^2 / (2 pi f)``.

    White unit noise shaped in the frequency domain by ``sqrt(S(f) rate_hz)`` (unit white
    noise has two-sided density ``1 / rate_hz``), no power at f = 0: its Allan deviation
    is flat at ``0.664 b`` from a few samples to about a tenth of the series.
    """
    if b == 0.0 or n == 0:
        return np.zeros((n, 3))
    f = np.fft.rfftfreq(n, 1.0 / rate_hz)
    gain = np.zeros(f.size)
    gain[1:] = np.sqrt(b * b / (2.0 * np.pi * f[1:]) * rate_hz)
    w = rng.standard_normal((n, 3))
    return np.fft.irfft(np.fft.rfft(w, axis=0) * gain[:, None], n, axis=0)


def apply_imu_environment(flight, env: ImuEnvironment, seed: int = 0):
    """Add ``env`` to ``flight``'s first IMU (in place, and returned): the ``temperature``
    column, the temperature's bias shift and the bias instability over the whole log
    (rest periods included); the truth records ``env`` under ``imu_environment``. Draws
    from ``SeedSequence([seed, 32])``, apart from the flight's own."""
    imu = flight.log.imu[0]
    t = np.asarray(imu.time, float)
    temp = env.temperature(t)
    t_flight = float(flight.trajectory.time[0])
    shift = np.interp(t_flight, t, temp)
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 32]))
    rate = 1.0 / float(np.median(np.diff(t))) if t.size > 1 else 1.0
    dtemp = (temp - shift)[:, None]
    gyro = (dtemp * env.gyro_temp_slope
            + flicker_noise(rng, t.size, rate, env.gyro_bias_instability))
    accel = (dtemp * env.accel_temp_slope
             + flicker_noise(rng, t.size, rate, env.accel_bias_instability))
    for i, a in enumerate(_AXES):
        imu.columns[f"gyro_{a}"] = np.asarray(imu[f"gyro_{a}"], float) + gyro[:, i]
        imu.columns[f"accel_{a}"] = np.asarray(imu[f"accel_{a}"], float) + accel[:, i]
    imu.columns["temperature"] = temp
    flight.truth["imu_environment"] = {**env.as_dict(), "seed": int(seed),
                                       "temperature_at_flight_start_c": float(shift)}
    return flight
