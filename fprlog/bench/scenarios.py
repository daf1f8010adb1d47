"""The source study's five test sets as :class:`~fprlog.model.problem.OutputErrorProblem` s.

Dissertation ch. 3 (SEED_DIGEST.md, "Scenarios"): maneuvers M1 (wings level,
constant altitude), M2 (elevator doublet) and M3 (roll and pitch both ways), ~1100
IMU samples each (here the simulator's 55 s at 20 Hz, 1101 samples); white noise
of 0, 1, 2, 4 x (sigma_gyro = 0.07 rad/s, sigma_acc = 0.12 m/s^2) added to the IMU
*inputs*; true sensor errors k = 1, Delta = 0; bounds from the study's
instrument ranges (eqs. 3.12-3.13).

Outputs: the study's y1 = [x_e y_e z_e V_T alpha beta] or y2 = y1 + [phi theta
psi], body-velocity form. Positions are sampled at 1 Hz as the study's GPS was
("amostrados a cada 1s", sec. 3.1); air data and attitude at the IMU rate. The
measured outputs are the model's own outputs at the true parameters driven by the
noise-free IMU signals, so that at noise 0 the true parameters give exactly zero
residual and at noise > 0 the only error is the input noise, as in the study.
Weights: sigma = 1 m for positions, 0.2 m/s for V_T and 0.005 rad for angles
(:data:`STUDY_SIGMA`; the study does not state its weighting).
"""

from __future__ import annotations

import numpy as np

from fprlog.model.parameters import BIASES
from fprlog.model.problem import OutputErrorProblem
from fprlog.model.segment import MeasurementGroup, Segment

__all__ = ["TEST_SETS", "THETA1", "THETA2", "Y1", "Y2", "STUDY_SIGMA", "NOISE_LEVELS",
           "study_segment", "study_problem"]

#: the study's notation (dissertation eq. 3.9 and 3.7), used for its test sets only:
#: theta1, the six biases (:data:`fprlog.model.parameters.BIASES`) ...
THETA1 = BIASES
#: ... and theta2, gains and biases of all six axes in the study's order (gain and bias
#: interleaved per axis; ``--params all`` is the same twelve in the kernel's order)
THETA2 = ("gyro_gain_x", "gyro_bias_x", "gyro_gain_y", "gyro_bias_y", "gyro_gain_z",
          "gyro_bias_z", "accel_gain_x", "accel_bias_x", "accel_gain_y", "accel_bias_y",
          "accel_gain_z", "accel_bias_z")
Y1 = ("pos_n", "pos_e", "pos_d", "airspeed", "alpha", "beta")
Y2 = Y1 + ("roll", "pitch", "yaw")
#: test set -> (maneuver, estimated parameters, observed outputs)
TEST_SETS: dict[int, tuple[str, tuple[str, ...], tuple[str, ...]]] = {
    1: ("m1", THETA1, Y1),
    2: ("m2", THETA1, Y1),
    3: ("m2", THETA1, Y2),
    4: ("m3", THETA1, Y2),
    5: ("m3", THETA2, Y2),
}
#: the study's noise multipliers
NOISE_LEVELS = (0.0, 1.0, 2.0, 4.0)
#: output weights (sigma per channel unit)
STUDY_SIGMA = {"pos_n": 1.0, "pos_e": 1.0, "pos_d": 1.0, "airspeed": 0.2, "alpha": 0.005,
               "beta": 0.005, "roll": 0.005, "pitch": 0.005, "yaw": 0.005}

_GPS_EVERY = 20  # IMU samples per 1 s GPS sample at 20 Hz


def study_segment(maneuver: str, outputs=Y2, *, noise: float = 0.0, seed: int = 0,
                  profile_seed: int = 0) -> Segment:
    """One study maneuver as a body-form segment with outputs on their clocks.

    Parameters
    ----------
    maneuver : {"m1", "m2", "m3"}
    outputs : sequence of str
        Channels to observe (subset of :data:`Y2`).
    noise : float
        Multiple of the study's IMU noise added to the inputs.
    seed : int
        Seeds the input noise.
    profile_seed : int
        Seeds the maneuver's small details (fixed for the benchmark).

    Returns
    -------
    Segment
        Measured values are placeholders (zeros) until :func:`study_problem` fills them.
    """
    from fprlog.sim.sensors import ImuNoise, SensorErrors, corrupt_imu
    from fprlog.sim.profiles import make_profile

    prof = make_profile(maneuver, seed=profile_seed)
    t = prof.sample_times()
    tr = prof.evaluate(t)
    rng = np.random.default_rng(seed)
    gyro, accel, _, _ = corrupt_imu(SensorErrors.none(), ImuNoise.study(noise), t, tr.gyro,
                                    tr.accel, rng)
    groups = []
    pos = [c for c in outputs if c.startswith("pos_")]
    if pos:
        tg = t[::_GPS_EVERY]
        groups.append(MeasurementGroup("gps", tg, {c: np.zeros(tg.size) for c in pos}))
    air = [c for c in outputs if c in ("airspeed", "alpha", "beta")]
    if air:
        groups.append(MeasurementGroup("air", t, {c: np.zeros(t.size) for c in air}))
    att = [c for c in outputs if c in ("roll", "pitch", "yaw")]
    if att:
        groups.append(MeasurementGroup("attitude", t, {c: np.zeros(t.size) for c in att}))
    x0 = np.concatenate([tr.vel_body[0], tr.euler[0], np.zeros(3)])
    return Segment(t, gyro, accel, tr.gravity, x0, groups, label=maneuver)


def study_problem(test_set: int, noise: float = 0.0, seed: int = 0
                  ) -> tuple[OutputErrorProblem, np.ndarray]:
    """The study's test set 1-5 at a noise multiple, and its true parameter vector.

    Parameters
    ----------
    test_set : int
        1..5 (see :data:`TEST_SETS`).
    noise : float
        Multiple of sigma_gyro = 0.07 rad/s and sigma_acc = 0.12 m/s^2 added to the
        IMU inputs (the study used 0, 1, 2, 4).
    seed : int
        Seeds the noise draw.

    Returns
    -------
    problem : OutputErrorProblem
        Body form, study instrument ranges, free parameters theta1 or theta2 in the
        study's order.
    x_true : ndarray
        Gains 1 and biases 0.
    """
    if test_set not in TEST_SETS:
        raise ValueError(f"test set must be one of {sorted(TEST_SETS)}, got {test_set!r}")
    maneuver, params, outputs = TEST_SETS[test_set]
    kw = dict(form="body", estimate=params, ranges="study", sigma=STUDY_SIGMA)
    clean = OutputErrorProblem(study_segment(maneuver, outputs), **kw)
    x_true = clean.x_nominal.copy()
    y = clean.predict(x_true)
    if noise == 0.0:
        problem = clean
    else:
        problem = OutputErrorProblem(study_segment(maneuver, outputs, noise=noise, seed=seed), **kw)
    problem.set_measurements(y)
    problem.nfev = 0
    problem.name = f"study set {test_set}, noise {noise:g}x"
    return problem, x_true
