"""The study's test sets as problems, and the problem's contract."""

import numpy as np
import pytest

from fprlog.bench.scenarios import TEST_SETS, THETA1, THETA2, Y1, Y2, study_problem
from fprlog.model.parameters import BIASES, STUDY_RANGES
from fprlog.optimizers.base import Problem


@pytest.mark.parametrize("test_set", sorted(TEST_SETS))
def test_study_sets_zero_residual_at_truth_without_noise(test_set):
    prob, x_true = study_problem(test_set, noise=0.0)
    maneuver, params, outputs = TEST_SETS[test_set]
    assert isinstance(prob, Problem)
    assert prob.param_names == list(params)
    assert prob.output_names == list(outputs)
    assert np.all(prob.residuals(x_true) == 0.0)
    # the study's ~1100 samples at 20 Hz, positions at 1 Hz
    assert prob.segments[0].t.size == 1101
    assert prob.output_slices[0].stop - prob.output_slices[0].start == 56
    # a bias of a tenth of its range is visible
    moved = x_true.copy()
    moved[prob.param_names.index("gyro_bias_x")] += 0.1 * STUDY_RANGES.gyro_bias
    assert np.sqrt(np.mean(prob.residuals(moved) ** 2)) > 1.0


def test_study_sets_choose_parameters_and_outputs_as_published():
    assert TEST_SETS[1][:2] == ("m1", THETA1) and TEST_SETS[5][:2] == ("m3", THETA2)
    assert THETA1 == BIASES and len(THETA2) == 12
    assert len(Y1) == 6 and len(Y2) == 9
    prob, x = study_problem(5)
    lo, hi = prob.bounds
    k = prob.param_names.index("gyro_bias_x")
    assert hi[k] == pytest.approx(np.deg2rad(0.6)) and lo[k] == pytest.approx(-np.deg2rad(0.6))
    assert np.all(x[[i for i, n in enumerate(prob.param_names) if "gain" in n]] == 1.0)


def test_noise_enters_the_inputs_and_is_seeded():
    p1, x = study_problem(4, noise=1.0, seed=5)
    p2, _ = study_problem(4, noise=1.0, seed=5)
    p3, _ = study_problem(4, noise=1.0, seed=6)
    r1, r2, r3 = p1.residuals(x), p2.residuals(x), p3.residuals(x)
    assert np.array_equal(r1, r2) and not np.array_equal(r1, r3)
    assert np.sqrt(np.mean(r1**2)) > 1.0


def test_batch_and_objectives_agree_with_single_runs():
    prob, x = study_problem(5, noise=2.0, seed=1)
    rng = np.random.default_rng(0)
    T = x + rng.uniform(-1, 1, (5, prob.n_params)) * prob.scale
    R = prob.residuals_batch(T)
    for b in range(5):
        np.testing.assert_allclose(R[b], prob.residuals(T[b]), rtol=0, atol=1e-9)
    F = prob.objectives_batch(T)
    assert F.shape == (5, 9)
    np.testing.assert_allclose(F[2], prob.objectives(T[2]), rtol=1e-12)
    r = prob.residuals(T[2])
    assert prob.cost(T[2]) == pytest.approx(0.5 * r @ r)
    np.testing.assert_allclose(F[2] ** 2 @ [s.stop - s.start for s in prob.output_slices],
                               r @ r, rtol=1e-10)


def test_yaw_residual_wraps_around():
    prob, x = study_problem(3, noise=0.0)
    y = prob.measurements()
    s = prob.output_slices[prob.output_names.index("yaw")]
    y[s] += 2 * np.pi
    prob.set_measurements(y)
    np.testing.assert_allclose(prob.residuals(x), 0.0, atol=1e-9)
    y[s] += 0.01
    prob.set_measurements(y)
    assert np.allclose(prob.residuals(x)[s], -0.01 / 0.005)


def test_unknown_set_and_parameter_are_refused():
    with pytest.raises(ValueError, match="test set"):
        study_problem(6)
    prob, _ = study_problem(1)
    with pytest.raises(KeyError, match="unknown parameter"):
        prob.set_free(["gyro_bias_q"])
    with pytest.raises(ValueError, match="entries"):
        prob.residuals(np.zeros(3))
