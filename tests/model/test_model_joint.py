"""Several segments as one problem (fprlog.model.joint): the block-sparse Jacobian, the
common and local parameters, the robust fit, the covariance with nuisance projected out."""

from __future__ import annotations

import numpy as np
import pytest

from fprlog.model.joint import JointProblem, huber_weights, project_out, robust_fit
from fprlog.model.parameters import IMU_PARAMS
from fprlog.model.problem import OutputErrorProblem
from fprlog.sim.flight import simulate_flight
from fprlog.sim.simdata import nav_segments

COMMON = ["gyro_bias_x", "gyro_bias_y", "gyro_bias_z", "accel_bias_z"]


@pytest.fixture(scope="module")
def flight():
    """Only the COMMON parameters are off (the others at nominal), so the fit is exact but for
    the noise."""
    return simulate_flight("plane", seed=8, noise="mems", duration_s=60.0,
                           errors={"gyro_bias_x": 0.003, "gyro_bias_y": -0.002,
                                   "gyro_bias_z": 0.001, "accel_bias_z": 0.05})


@pytest.fixture(scope="module")
def segments(flight):
    return nav_segments(flight, 2)


def test_layout_common_then_local_per_segment(segments):
    jp = JointProblem(segments, COMMON, local=["out.roll.bias"])
    assert jp.param_names[:4] == COMMON
    per = jp.n_local
    assert jp.n_params == 4 + 2 * per
    assert jp.param_names[4].startswith("seg0.") and jp.param_names[4 + per].startswith("seg1.")
    assert jp.n_residuals == sum(p.n_residuals for p in jp.problems)
    assert len(jp.output_slices) == sum(len(p.output_slices) for p in jp.problems)


def test_block_sparse_jacobian_is_the_dense_one(segments):
    """Each segment's rows see only the common parameters and its own states: the assembled
    Jacobian equals central differences of the whole residual vector (relative 1e-6)."""
    jp = JointProblem(segments, COMMON)
    x = jp.x_nominal.copy()
    r, J = jp.raw_residuals_and_jacobian(x)
    h = 1e-6 * np.maximum(jp.scale, 1e-6)
    cols = [0, 3, jp.n_common, jp.n_common + jp.n_local + 2]          # common and locals
    for j in cols:
        xp, xm = x.copy(), x.copy()
        xp[j] += h[j]
        xm[j] -= h[j]
        fd = (jp.raw_residuals_batch(xp[None])[0] - jp.raw_residuals_batch(xm[None])[0]) \
            / (2 * h[j])
        np.testing.assert_allclose(J[:, j], fd, rtol=1e-5, atol=1e-6 * np.abs(fd).max())
    # segment 0's rows have no sensitivity to segment 1's states and vice versa
    rows0 = jp._rows[0]
    loc1 = slice(jp.n_common + jp.n_local, jp.n_params)
    assert not np.any(J[rows0, loc1])


def test_robust_fit_recovers_the_biases_and_rejects_a_glitch(flight, segments):
    """A 40 m GPS glitch on four north positions of segment 1 gets weight 0; the biases
    stay within a tenth of their ranges of the truth."""
    import copy

    glitched = copy.deepcopy(segments)
    gps = next(g for g in glitched[1].groups if "pos_n" in g.values)
    gps.values["pos_n"] = gps.values["pos_n"].copy()
    gps.values["pos_n"][20:24] += 40.0
    jp = JointProblem(glitched, COMMON)
    fit = robust_fit(jp, jp.x_nominal, method="levenberg-marquardt", rounds=2)
    assert fit.rejected.get("pos_n", 0) >= 4
    truth = flight.errors.as_params()
    for i, n in enumerate(COMMON):
        assert abs(fit.x[i] - truth[n]) < 0.1 * jp.scale[i], n


def test_huber_weights_are_one_over_scale_inside_k(segments):
    jp = JointProblem(segments, COMMON)
    w, scales = huber_weights(jp, jp.x_nominal)
    for name, s in zip(jp.output_names, jp.output_slices):
        if name not in scales:
            continue
        inside = w[s][jp.valid[s]]
        assert np.all(inside <= 1.0 / scales[name] + 1e-12)
        assert np.isclose(np.max(inside), 1.0 / scales[name])


def test_with_common_holds_parameters_at_the_given_values(segments):
    jp = JointProblem(segments, COMMON)
    held = jp.with_common(COMMON[:3], {"accel_bias_z": 0.05})
    assert "accel_bias_z" not in held.param_names
    assert held.full_parameters(held.x_nominal)["accel_bias_z"] == 0.05
    assert held.n_params == jp.n_params - 1


