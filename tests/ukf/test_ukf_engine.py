"""BatchUKF against filterpy: the linear KalmanFilter, and filterpy's own UKF loops."""

from __future__ import annotations

import numpy as np
import pytest
from filterpy.kalman import KalmanFilter, MerweScaledSigmaPoints, UnscentedKalmanFilter

from fprlog.ukf.engine import BatchUKF, batch_unscented_transform, merwe_points, robust_cholesky


def _toy(seed: int = 7, n_steps: int = 120):
    """Constant-acceleration 2-axis tracker: x = [p1, v1, a1, p2, v2, a2], positions measured."""
    dt = 0.1
    f1 = np.array([[1, dt, 0.5 * dt * dt], [0, 1, dt], [0, 0, 1]])
    F = np.kron(np.eye(2), f1)
    H = np.zeros((2, 6))
    H[0, 0] = H[1, 3] = 1.0
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(6, 6))
    Q = 1e-3 * (A @ A.T + np.eye(6))
    R = np.array([[0.25, 0.05], [0.05, 0.16]])
    x = np.array([0.0, 1.0, 0.1, 2.0, -1.0, 0.05])
    zs = []
    for _ in range(n_steps):
        x = F @ x + rng.multivariate_normal(np.zeros(6), Q)
        zs.append(H @ x + rng.multivariate_normal(np.zeros(2), R))
    return F, H, Q, R, np.array(zs), dt


def _linear_pair(F, H, Q, R, dt):
    kf = KalmanFilter(dim_x=6, dim_z=2)
    kf.F, kf.H, kf.Q, kf.R = F, H, Q, R
    kf.x = np.array([0.5, 0.0, 0.0, 1.0, 0.0, 0.0])
    kf.P = np.diag([4.0, 1.0, 0.5, 4.0, 1.0, 0.5])
    ukf = BatchUKF(dim_x=6, dim_z=2, dt=dt, hx=lambda x: x @ H.T,
                   fx=lambda X, dt: X @ F.T, points=merwe_points(6, alpha=0.3))
    ukf.Q, ukf.R = Q.copy(), R.copy()
    ukf.x, ukf.P = kf.x.copy(), kf.P.copy()
    return kf, ukf


def test_ukf_matches_linear_kalman_filter_and_rts_smoother():
    F, H, Q, R, zs, dt = _toy()
    kf, ukf = _linear_pair(F, H, Q, R, dt)
    mu, cov, _, _ = kf.batch_filter(zs)
    xs_kf, ps_kf, _, _ = kf.rts_smoother(mu, cov)
    means, covs = [], []
    for z in zs:
        ukf.predict()
        ukf.update(z)
        means.append(ukf.x.copy())
        covs.append(ukf.P.copy())
    means, covs = np.array(means), np.array(covs)
    np.testing.assert_allclose(means, mu, rtol=0, atol=1e-9)
    np.testing.assert_allclose(covs, cov, rtol=0, atol=1e-9)
    xs, ps, _ = ukf.rts_smoother(means, covs)
    np.testing.assert_allclose(xs, xs_kf, rtol=0, atol=1e-9)
    np.testing.assert_allclose(ps, ps_kf, rtol=0, atol=1e-9)
    # the smoother must have changed something, or the comparison says little
    assert np.max(np.abs(xs - means)) > 1e-3


def _pendulum_fx_single(x, dt):
    return np.array([x[0] + dt * x[1], x[1] - dt * 9.81 * np.sin(x[0]), x[2]])


def _pendulum_fx_batch(X, dt):
    X = np.atleast_2d(X)
    out = np.column_stack([X[:, 0] + dt * X[:, 1], X[:, 1] - dt * 9.81 * np.sin(X[:, 0]),
                           X[:, 2]])
    return out


def _wrapped_residual(a, b):
    d = np.subtract(a, b)
    d[..., 0] = (d[..., 0] + np.pi) % (2 * np.pi) - np.pi
    return d


