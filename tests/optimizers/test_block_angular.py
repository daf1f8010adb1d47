"""The block-angular Jacobian against its dense matrix (tolerances relative, unit 1)."""

import numpy as np
import pytest

from fprlog.optimizers.block_angular import BlockAngularJacobian


def _random(seed: int, K: int = 4, nc: int = 3, nl: int = 2, zero_local: bool = False):
    rng = np.random.default_rng(seed)
    sizes = rng.integers(6, 12, K)
    starts = np.r_[0, np.cumsum(sizes)]
    rows = [slice(int(a), int(b)) for a, b in zip(starts[:-1], starts[1:])]
    blocks = [rng.standard_normal((int(s), nc + nl)) for s in sizes]
    if zero_local:
        blocks[1][:, nc] = 0.0          # a local column without sensitivity
    return BlockAngularJacobian(int(starts[-1]), rows, blocks, nc), rng


def test_dense_form_products_and_norms_agree():
    J, rng = _random(0)
    D = J.toarray()
    x = rng.standard_normal(J.shape[1])
    v = rng.standard_normal(J.shape[0])
    s = rng.uniform(0.5, 2.0, J.shape[1])
    w = rng.uniform(0.5, 2.0, J.shape[0])
    np.testing.assert_allclose(J @ x, D @ x, rtol=1e-12)
    np.testing.assert_allclose(J.T @ v, D.T @ v, rtol=1e-12)
    np.testing.assert_allclose(J.column_norms(), np.linalg.norm(D, axis=0), rtol=1e-12)
    np.testing.assert_allclose((J * s).toarray(), D * s, rtol=1e-12)
    np.testing.assert_allclose(J.scale_rows(w).toarray(), D * w[:, None], rtol=1e-12)
    np.testing.assert_allclose(J.normal_matrix(), D.T @ D, rtol=1e-10, atol=1e-12)
    keep = rng.random(J.shape[0]) > 0.3
    np.testing.assert_allclose(J.take_rows(keep).toarray(), D[keep], rtol=1e-12)
    # a dense block's zeros outside its own local columns
    assert np.all(D[J.rows[0]][:, J.block_columns(1)[J.n_common:]] == 0.0)


@pytest.mark.parametrize("lam", [0.0, 1e-3, 1.0])
def test_damped_step_is_the_dense_least_squares_step(lam):
    J, rng = _random(1)
    D = J.toarray()
    r = rng.standard_normal(J.shape[0])
    d = lam * np.einsum("ij,ij->j", D, D)
    A = np.vstack([D, np.diag(np.sqrt(d))])
    want = np.linalg.lstsq(A, np.concatenate([-r, np.zeros(D.shape[1])]), rcond=None)[0]
    np.testing.assert_allclose(J.solve(r, damping=d), want, rtol=1e-8, atol=1e-10)


def test_held_columns_do_not_move_and_the_rest_is_the_reduced_step():
    J, rng = _random(2)
    D = J.toarray()
    r = rng.standard_normal(J.shape[0])
    free = np.ones(J.shape[1], bool)
    free[[1, J.n_common + 1]] = False             # one common, one local of block 0
    dz = J.solve(r, free=free)
    assert np.all(dz[~free] == 0.0)
    want = np.linalg.lstsq(D[:, free], -r, rcond=None)[0]
    np.testing.assert_allclose(dz[free], want, rtol=1e-8, atol=1e-10)


def test_a_column_without_sensitivity_gets_the_minimum_norm_step():
    J, rng = _random(3, zero_local=True)
    D = J.toarray()
    r = rng.standard_normal(J.shape[0])
    want = np.linalg.lstsq(D, -r, rcond=None)[0]
    np.testing.assert_allclose(J.solve(r), want, rtol=1e-8, atol=1e-10)


def test_mismatched_blocks_are_refused():
    with pytest.raises(ValueError, match="same number of columns"):
        BlockAngularJacobian(4, [slice(0, 2), slice(2, 4)], [np.ones((2, 3)), np.ones((2, 4))],
                             2)
    J, _ = _random(4)
    with pytest.raises(ValueError, match="one factor per column"):
        J * np.ones(3)