def test_project_out_leaves_the_part_orthogonal_to_the_nuisance():
    rng = np.random.default_rng(3)
    J = rng.normal(size=(50, 5))
    keep = np.array([True, True, False, False, False])
    P = project_out(J, keep)
    other = J[:, ~keep]
    assert P.shape == (50, 2)
    assert np.allclose(other.T @ P, 0.0, atol=1e-10)
    # the marginal information of the kept columns is the Schur complement
    A = J.T @ J
    schur = A[:2, :2] - A[:2, 2:] @ np.linalg.solve(A[2:, 2:], A[2:, :2])
    assert np.allclose(P.T @ P, schur, rtol=1e-9)


def test_one_segment_joint_is_the_output_error_problem(segments):
    seg = segments[0]
    jp = JointProblem([seg], list(IMU_PARAMS[:3]))
    # the joint problem keeps room for a GPS time offset (its rows' time margin) even when
    # it is held, as a one-segment problem built the same way does
    op = OutputErrorProblem(seg, estimate=jp.param_names + ["gps_time_offset"]
                            ).with_free(jp.param_names, {})
    x = jp.x_nominal
    np.testing.assert_allclose(jp.raw_residuals_batch(x[None])[0],
                               op.residuals_batch(x[None])[0], rtol=1e-12, atol=1e-12)


@pytest.fixture(scope="module")
def three_segments(flight):
    return nav_segments(flight, 3, use_attitude=True)


def test_weighted_blocks_are_the_dense_weighted_system(three_segments):
    """The blocks on the used rows, robust weights applied, are the dense weighted rows."""
    jp = JointProblem(three_segments, COMMON, local=["out.yaw.bias"])
    w, _ = huber_weights(jp, jp.x_nominal)
    jp.row_weight = w
    J, r, slices = jp.weighted_system(jp.x_nominal)
    use, _ = jp.used_rows()
    raw_r, dense = jp.raw_residuals_and_jacobian(jp.x_nominal)
    np.testing.assert_allclose(J.toarray(), dense[use] * w[use, None], rtol=1e-13)
    np.testing.assert_allclose(r, raw_r[use] * w[use], rtol=1e-13)
    assert sum(s.stop - s.start for s in slices) == J.shape[0]
    # the optimizer's steps: forward differences by default (relative 1e-5 of the column),
    # central ones with central_steps=True, the covariance's (``weighted_system``)
    want = dense * w[:, None]
    central = JointProblem(three_segments, COMMON, local=["out.yaw.bias"], central_steps=True)
    central.row_weight = w
    np.testing.assert_array_equal(central.jacobian(jp.x_nominal), want)
    steps = jp.jacobian(jp.x_nominal)
    err = np.abs(steps - want).max(axis=0) / np.maximum(np.abs(want).max(axis=0), 1e-300)
    assert 0 < err.max() < 1e-5


def test_priors_add_one_row_per_segment_and_parameter(three_segments):
    """A prior is a pseudo-measurement row after each segment's data, (theta - nominal) /
    sigma, outside every output slice, weight 1 through the robust reweighting."""
    jp = JointProblem(three_segments, COMMON, local=["out.roll.bias", "out.yaw.bias"],
                      priors={"out.yaw.bias": 0.02})
    plain = JointProblem(three_segments, COMMON, local=["out.roll.bias", "out.yaw.bias"])
    assert jp.n_residuals == plain.n_residuals + 3
    x = jp.x_nominal.copy()
    k = jp.param_names.index("seg1.out.yaw.bias")
    x[k] = 0.01
    r = jp.raw_residuals_batch(x[None])[0]
    assert r[jp.prior_rows].tolist() == pytest.approx([0.0, 0.5, 0.0])
    np.testing.assert_array_equal(r[~jp.prior_rows], plain.raw_residuals_batch(x[None])[0])
    _, J = jp.raw_residuals_and_blocks(x)
    D = J.toarray()[jp.prior_rows]
    assert D[1, k] == pytest.approx(50.0) and np.count_nonzero(D) == 3
    w, _ = huber_weights(jp, x)
    assert np.all(w[jp.prior_rows] == 1.0)
    covered = np.zeros(jp.n_residuals, bool)
    for s in jp.output_slices:
        covered[s] = True
    assert not np.any(covered & jp.prior_rows)
    with pytest.raises(ValueError, match="not local"):
        JointProblem(three_segments, COMMON, priors={"gyro_bias_x": 1.0})