def test_vectorised_ukf_equals_filterpy_loops_on_a_nonlinear_model():
    """Same predict/update/smoother numbers as filterpy's per-sigma-point code."""
    dt = 0.05
    rng = np.random.default_rng(3)
    hx = lambda x: (np.sin(x[..., 0]) + x[..., 2])[..., None]  # noqa: E731
    common = dict(dim_x=3, dim_z=1, dt=dt, hx=hx, residual_x=_wrapped_residual)
    ref = UnscentedKalmanFilter(fx=_pendulum_fx_single, points=MerweScaledSigmaPoints(
        3, alpha=0.5, beta=2.0, kappa=0.0), **common)
    new = BatchUKF(fx=_pendulum_fx_batch, points=merwe_points(3, alpha=0.5), **common)
    for f in (ref, new):
        f.x = np.array([0.4, 0.0, 0.1])
        f.P = np.diag([0.05, 0.2, 0.01])
        f.Q = np.diag([1e-5, 1e-4, 1e-6])
        f.R = np.array([[0.01]])
    X1, P1, X2, P2 = [], [], [], []
    for k in range(80):
        z = np.array([np.sin(0.4 * np.cos(3.13 * k * dt)) + 0.1 + 0.1 * rng.normal()])
        ref.predict()
        ref.update(z)
        new.predict()
        new.update(z)
        X1.append(ref.x.copy()), P1.append(ref.P.copy())
        X2.append(new.x.copy()), P2.append(new.P.copy())
    X1, P1, X2, P2 = map(np.array, (X1, P1, X2, P2))
    np.testing.assert_allclose(X2, X1, atol=1e-10)
    np.testing.assert_allclose(P2, P1, atol=1e-10)
    s1 = ref.rts_smoother(X1, P1)
    s2 = new.rts_smoother(X2, P2)
    np.testing.assert_allclose(s2[0], s1[0], atol=1e-9)
    np.testing.assert_allclose(s2[1], s1[1], atol=1e-9)


def test_smoother_uses_per_step_process_noise():
    """filterpy's loop ignores Qs; ours must not (a big Q at one step loosens the link)."""
    F, H, Q, R, zs, dt = _toy(n_steps=40)
    kf, ukf = _linear_pair(F, H, Q, R, dt)
    Qs = [Q.copy() for _ in zs]
    Qs[20] = Q * 1e4
    means, covs = [], []
    for k, z in enumerate(zs):
        kf.predict(Q=Qs[k - 1] if k else Q)
        kf.update(z)
        means.append(kf.x.copy())
        covs.append(kf.P.copy())
    means, covs = np.array(means), np.array(covs)
    Fs = [F] * len(zs)
    # filterpy's linear smoother indexes Qs by the step it predicts into (k + 1)
    xs_kf, _, _, _ = kf.rts_smoother(means, covs, Fs=Fs, Qs=[Q] + Qs[:-1])
    xs, _, _ = ukf.rts_smoother(means, covs, Qs=Qs)
    xs_const, _, _ = ukf.rts_smoother(means, covs)
    np.testing.assert_allclose(xs, xs_kf, atol=1e-9)
    assert np.max(np.abs(xs - xs_const)) > 1e-3


def test_batch_unscented_transform_matches_loop():
    rng = np.random.default_rng(0)
    sig = rng.normal(size=(9, 4))
    Wm = rng.uniform(size=9)
    Wc = rng.uniform(size=9)
    x, P = batch_unscented_transform(sig, Wm, Wc, np.eye(4), None, _wrapped_residual)
    Pl = np.eye(4) + sum(Wc[k] * np.outer(_wrapped_residual(sig[k], x), _wrapped_residual(sig[k], x))
                         for k in range(9))
    np.testing.assert_allclose(x, Wm @ sig)
    np.testing.assert_allclose(P, Pl, atol=1e-12)


def test_robust_cholesky_repairs_slightly_indefinite_matrix():
    a = np.array([[1.0, 1.0], [1.0, 1.0 - 1e-15]])
    U = robust_cholesky(a)
    assert np.allclose(U, np.triu(U))
    np.testing.assert_allclose(U.T @ U, a, atol=1e-12)
    with pytest.raises(Exception):
        np.linalg.cholesky(a)


def test_fast_sigma_points_equal_filterpy_points():
    rng = np.random.default_rng(8)
    A = rng.normal(size=(7, 7))
    P = A @ A.T + 0.1 * np.eye(7)
    x = rng.normal(size=7)
    for alpha, kappa in ((0.1, 0.0), (0.5, 1.0), (1.0, -4.0)):
        ref = MerweScaledSigmaPoints(7, alpha=alpha, beta=2.0, kappa=kappa)
        new = merwe_points(7, alpha=alpha, kappa=kappa)
        np.testing.assert_allclose(new.sigma_points(x, P), ref.sigma_points(x, P), atol=1e-12)
        np.testing.assert_array_equal(new.Wm, ref.Wm)
        np.testing.assert_array_equal(new.Wc, ref.Wc)
