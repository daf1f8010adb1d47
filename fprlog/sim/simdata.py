"""Segments from the project's simulator, for tests, benchmarks and studies.

It lives in :mod:`fprlog.sim` (above :mod:`fprlog.model` and :mod:`fprlog.prepare`) so that
the model never imports the simulator.

The simulated log goes through :func:`fprlog.prepare.prepare` like a real one,
with two choices that make the model exact for noise-free flights: the NED
reference is the simulator's own origin, and gravity is the simulator's
flat-earth constant (``prepare`` uses WGS-84 normal gravity, which differs by
~1e-3 m/s^2 from the study's g'0).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from fprlog.model.segment import MeasurementGroup, Segment, segment_from_prepared
from fprlog.threads import single_blas_thread

__all__ = ["prepared_from_simulation", "nav_segments", "body_segment", "sigma_trial",
           "GYRO_BIASES", "ACCEL_BIASES"]


def prepared_from_simulation(flight):
    """The :class:`~fprlog.prepare.PreparedFlight` of a simulated flight (truth ref and gravity)."""
    from fprlog.prepare import prepare

    prep = prepare(flight.log, ref=flight.trajectory.ref)
    return dataclasses.replace(prep, gravity=float(flight.trajectory.gravity))


def nav_segments(flight, n_segments: int = 1, *, exact_initial_state: bool = False,
                 **kwargs) -> list[Segment]:
    """Navigation-form segments splitting a simulated flight into equal windows.

    Parameters
    ----------
    flight : SimulatedFlight
    n_segments : int
        Number of equal windows.
    exact_initial_state : bool
        Take each segment's nominal initial state from the true trajectory
        (instead of from the noisy GPS and attitude, as for a real log).
    **kwargs
        Passed to :func:`fprlog.model.segment.segment_from_prepared`.
    """
    prep = prepared_from_simulation(flight)
    edges = np.linspace(prep.t_imu[0], prep.t_imu[-1], n_segments + 1)
    segs = []
    tr = flight.trajectory
    for k in range(n_segments):
        seg = segment_from_prepared(prep, edges[k], edges[k + 1], label=f"seg{k}", **kwargs)
        if exact_initial_state:
            i = int(np.searchsorted(tr.time, seg.t[0] - 1e-9))
            seg.initial_state = np.concatenate([tr.vel_ned[i], tr.euler[i], tr.pos_ned[i]])
        segs.append(seg)
    return segs


def body_segment(flight, outputs=("pos_n", "pos_e", "pos_d", "airspeed", "alpha", "beta",
                                  "roll", "pitch", "yaw"), *, gps_every: int = 1) -> Segment:
    """A body-form segment with the *true* outputs of a simulated flight at the IMU times.

    For checking the study's model form against the simulator: positions at every
    ``gps_every``-th IMU sample, air data and attitude at every sample, initial state true.
    """
    tr = flight.trajectory
    log_imu = flight.log.imu[0]
    t = log_imu.time
    gyro = log_imu.stack(("gyro_x", "gyro_y", "gyro_z"))
    accel = log_imu.stack(("accel_x", "accel_y", "accel_z"))
    pos = {"pos_n": tr.pos_ned[:, 0], "pos_e": tr.pos_ned[:, 1], "pos_d": tr.pos_ned[:, 2]}
    other = {"airspeed": tr.airspeed, "alpha": tr.alpha, "beta": tr.beta,
             "roll": tr.euler[:, 0], "pitch": tr.euler[:, 1], "yaw": tr.euler[:, 2],
             "vel_u": tr.vel_body[:, 0], "vel_v": tr.vel_body[:, 1], "vel_w": tr.vel_body[:, 2]}
    groups = []
    pch = [c for c in outputs if c in pos]
    if pch:
        sl = slice(None, None, gps_every)
        groups.append(MeasurementGroup("gps", t[sl], {c: pos[c][sl] for c in pch}))
    och = [c for c in outputs if c in other]
    if och:
        groups.append(MeasurementGroup("other", t, {c: other[c] for c in och}))
    x0 = np.concatenate([tr.vel_body[0], tr.euler[0], tr.pos_ned[0]])
    return Segment(t, gyro, accel, float(tr.gravity), x0, groups, label=tr.profile)


GYRO_BIASES = ("gyro_bias_x", "gyro_bias_y", "gyro_bias_z")
ACCEL_BIASES = ("accel_bias_x", "accel_bias_y", "accel_bias_z")


def sigma_trial(profile: str, seed: int, *, n_segments: int = 2, imu_rate: float = 50.0,
                duration_s: float | None = None, noise="mems",
                names: tuple[str, ...] = GYRO_BIASES, extra: tuple[str, ...] = (),
                replays: int | None = None, model: dict | None = None,
                **simulate_kwargs) -> dict[str, np.ndarray]:
    """One noisy simulated flight fitted by output error: estimate errors over sigmas.

    All 12 IMU parameters and every segment's initial state are estimated
    (trust-region fit, noise levels re-estimated from the residuals, refit), then
    the covariance is computed three ways (:meth:`OutputErrorProblem.covariance`):
    with the error model (IMU process noise by replays, slow attitude and GPS
    errors; the default), from the residual autocorrelation only, and white.
    ``extra`` names further free parameters (e.g. ``out.yaw.bias``);
    ``simulate_kwargs`` go to :func:`fprlog.sim.flight.simulate_flight` (e.g.
    ``gps=``, ``attitude_noise=`` to isolate one noise source), ``model`` to
    :meth:`OutputErrorProblem.error_model` (``replays`` is its number of IMU replays).

    Returns
    -------
    dict
        ``z_colored``, ``z_residual`` and ``z_white``: (estimate - truth) / sigma for
        ``names`` with the three covariances; ``error`` (estimate - truth),
        ``sigma``, ``sigma_residual``, ``sigma_white``; ``nfev``.
    """
    from fprlog.model.parameters import IMU_PARAMS, state_names
    from fprlog.model.problem import IMU_REPLAYS, OutputErrorProblem
    from fprlog.optimizers import minimize
    from fprlog.sim.flight import simulate_flight

    flight = simulate_flight(profile, seed=seed, noise=noise, imu_rate=imu_rate,
                             duration_s=duration_s, errors="random", **simulate_kwargs)
    segs = nav_segments(flight, n_segments)
    free = list(IMU_PARAMS) + [f"seg{k}.{s}" for k in range(n_segments)
                               for s in state_names(True)] + list(extra)
    prob = OutputErrorProblem(segs, form="nav", estimate=free)
    with single_blas_thread():
        x = minimize(prob, prob.x_nominal, method="levenberg-marquardt").x
        prob.reweight(x)
        x = minimize(prob, x, method="levenberg-marquardt").x
        em = prob.error_model(x, replays=IMU_REPLAYS if replays is None else replays,
                              seed=seed, **(model or {}))
        cov = prob.covariance(x, errors=em)
        res = prob.covariance(x, errors=False)
    truth = flight.errors.as_params()
    idx = [prob.param_names.index(n) for n in names]
    err = x[idx] - np.array([truth[n] for n in names])
    return {"error": err, "sigma": cov.sigma[idx], "sigma_residual": res.sigma[idx],
            "sigma_white": cov.sigma_white[idx], "z_colored": err / cov.sigma[idx],
            "z_residual": err / res.sigma[idx], "z_white": err / cov.sigma_white[idx],
            "nfev": prob.nfev}
