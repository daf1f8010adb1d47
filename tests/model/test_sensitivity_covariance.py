"""fprlog.model.uncertainty.sensitivity_covariance against the dense S^T C S."""

from __future__ import annotations

import numpy as np

from fprlog.model.uncertainty import MarkovError, sensitivity_covariance


def test_matches_the_dense_covariance():
    rng = np.random.default_rng(0)
    m, p = 40, 3
    S = rng.standard_normal((m, p))
    t = np.sort(rng.uniform(0, 20, 25))
    rows = rng.choice(m, 25, replace=False)
    sig = rng.uniform(0.5, 2.0, 25)
    white = rng.uniform(0.1, 1.0, m)
    C = np.diag(white)
    C[np.ix_(rows, rows)] += np.outer(sig, sig) * np.exp(-np.abs(t[:, None] - t[None, :]) / 3.0)
    got = sensitivity_covariance(S, [MarkovError(rows, t, sig, 3.0)], white)
    np.testing.assert_allclose(got, S.T @ C @ S, rtol=1e-10)
