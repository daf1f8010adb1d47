"""Standard least-squares test problems with known minima, as :class:`FunctionProblem`.

- Rosenbrock (1960) in least-squares form, Moré, Garbow & Hillstrom (1981) problem 1.
- Powell's singular function, Moré, Garbow & Hillstrom problem 13: the Jacobian is
  singular at the minimiser, so Newton-type methods converge only linearly.
- A bounded exponential fit ``y = a exp(-b t) + c`` whose unconstrained optimum
  lies outside the box, so the upper bound on ``b`` is active at the solution.
"""

from __future__ import annotations

import numpy as np

from fprlog.optimizers.problems import FunctionProblem

__all__ = ["rosenbrock", "powell_singular", "bounded_exponential_fit", "TEST_PROBLEMS"]


def rosenbrock() -> FunctionProblem:
    """``r = [10 (x2 - x1^2), 1 - x1]``; minimum 0 at (1, 1); start (-1.2, 1)."""
    def res(x):
        return np.array([10.0 * (x[1] - x[0] ** 2), 1.0 - x[0]])

    def jac(x):
        return np.array([[-20.0 * x[0], 10.0], [-1.0, 0.0]])

    p = FunctionProblem(res, 2, jacobian=jac, x_true=[1.0, 1.0], name="rosenbrock")
    p.x0 = np.array([-1.2, 1.0])
    return p


def powell_singular() -> FunctionProblem:
    """Powell's singular function; minimum 0 at the origin; start (3, -1, 0, 1)."""
    r5, r10 = np.sqrt(5.0), np.sqrt(10.0)

    def res(x):
        return np.array([x[0] + 10 * x[1], r5 * (x[2] - x[3]), (x[1] - 2 * x[2]) ** 2,
                         r10 * (x[0] - x[3]) ** 2])

    def jac(x):
        a, b = 2 * (x[1] - 2 * x[2]), 2 * r10 * (x[0] - x[3])
        return np.array([[1.0, 10.0, 0.0, 0.0], [0.0, 0.0, r5, -r5],
                         [0.0, a, -2 * a, 0.0], [b, 0.0, 0.0, -b]])

    p = FunctionProblem(res, 4, jacobian=jac, x_true=np.zeros(4), name="powell-singular")
    p.x0 = np.array([3.0, -1.0, 0.0, 1.0])
    return p


def bounded_exponential_fit(n_objectives: int = 1) -> FunctionProblem:
    """Fit ``a exp(-b t) + c`` to noise-free data from (2, 1.5, 0.5) with ``b <= 1``.

    The solution has ``b = 1`` on its bound and ``(a, c)`` from the linear least
    squares fit at ``b = 1`` (exact, since the model is linear in ``a`` and ``c``).
    Bounds ``a in [0, 5]``, ``b in [0.1, 1]``, ``c in [-1, 2]``; start (1, 0.3, 0).

    Parameters
    ----------
    n_objectives : int
        The 41 samples are split into this many consecutive groups, one RMSE
        objective each (for multi-objective methods).
    """
    t = np.linspace(0.0, 4.0, 41)
    y = 2.0 * np.exp(-1.5 * t) + 0.5

    def res(x):
        return x[0] * np.exp(-x[1] * t) + x[2] - y

    def jac(x):
        e = np.exp(-x[1] * t)
        return np.column_stack([e, -x[0] * t * e, np.ones_like(t)])

    b_star = 1.0
    basis = np.column_stack([np.exp(-b_star * t), np.ones_like(t)])
    a_star, c_star = np.linalg.lstsq(basis, y, rcond=None)[0]
    edges = np.linspace(0, t.size, n_objectives + 1).round().astype(int)
    slices = [slice(a, b) for a, b in zip(edges[:-1], edges[1:])] if n_objectives > 1 else None
    p = FunctionProblem(res, 3, bounds=([0.0, 0.1, -1.0], [5.0, 1.0, 2.0]), jacobian=jac,
                        output_slices=slices, x_true=[a_star, b_star, c_star],
                        name="bounded-exponential-fit")
    p.x0 = np.array([1.0, 0.3, 0.0])
    return p


#: name -> factory of a fresh problem (each has ``x0`` and ``x_true``)
TEST_PROBLEMS = {"rosenbrock": rosenbrock, "powell-singular": powell_singular,
                 "bounded-exponential-fit": bounded_exponential_fit}