@pytest.mark.parametrize("errors", ["modelled", "residuals"])
def test_common_covariance_from_the_blocks_is_the_whole_systems(three_segments, errors):
    """Eliminating each segment's locals (common_system) gives the covariance of the common
    parameters that the dense system with every parameter gives: white, IMU-noise, Markov
    and white-remainder parts, levels and white variances (relative 1e-7)."""
    from fprlog.model.joint import joint_covariance
    from fprlog.model.uncertainty import parameter_covariance

    jp = JointProblem(three_segments, COMMON + ["gps_time_offset"],
                      local=["out.roll.bias", "out.pitch.bias", "out.yaw.bias"],
                      priors={"out.yaw.bias": 0.02})
    x = jp.x_nominal
    em = jp.error_model(x, replays=4, seed=2) if errors == "modelled" else False
    got = joint_covariance(jp, x, jp.common, errors=em, seed=1)
    J, r, slices = jp.weighted_system(x)
    D = J.toarray()
    norms = np.linalg.norm(D, axis=0)
    norms[norms == 0] = 1.0
    full = parameter_covariance(D / norms, r, slices, errors=em or None, seed=1)
    nc = jp.n_common
    scale = np.outer(1 / norms[:nc], 1 / norms[:nc])
    np.testing.assert_allclose(got.cov, full.cov[:nc, :nc] * scale, rtol=1e-7)
    np.testing.assert_allclose(got.cov_white, full.cov_white[:nc, :nc] * scale, rtol=1e-7)
    for part, value in full.components.items():
        np.testing.assert_allclose(got.components[part], value[:nc, :nc] * scale, rtol=1e-6,
                                   atol=1e-9 * np.abs(value[:nc, :nc] * scale).max(),
                                   err_msg=part)
    if errors == "modelled":
        np.testing.assert_allclose(got.white_var, full.white_var, rtol=1e-8)
        assert [lv.scale for lv in got.markov_levels] == pytest.approx(
            [lv.scale for lv in full.markov_levels], rel=1e-7)
        assert got.markov_levels
    with pytest.raises(ValueError, match="seg0.vel_n"):
        joint_covariance(jp, x, ["seg0.vel_n"], errors=False)


def test_common_covariance_is_kept_for_the_same_system_and_errors(three_segments):
    """The identifiability round and the bound after it share one covariance: a second call
    with the same estimate, weights, seed and an equal error model (a new object with the
    same numbers) returns the kept one; another error model, seed or weight recomputes it,
    and the kept result is the one computed afresh, bit for bit."""
    from fprlog.model.joint import common_covariance

    jp = JointProblem(three_segments, COMMON, local=["out.yaw.bias"])
    x = jp.x_nominal
    em = jp.error_model(x, replays=4, seed=2)
    first, norms, slices = common_covariance(jp, x, em, seed=1)
    again, norms2, _ = common_covariance(jp, x, jp.error_model(x, replays=4, seed=2,
                                                                reuse=True), seed=1)
    assert again is first
    np.testing.assert_array_equal(norms2, norms)
    assert sum(s.stop - s.start for s in slices) == int(jp.used_rows()[0].sum())
    other = jp.error_model(x, replays=4, seed=3)
    assert common_covariance(jp, x, other, seed=1)[0] is not first
    assert common_covariance(jp, x, em, seed=2)[0] is not first
    fresh = JointProblem(three_segments, COMMON, local=["out.yaw.bias"])
    np.testing.assert_array_equal(
        common_covariance(fresh, x, fresh.error_model(x, replays=4, seed=2), seed=1)[0].cov,
        first.cov)
    jp.row_weight = jp.row_weight * 0.5
    assert common_covariance(jp, x, jp.error_model(x, replays=4, seed=2, reuse=True),
                             seed=1)[0] is not first


def test_drifting_wind_is_constant_per_segment_and_linear_across(three_segments):
    """``wind_n_rate``: each segment sees the wind at its middle, ``wind_n + rate (t_mid -
    epoch)``; the epoch is the middle of the span of all segments, and a segment at the epoch
    sees ``wind_n`` itself (tolerance 1e-9 m/s of airspeed)."""
    names = ["wind_n", "wind_e", "wind_n_rate", "wind_e_rate", "out.pitot_airspeed.gain"]
    jp = JointProblem(three_segments, names)
    t0, t1 = three_segments[0].t[0], three_segments[-1].t[-1]
    assert [p.wind_epoch for p in jp.problems] == [pytest.approx(0.5 * (t0 + t1))] * 3
    x = jp.x_nominal.copy()
    x[:5] = [2.0, -1.0, 0.01, -0.005, 1.1]
    for k, seg in enumerate(three_segments):
        tm = 0.5 * (seg.t[0] + seg.t[-1]) - jp.problems[k].wind_epoch
        one = OutputErrorProblem(seg, estimate=["wind_n", "wind_e", "out.pitot_airspeed.gain"])
        y_const = one.predict(np.array([2.0 + 0.01 * tm, -1.0 - 0.005 * tm, 1.1]))
        y_drift = jp.problems[k].predict(jp.segment_theta(x[None], k)[0])
        a1 = [sl for ch, _, sl in one.output_rows() if ch == "pitot_airspeed"][0]
        a2 = [sl for ch, _, sl in jp.problems[k].output_rows() if ch == "pitot_airspeed"][0]
        assert np.allclose(y_drift[a2], y_const[a1], atol=1e-9)
