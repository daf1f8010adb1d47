"""fprlog.magnetometer.fit: the attitude-aided fit of soft iron, hard iron and motor
interference on seeded synthetic flights (tests/magnetometer/synthetic.py)."""

from __future__ import annotations

import numpy as np
import pytest

from fprlog.magnetometer.fit import (MAG_PARAMS, correct, design_matrix, field_body,
                                     fit_compass, heading_deg, plain_fit, unpack)
from synthetic import A_TRUE, B_TRUE, C_TRUE, M_NED, THETA_TRUE, flight

PRIOR = np.radians([0.2, 0.2, 1.0])


def _fit(t, y, e, thr, seg, **kw):
    return fit_compass(t, y, e, M_NED, thr, "throttle", segment=seg, attitude_sigma=PRIOR,
                       **kw)


def test_pack_unpack_and_design_matrix_reproduce_the_model():
    rng = np.random.default_rng(0)
    h, u = rng.normal(size=(7, 3)) * 200, rng.uniform(size=7)
    X = design_matrix(h, u)
    A, b, c = unpack(THETA_TRUE)
    assert np.allclose(A, A_TRUE) and np.allclose(b, B_TRUE) and np.allclose(c, C_TRUE)
    assert np.allclose(np.einsum("nij,j->ni", X, THETA_TRUE), h @ A.T + b + np.outer(u, c))
    assert np.allclose(correct(h @ A.T + b + np.outer(u, c), THETA_TRUE, u), h)


def test_heading_of_the_field_is_the_yaw_plus_declination():
    eul = np.array([[0.3, -0.2, 1.0], [-0.5, 0.1, -2.5]])
    dec = np.degrees(np.arctan2(M_NED[1], M_NED[0]))
    psi = heading_deg(field_body(eul, M_NED), eul, dec)
    assert np.allclose(((psi - np.degrees(eul[:, 2]) + 180) % 360) - 180, 0, atol=1e-9)


def test_recovers_every_parameter_within_its_sigmas_despite_the_attitude_error():
    t, y, e, thr, seg, _ = flight(1)
    f = _fit(t, y, e, thr, seg)
    z = (f.theta - THETA_TRUE) / f.sigma
    assert all(f.identifiable[n] for n in MAG_PARAMS)
    assert np.all(np.abs(z) < 3.0), dict(zip(MAG_PARAMS, np.round(z, 2)))
    # the slow attitude error (0.3 deg of yaw) is found, not fitted into the parameters:
    # plain least squares with the same attitude does worse on the hard iron
    plain = plain_fit(y, e, M_NED, thr)
    assert np.abs(f.theta[6:9] - B_TRUE).max() < np.abs(plain[6:9] - B_TRUE).max()
    assert f.attitude_level[1] < 1.0     # yaw error below the 1 deg prior
    assert f.segments == 10


def test_sigmas_are_honest_over_seeds():
    z = []
    for seed in range(2, 6):
        t, y, e, thr, seg, _ = flight(seed, duration=180.0)
        f = _fit(t, y, e, thr, seg)
        z.append((f.theta - THETA_TRUE) / f.sigma)
    z = np.abs(np.array(z))
    assert np.mean(z <= 2.0) >= 0.9, np.round(z, 2)


def test_level_flight_holds_the_z_soft_iron_and_keeps_the_effective_z_hard_iron():
    t, y, e, thr, seg, true_eul = flight(7, tilt=False)
    f = _fit(t, y, e, thr, seg)
    assert not f.identifiable["soft_iron_zz"]
    assert f.theta[MAG_PARAMS.index("soft_iron_zz")] == 1.0
    assert "hard_iron_z" in f.effective and "held at 1" in f.reasons["hard_iron_z"]
    # the effective z offset still corrects the field at these attitudes
    cor = correct(y, f.theta, thr)
    assert np.sqrt(np.mean((cor - field_body(true_eul, M_NED)) ** 2)) < 3.0


def test_constant_throttle_cannot_give_the_motor_interference():
    t, y, e, thr, seg, _ = flight(8, throttle_varies=False)
    f = _fit(t, y, e, thr, seg)
    for a in "xyz":
        assert not f.identifiable[f"motor_{a}"]
        assert "hardly changed" in f.reasons[f"motor_{a}"]
    assert np.all(f.theta[9:] == 0.0)


def test_no_load_fits_nine_parameters_and_refuses_too_few_samples():
    t, y, e, thr, seg, _ = flight(9, throttle_varies=False)
    f = fit_compass(t, y, e, M_NED, None, None, segment=seg, attitude_sigma=PRIOR)
    assert f.names() == list(MAG_PARAMS[:9]) and f.load is None
    with pytest.raises(ValueError, match="at least 50"):
        fit_compass(t[:20], y[:20], e[:20], M_NED, attitude_sigma=PRIOR)


def test_gyro_regressors_integrate_the_rate_error_per_segment():
    """A yaw rate r flown level: a gain error dk_z turns the heading by dk_z r t and a bias
    error db_z by db_z t (the down axis of psi), each from its segment's start."""
    from fprlog.magnetometer.fit import gyro_regressors

    t = np.arange(0.0, 20.0, 0.01)
    r = 0.2
    eul = np.column_stack([np.zeros_like(t), np.zeros_like(t), r * t])
    seg = (t >= 10.0).astype(int)
    J = gyro_regressors(t, eul, np.column_stack([0 * t, 0 * t, np.full_like(t, r)]), seg)
    since = t - np.where(seg == 1, 10.0, 0.0)
    assert np.allclose(J[:, 2, 2], since, atol=1e-9)          # bias z -> heading
    assert np.allclose(J[:, 2, 5], r * since, atol=1e-9)      # gain z -> heading
    assert np.allclose(J[:, 2, :2], 0.0) and np.allclose(J[:, 2, 3:5], 0.0)


def test_the_gyro_calibrations_uncertainty_widens_the_sigmas():
    t, y, e, thr, seg, _ = flight(10, duration=180.0)
    rates = np.gradient(np.unwrap(e, axis=0), t, axis=0)     # roughly the body rates
    base = _fit(t, y, e, thr, seg)
    wide = _fit(t, y, e, thr, seg, gyro=rates, gyro_sigma=[1e-4] * 3 + [3e-3] * 3)
    assert np.allclose(wide.theta, base.theta)
    assert np.all(wide.sigma >= base.sigma - 1e-12) and np.any(wide.sigma_gyro > 0)
    assert np.all(base.sigma_gyro == 0)
