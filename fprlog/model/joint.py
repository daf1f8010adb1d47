"""Joint output-error estimation over several segments, with a robust (Huber) reweighting.

:class:`JointProblem` fits the sensor parameters common to every segment and one
initial state per segment. It wraps one :class:`fprlog.model.problem.OutputErrorProblem`
per segment. Segment ``k``'s residuals depend only on the common parameters and on
its own initial states and attitude offsets, so the Jacobian is block angular
(:class:`fprlog.optimizers.block_angular.BlockAngularJacobian`): each block costs
``2 (n_common + n_local) + 1`` simulations of that segment alone (central differences)
instead of ``2 (n_common + n_local K) + 1`` of the whole flight, and is stored alone (memory
O(m), not O(m K)). The built-in least-squares methods solve their steps on the blocks
and :func:`joint_covariance` eliminates the local parameters segment by segment
(:func:`common_system`), so a fit and its uncertainty cost time linear in the number
of segments. It satisfies the optimizer contract of
:class:`fprlog.optimizers.base.Problem`, so any registered optimizer can fit it
(methods that need the dense Jacobian get it from :meth:`JointProblem.jacobian`).

Robustness (:func:`robust_fit`): iteratively reweighted least squares with
Huber's weights on the residuals normalised by each output's robust scale
(Huber, *Robust Statistics*, 1981; Holland & Welsch, Commun. Statist. A6(9),
1977). After each fit, every output channel of every segment gets its noise
level re-estimated as 1.4826 x the median absolute residual (the
maximum-likelihood noise update of output-error practice, Klein & Morelli 2006
sec. 6.2, in its robust form), samples beyond ``k`` scale units are
down-weighted by ``k / |z|`` and samples beyond ``reject`` units (GPS glitches)
get weight 0 and are counted.

Counting: ``nfev`` counts whole-flight simulations, as the output-error problem
does: a residual evaluation is one; a Jacobian costs ``n_common + 9`` (each
segment simulated that many times).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np

from fprlog.model.parameters import state_names
from fprlog.model.problem import IMU_REPLAYS, BatchedMethods, OutputErrorProblem
from fprlog.model.segment import Segment
from fprlog.model.uncertainty import (Covariance, ErrorModel, LocalSpace, MarkovError,
                                      parameter_covariance)
from fprlog.optimizers.block_angular import BlockAngularJacobian

__all__ = ["JointProblem", "RobustFit", "robust_fit", "huber_weights", "project_out",
           "common_system", "common_covariance", "joint_covariance", "estimate_sensitivity",
           "output_errors",
           "HUBER_K", "REJECT_Z"]

_logger = logging.getLogger(__name__)

#: Huber's tuning constant (95 % efficiency at the normal distribution)
HUBER_K = 1.345
#: residuals beyond this many robust scale units are rejected as outliers
REJECT_Z = 6.0
#: relative cost change at which the first robust round (prior weights) stops
FIRST_ROUND_FTOL = 1e-3
_STATES = state_names(True)


class JointProblem(BatchedMethods):
    """Common sensor parameters and per-segment initial states of several segments.

    Parameters
    ----------
    segments : sequence of fprlog.model.segment.Segment
        The windows fitted together (navigation form).
    common : sequence of str
        Free parameters shared by all segments (IMU parameters, ``gps_time_offset``,
        ``wind_n|e|d`` and the drift ``wind_n_rate``, ``wind_e_rate`` about the middle of
        the flight the segments span, output gains/biases).
    fixed : dict of str -> float, optional
        Values for common parameters that are not free (default: their nominal).
    time_offset_max : float
        Bound (s) of ``gps_time_offset`` when it is free.
    ranges : str
        Instrument-range preset of the IMU bounds (see :mod:`fprlog.model.parameters`).
    problems : list of OutputErrorProblem, optional
        Already built per-segment problems to reuse (internal: :meth:`with_common`).
    priors : dict of str -> float, optional
        Prior 1-sigma (the parameter's unit) of local parameters (named as in
        ``local``, e.g. ``out.yaw.bias``), about their nominal value: each segment gets
        one pseudo-measurement row per prior, ``(theta - nominal) / sigma``, after its
        data rows (Bayesian a-priori weighting, Maine & Iliff, NASA RP-1168, 1986,
        sec. 5.4). A logged-attitude offset and the initial attitude are only
        determined together in a segment without the manoeuvres that make them
        observable (a straight segment leaves the heading to the logged yaw alone):
        without a prior that pair is a flat valley the fit wanders along to the bounds.
        Prior rows belong to no output slice, keep weight 1 and are marked in
        ``prior_rows``.
    nominal : dict of str -> float, optional
        Nominal values (and the centre of the bounds) of common parameters other than the
        defaults (:class:`fprlog.model.problem.OutputErrorProblem`): the configured GPS
        lever arm ``gps_lever_x|y|z``.
    central_steps : bool
        The Jacobian the optimizer's steps use (:meth:`jacobian_blocks`,
        :meth:`jacobian`): central differences (default, 1e-8 of a column or better where
        the column is not weak), or forward differences at half the cost (about 1e-6). The covariance
        (:meth:`weighted_system`) always uses central differences.

    Attributes
    ----------
    param_names : list of str
        ``common`` then ``seg<k>.<state>`` for each segment.
    n_params, bounds, x_nominal, scale
        As the optimizer contract asks.
    output_names, output_slices : list
        One per (segment, channel), named ``seg<k>.<channel>``.
    valid : ndarray of bool (m,)
        Rows that hold a measurement.
    row_weight : ndarray (m,)
        Robust weights multiplying the residuals (1 to start).
    nfev, njev : int
        Whole-flight simulations and Jacobians so far.
    """

    def __init__(self, segments: Sequence[Segment], common: Sequence[str], *,
                 local: Sequence[str] = (), fixed: dict[str, float] | None = None,
                 time_offset_max: float = 0.5, ranges: str = "mems",
                 problems: list[OutputErrorProblem] | None = None,
                 priors: dict[str, float] | None = None,
                 central_steps: bool = False,
                 nominal: dict[str, float] | None = None) -> None:
        self.common = list(common)
        self.central_steps = bool(central_steps)
        self.priors = dict(priors or {})
        unknown = [n for n in self.priors if n not in local]
        if unknown:
            raise ValueError(f"priors on parameters that are not local: {', '.join(unknown)}")
        self.local = [f"seg0.{s}" for s in _STATES] + list(local)
        self.fixed = dict(fixed or {})
        self.time_offset_max, self.ranges = float(time_offset_max), ranges
        seg_free = self.common + self.local
        if problems is None:
            estimate = seg_free + (["gps_time_offset"] if "gps_time_offset" not in seg_free
                                   else [])
            # one wind epoch for all segments: the middle of the flight they span
            epoch = (0.5 * (min(float(g.t[0]) for g in segments)
                            + max(float(g.t[-1]) for g in segments)) if segments else 0.0)
            problems = [OutputErrorProblem(seg, estimate=estimate, ranges=ranges,
                                           time_offset_max=time_offset_max, wind_epoch=epoch,
                                           nominal=nominal)
                        for seg in segments]
        self.problems = [p.with_free(seg_free, self.fixed) for p in problems]
        self._layout()
        self.row_weight = np.ones(self.n_residuals)
        self._jac_cache: dict[bool, tuple[bytes, np.ndarray, BlockAngularJacobian]] = {}
        self._errors: tuple[tuple, np.ndarray | None, dict] | None = None
        self.nfev = 0
        self.njev = 0

    def _layout(self) -> None:
        nc, nl = len(self.common), len(self.local)
        self.n_common, self.n_local = nc, nl
        self.param_names = list(self.common)
        lo, hi, x0, sc, units = [], [], [], [], []
        self.output_names, self.output_slices, self._rows = [], [], []
        local_names = [n[5:] if n.startswith("seg0.") else n for n in self.local]
        self._prior_idx = np.array([local_names.index(n) for n in self.priors], dtype=np.int64)
        self._prior_inv = np.array([1.0 / float(v) for v in self.priors.values()])
        n_prior = self._prior_idx.size
        prior_rows = []
        row = 0
        for k, p in enumerate(self.problems):
            self.param_names += [_local_name(n, k) for n in self.local]
            sel = (list(range(nc)) if k == 0 else []) + list(range(nc, nc + nl))
            lo += list(p.bounds[0][sel]); hi += list(p.bounds[1][sel])
            x0 += list(p.x_nominal[sel]); sc += list(p.scale[sel])
            units += [p.units[i] for i in sel]
            self._rows.append(slice(row, row + p.n_residuals + n_prior))
            for name, s in zip(p.output_names, p.output_slices):
                self.output_names.append(f"seg{k}.{name}")
                self.output_slices.append(slice(row + s.start, row + s.stop))
            prior_rows.append(np.r_[np.zeros(p.n_residuals, bool), np.ones(n_prior, bool)])
            row += p.n_residuals + n_prior
        self.n_residuals = row
        self.prior_rows = (np.concatenate(prior_rows) if prior_rows
                           else np.zeros(0, bool))
        self.n_params = len(self.param_names)
        self.bounds = (np.array(lo), np.array(hi))
        self.x_nominal = np.array(x0)
        self.scale = np.array(sc)
        self.units = units
        self.valid = (np.concatenate([np.r_[p.valid, np.ones(n_prior, bool)]
                                      for p in self.problems]) if self.problems
                      else np.zeros(0, bool))
        self.channels = [n.split(".", 1)[1] for n in self.output_names]

    def _prior_residuals(self, thetas: np.ndarray, k: int) -> np.ndarray:
        """Segment ``k``'s prior rows (B, n_prior) for parameter vectors ``thetas``."""
        cols = self.n_common + self.n_local * k + self._prior_idx
        return (thetas[:, cols] - self.x_nominal[cols]) * self._prior_inv

    def row_times(self) -> np.ndarray:
        """Measurement time (s, before any GPS time offset) of each residual row; NaN on
        the prior rows."""
        parts = []
        for p in self.problems:
            parts.append(p.row_times())
            parts.append(np.full(self._prior_idx.size, np.nan))
        return np.concatenate(parts) if parts else np.zeros(0)

    def sigmas(self) -> np.ndarray:
        """Noise sigma of each row (inf where not used), the prior rows' their prior's."""
        parts = []
        for p in self.problems:
            parts.append(p.sigmas())
            parts.append(1.0 / self._prior_inv)
        return np.concatenate(parts) if parts else np.zeros(0)

    # ----------------------------------------------------------- the contract
    def segment_theta(self, thetas: np.ndarray, k: int) -> np.ndarray:
        """Rows of ``thetas`` (B, n_params) cut to segment ``k``'s problem: the common
        parameters, then its own local ones (B, n_common + n_local)."""
        nc, nl = self.n_common, self.n_local
        return np.hstack([thetas[:, :nc], thetas[:, nc + nl * k: nc + nl * (k + 1)]])

    def _check(self, thetas) -> np.ndarray:
        thetas = np.atleast_2d(np.asarray(thetas, dtype=np.float64))
        if thetas.shape[1] != self.n_params:
            raise ValueError(f"parameter vectors have {thetas.shape[1]} entries, "
                             f"the problem has {self.n_params}")
        return thetas

    def raw_residuals_batch(self, thetas: np.ndarray) -> np.ndarray:
        """Weighted residuals before the robust weights, shape (B, m); counts B simulations."""
        thetas = self._check(thetas)
        self.nfev += thetas.shape[0]
        parts = []
        for k, p in enumerate(self.problems):
            parts.append(p.residuals_batch(self.segment_theta(thetas, k)))
            if self._prior_idx.size:
                parts.append(self._prior_residuals(thetas, k))
        return np.hstack(parts)

    def residuals_batch(self, thetas: np.ndarray) -> np.ndarray:
        """Robustly weighted residuals of many vectors, shape (B, m); counts B simulations."""
        return self.raw_residuals_batch(thetas) * self.row_weight

    def _rmse(self, R: np.ndarray) -> np.ndarray:
        out = np.empty((R.shape[0], len(self.output_slices)))
        for j, s in enumerate(self.output_slices):
            n = max(int(np.count_nonzero(self.valid[s] & (self.row_weight[s] > 0))), 1)
            out[:, j] = np.sqrt((R[:, s] ** 2).sum(axis=1) / n)
        return out

    @property
    def n_objectives(self) -> int:
        """One objective per (segment, channel)."""
        return len(self.output_slices)

    def raw_residuals_and_blocks(self, theta: np.ndarray, *, central: bool = True
                                 ) -> tuple[np.ndarray, BlockAngularJacobian]:
        """Residuals and Jacobian before the robust weights, as its blocks.

        Segment ``k``'s rows depend on the common parameters and its own local ones
        only: its block is that segment problem's Jacobian
        (:meth:`fprlog.model.problem.OutputErrorProblem.residuals_and_jacobian`, by
        central or forward differences;
        :class:`fprlog.optimizers.block_angular.BlockAngularJacobian`). Counts
        ``2 (n_common + n_local) + 1`` simulations of the flight (``n_common + n_local + 1``
        with forward differences) and one Jacobian.
        """
        theta = self._check(theta)
        key = theta.tobytes()
        cached = self._jac_cache.get(central)
        if cached is None or cached[0] != key:
            r = np.empty(self.n_residuals)
            blocks = []
            n_prior = self._prior_idx.size
            for k, p in enumerate(self.problems):
                rk, Jk = p.residuals_and_jacobian(self.segment_theta(theta, k)[0], central=central)
                if n_prior:
                    rk = np.r_[rk, self._prior_residuals(theta, k)[0]]
                    Jp = np.zeros((n_prior, Jk.shape[1]))
                    Jp[np.arange(n_prior), self.n_common + self._prior_idx] = self._prior_inv
                    Jk = np.vstack([Jk, Jp])
                r[self._rows[k]] = rk
                blocks.append(Jk)
            self.nfev += (2 if central else 1) * (self.n_common + self.n_local) + 1
            self.njev += 1
            cached = (key, r, BlockAngularJacobian(self.n_residuals, self._rows, blocks,
                                                   self.n_common))
            self._jac_cache[central] = cached
        return cached[1].copy(), cached[2]

    def raw_residuals_and_jacobian(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`raw_residuals_and_blocks` (central differences), the Jacobian dense, (m, n)."""
        r, J = self.raw_residuals_and_blocks(theta)
        return r, J.toarray()

    def jacobian_blocks(self, theta: np.ndarray) -> BlockAngularJacobian:
        """d residuals / d theta (robust weights applied), as its blocks, for the
        optimizer's steps (``central_steps``)."""
        _, J = self.raw_residuals_and_blocks(theta, central=self.central_steps)
        return J.scale_rows(self.row_weight)

    def jacobian(self, theta: np.ndarray) -> np.ndarray:
        """:meth:`jacobian_blocks` dense, shape (m, n)."""
        return self.jacobian_blocks(theta).toarray()

    # ------------------------------------------------------------- helpers
    def with_common(self, common: Sequence[str], fixed: dict[str, float]) -> "JointProblem":
        """A problem on the same data with another free common set (others held at ``fixed``)."""
        local = [n for n in self.local if not n.startswith("seg0.")]
        new = JointProblem([], common, local=local, fixed={**self.fixed, **fixed},
                           time_offset_max=self.time_offset_max, ranges=self.ranges,
                           problems=self.problems, priors=self.priors,
                           central_steps=self.central_steps)
        new.row_weight = self.row_weight.copy()
        new._errors = self._errors
        return new

    def local_values(self, theta: np.ndarray) -> np.ndarray:
        """The (K, n_local) per-segment values of ``theta``."""
        return np.asarray(theta[self.n_common:], float).reshape(-1, self.n_local)

    def full_parameters(self, theta: np.ndarray) -> dict[str, float]:
        """Every common parameter's value (free from ``theta``, others nominal or fixed)."""
        out = self.problems[0].full_parameters(self.segment_theta(np.atleast_2d(theta), 0)[0])
        return {k: v for k, v in out.items() if not k.startswith("seg")}

    def used_rows(self) -> tuple[np.ndarray, list[slice]]:
        """Rows that hold a measurement (or a prior) and a non-zero robust weight, and the
        output slices compressed to them."""
        use = self.valid & (self.row_weight > 0)
        new = np.cumsum(use)
        slices = []
        for s in self.output_slices:
            start = int(new[s.start - 1]) if s.start > 0 else 0
            slices.append(slice(start, start + int(np.count_nonzero(use[s]))))
        return use, slices

    def weighted_system(self, theta: np.ndarray
                        ) -> tuple[BlockAngularJacobian, np.ndarray, list[slice]]:
        """(J, r, slices) on the used rows (:meth:`used_rows`), robust weights applied."""
        r, J = self.raw_residuals_and_blocks(theta)
        use, slices = self.used_rows()
        w = self.row_weight
        return J.scale_rows(w).take_rows(use), r[use] * w[use], slices

    def error_model(self, theta: np.ndarray, *, imu_sigma: np.ndarray | None = None,
                    replays: int = IMU_REPLAYS, seed: int = 0, reuse: bool = False
                    ) -> ErrorModel:
        """The errors the residuals cannot show, over all segments, on the used rows.

        Each segment problem's :meth:`fprlog.model.problem.OutputErrorProblem.error_model`
        (IMU-noise replays, Gauss-Markov attitude and GPS errors), put on the rows
        of :meth:`weighted_system` with the robust weights applied. Replay ``k`` of
        every segment forms replay ``k`` of the flight (independent noise per
        segment: seed ``seed + segment``); the Gauss-Markov error of a channel spans
        all segments, correlated by the time between them.

        Parameters
        ----------
        theta : ndarray (n_params,)
        imu_sigma : ndarray (6,), optional
            Gyro (rad/s) and accelerometer (m/s^2) white-noise sigma per sample;
            default: each segment's own estimate.
        replays : int
            IMU-noise replays (0: no process-noise part).
        seed : int
        reuse : bool
            Take the replays and slow errors of an earlier call with the same
            ``imu_sigma``, ``replays`` and ``seed`` (on this problem or on the one it was
            made from by :meth:`with_common`), made at that call's ``theta``, under the
            current robust weights: the refits of the identifiability rounds move the
            estimate by a fraction of its sigma, and the replays are most of the cost.

        Returns
        -------
        ErrorModel
        """
        theta = self._check(theta)
        w = self.row_weight
        use, _ = self.used_rows()
        new_row = np.cumsum(use) - 1
        key = (None if imu_sigma is None else np.asarray(imu_sigma, float).tobytes(),
               int(replays), int(seed))
        if reuse and self._errors is not None and self._errors[0] == key:
            process, pieces = self._errors[1], self._errors[2]
        else:
            process = np.zeros((replays, self.n_residuals)) if replays > 0 else None
            pieces = {}
            for k, p in enumerate(self.problems):
                em = p.error_model(self.segment_theta(theta, k)[0], replays=replays,
                                   imu_sigma=imu_sigma, seed=seed + k)
                rows = self._rows[k].start + np.flatnonzero(p.valid)
                if process is not None:
                    process[:, rows] = em.process
                for mk in em.markov:
                    pieces.setdefault((mk.name, mk.tau), []).append(
                        (rows[mk.rows], np.asarray(mk.time, float), np.asarray(mk.sigma, float)))
            self.nfev += replays + 1 if replays > 0 else 0
            self._errors = (key, process, pieces)
        markov = []
        for (name, tau), parts in pieces.items():
            rows = np.concatenate([q[0] for q in parts])
            keep = use[rows]
            rows = rows[keep]
            markov.append(MarkovError(new_row[rows], np.concatenate([q[1] for q in parts])[keep],
                                      np.concatenate([q[2] for q in parts])[keep] * w[rows],
                                      tau, name))
        if process is not None:
            process = process[:, use] * w[use]
        return ErrorModel(process, markov)


def project_out(J: np.ndarray, keep: np.ndarray) -> np.ndarray:
    """Columns ``keep`` of J with the span of the other columns projected out.

    For least squares the error of the kept parameters is
    ``(Jp^T Jp)^-1 Jp^T e`` with ``Jp`` this projection (the Schur complement):
    their marginal covariance, sandwich or not, follows from ``Jp`` alone. The
    projection uses the (column-scaled) normal equations of the other columns,
    which are few and well conditioned once scaled.
    """
    other = J[:, ~keep]
    A = J[:, keep]
    if other.shape[1] == 0:
        return A
    norms = np.linalg.norm(other, axis=0)
    other = other[:, norms > 0] / norms[norms > 0]
    G = other.T @ other
    coef = np.linalg.pinv(G, rcond=1e-12, hermitian=True) @ (other.T @ A)
    return A - other @ coef


def common_system(problem: JointProblem, theta: np.ndarray, keep: Sequence[str] | None = None
                  ) -> tuple[np.ndarray, np.ndarray, list[slice], LocalSpace]:
    """The common parameters' Jacobian with every segment's local parameters projected out.

    On the used rows (:meth:`JointProblem.weighted_system`), each segment's common
    columns ``C_k`` become ``(I - Q_k Q_k^T) C_k``, ``Q_k`` an orthonormal basis of its
    local columns ``L_k`` (from their SVD, columns scaled to unit norm, rank cut at
    1e-10). For least squares this is exact: the common parameters' error, their
    covariance (white, sandwich or modelled) and the hat matrix follow from the
    projected columns and the bases (the Schur complement on the block-angular normal
    equations, :func:`project_out`), at O(segments) cost.

    Parameters
    ----------
    problem : JointProblem
    theta : ndarray (n_params,)
    keep : sequence of str, optional
        Common parameters to keep; the other common ones are projected out as well
        (:func:`project_out`). Default: every common parameter.

    Returns
    -------
    (Jp, r, slices, local)
        ``Jp`` (m_used, n_keep) in the order of ``problem.common``, the weighted
        residuals, the output slices and the segments' bases
        (:class:`fprlog.model.uncertainty.LocalSpace`; with ``keep``, its ``extra_rank``
        counts the common columns projected out).
    """
    key = (np.asarray(theta, float).tobytes(), problem.row_weight.tobytes())
    cached = getattr(problem, "_common_cache", None)
    if cached is not None and cached[0] == key:
        Jp, r, slices, rows, basis = cached[1]
        Jp, r = Jp.copy(), r.copy()
    else:
        J, r, slices = problem.weighted_system(theta)
        nc = J.n_common
        basis, pieces = [], []
        for b in J.blocks:
            C, L = b[:, :nc], b[:, nc:]
            norms = np.linalg.norm(L, axis=0)
            L = L[:, norms > 0] / norms[norms > 0]
            if L.shape[1]:
                U, sv, _ = np.linalg.svd(L, full_matrices=False)
                U = U[:, sv > 1e-10 * sv[0]] if sv.size and sv[0] > 0 else U[:, :0]
            else:
                U = L
            basis.append(U)
            pieces.append(C - U @ (U.T @ C))
        Jp = np.vstack(pieces) if pieces else np.zeros((0, nc))
        rows = list(J.rows)
        # the identifiability screen and the covariance of one round ask for the same
        # system: the segments' SVDs are done once per estimate and robust weights
        problem._common_cache = (key, (Jp.copy(), r.copy(), slices, rows, basis))
    extra = 0
    if keep is not None:
        mask = np.array([n in set(keep) for n in problem.common], bool)
        Jp = project_out(Jp, mask)
        extra = int(np.count_nonzero(~mask))
    return Jp, r, slices, LocalSpace(list(rows), basis, extra)


def _same_errors(a: ErrorModel | None, b: ErrorModel | None) -> bool:
    """Whether two error models hold the same numbers (same object, or equal arrays)."""
    if a is b:
        return True
    if a is None or b is None or (a.process is None) != (b.process is None):
        return False
    if a.process is not None and not np.array_equal(a.process, b.process):
        return False
    return len(a.markov) == len(b.markov) and all(
        p.name == q.name and p.tau == q.tau and np.array_equal(p.rows, q.rows)
        and np.array_equal(p.time, q.time) and np.array_equal(p.sigma, q.sigma)
        for p, q in zip(a.markov, b.markov))


def common_covariance(problem: JointProblem, theta: np.ndarray, errors: ErrorModel | None, *,
                      seed: int = 0) -> tuple[Covariance, np.ndarray, list[slice]]:
    """:func:`fprlog.model.uncertainty.parameter_covariance` of :func:`common_system`.

    Every common column scaled to unit norm (the covariance is of the scaled
    parameters), with the error model ``errors`` (None: the coloured-residual
    covariance). The last result is kept on ``problem``: the identifiability round that
    settles the free set and the coloured-noise bound after it
    (:func:`fprlog.model.whitening.noise_model`) ask for the same one.

    Returns
    -------
    (Covariance, ndarray, list of slice)
        The covariance, the column norms and the output slices of the used rows.
    """
    J, r, slices, local = common_system(problem, theta)
    key = (np.asarray(theta, float).tobytes(), problem.row_weight.tobytes(), int(seed))
    cached = getattr(problem, "_covariance_cache", None)
    if cached is not None and cached[0] == key and _same_errors(cached[1], errors):
        return cached[2], cached[3].copy(), slices
    norms = np.linalg.norm(J, axis=0)
    norms[norms == 0] = 1.0
    cov = parameter_covariance(J / norms, r, slices, errors=errors, seed=seed, local=local)
    problem._covariance_cache = (key, errors, cov, norms.copy())
    return cov, norms, slices


def joint_covariance(problem: JointProblem, theta: np.ndarray, names: Sequence[str], *,
                     errors: ErrorModel | bool = True, imu_sigma: np.ndarray | None = None,
                     replays: int = IMU_REPLAYS, seed: int = 0) -> Covariance:
    """Covariance of the common parameters ``names`` with every other parameter free.

    :func:`fprlog.model.uncertainty.parameter_covariance` on the common columns with
    the segments' local ones projected out (:func:`common_system`; exact, and linear
    in the number of segments), columns scaled to unit norm for the inversion (so that
    sensor gains and biases of very different sizes do not spoil it), restricted to
    ``names``. With ``errors`` (default: :meth:`JointProblem.error_model` with
    ``imu_sigma``, ``replays``, ``seed``) the covariance is that of the IMU process
    noise, of the slow attitude and GPS errors and of the white noise left in the
    residuals (``components`` ``process``, ``markov``, ``white``); with
    ``errors=False``, the coloured-residual (Morelli-Klein) covariance.

    Returns
    -------
    Covariance
        Of ``names`` in the order they appear in ``problem.common``.

    Raises
    ------
    ValueError
        A name that is not a free common parameter.
    """
    bad = [n for n in names if n not in problem.common]
    if bad:
        raise ValueError(f"not free common parameters: {', '.join(bad)}")
    if errors is True:
        errors = problem.error_model(theta, imu_sigma=imu_sigma, replays=replays, seed=seed)
    full, norms, _ = common_covariance(problem, theta,
                                       errors if isinstance(errors, ErrorModel) else None,
                                       seed=seed)
    keep = np.flatnonzero([n in set(names) for n in problem.common])
    inv = 1.0 / norms[keep]
    outer = np.outer(inv, inv)

    def sub(a: np.ndarray) -> np.ndarray:
        return a[np.ix_(keep, keep)] * outer

    return Covariance(sub(full.cov), sub(full.cov_white),
                      full.fisher[np.ix_(keep, keep)] / outer, full.sigma[keep] * inv,
                      full.sigma_white[keep] * inv, full.correlation[np.ix_(keep, keep)],
                      full.lags, full.residual_var,
                      {k: sub(v) for k, v in full.components.items()}, full.white_var,
                      full.markov_levels)


def estimate_sensitivity(problem: JointProblem, theta: np.ndarray, names: Sequence[str]
                         ) -> np.ndarray:
    """How an error on each measurement moves the estimate of the common parameters ``names``.

    At a least-squares optimum a small error ``e`` on the normalised residuals (before the
    robust weights, on the rows that hold a measurement or a prior, ``problem.valid``)
    moves the estimate by the Gauss-Newton step ``d theta = -S^T e``, with every other
    parameter free (the segments' local ones eliminated, :func:`common_system`)::

        S = W J_p (J_p^T J_p)^-1      (rows not used: zero)

    On every residual row (``problem.n_residuals``), so that two problems over the same
    windows and measurements share the row space even where one of them cannot use a row
    (a measurement past its last IMU sample).

    ``W`` the robust row weights. Two estimates fitted to the same measurements (two IMUs
    against one flight) share ``e``, and the covariance of their difference is
    ``(S_1 - S_0)^T C (S_1 - S_0)`` (:func:`fprlog.model.uncertainty.sensitivity_covariance`).

    Returns
    -------
    ndarray (n_residuals, len(names))
        Parameter units per unit normalised error, in the order of ``names``.
    """
    J, _, _, _ = common_system(problem, theta)
    norms = np.linalg.norm(J, axis=0)
    norms[norms == 0] = 1.0
    Jn = J / norms
    G = (Jn @ np.linalg.pinv(Jn.T @ Jn, rcond=1e-12, hermitian=True)) / norms
    use, _ = problem.used_rows()
    cols = [problem.common.index(n) for n in names]
    S = np.zeros((problem.n_residuals, len(cols)))
    S[use] = G[:, cols] * problem.row_weight[use][:, None]
    return S


def output_errors(problem: JointProblem, theta: np.ndarray) -> list[MarkovError]:
    """The slow Gauss-Markov output errors of :meth:`JointProblem.error_model` in normalised
    residual units (no robust weights), their rows indexing every residual row (the row
    space of :func:`estimate_sensitivity`); the problem's cached error model is left as it
    was."""
    saved, weights = problem._errors, problem.row_weight
    try:
        problem.row_weight = problem.valid.astype(float)
        markov = problem.error_model(theta, replays=0).markov
    finally:
        problem._errors, problem.row_weight = saved, weights
    full = np.flatnonzero(problem.valid)
    return [MarkovError(full[mk.rows], mk.time, mk.sigma, mk.tau, mk.name) for mk in markov]


@dataclass
class RobustFit:
    """The result of :func:`robust_fit`.

    Attributes
    ----------
    x : ndarray
        Estimate (the problem's parameter vector).
    results : list of OptimizeResult
        One per reweighting round.
    rejected : dict of str -> int
        Samples rejected as outliers per channel (summed over segments).
    downweighted : int
        Samples with a Huber weight strictly between 0 and 1.
    scale : dict of str -> float
        Robust noise level per output (channel unit, each segment's channel).
    rounds : int
    """

    x: np.ndarray
    results: list[Any]
    rejected: dict[str, int]
    downweighted: int
    scale: dict[str, float]
    rounds: int
    nfev: int = 0
    elapsed_s: float = 0.0
    messages: list[str] = field(default_factory=list)


def _scales_per_row(problem: JointProblem, scales: dict[str, float]) -> np.ndarray:
    out = np.ones(problem.n_residuals)
    for name, s in zip(problem.output_names, problem.output_slices):
        out[s] = scales.get(name, 1.0)
    return out


def _local_name(name: str, k: int) -> str:
    return f"seg{k}.{name[5:]}" if name.startswith("seg0.") else f"seg{k}.{name}"


def _robust_scale(z: np.ndarray) -> float:
    med = np.median(np.abs(z - np.median(z)))
    s = 1.4826 * med
    return float(s) if s > 0 else float(np.sqrt(np.mean(z * z)) or 1.0)


def huber_weights(problem: JointProblem, theta: np.ndarray, *, k: float = HUBER_K,
                  reject: float = REJECT_Z) -> tuple[np.ndarray, dict[str, float]]:
    """Row weights: 1 / robust scale of each output slice, times Huber's weight.

    Returns the weights and each slice's robust scale in the weighted-residual
    unit (a factor on the slice's prior sigma).
    """
    r = problem.raw_residuals_batch(np.asarray(theta, float)[None, :])[0]
    w = np.where(problem.prior_rows, 1.0, 0.0)
    scales = {}
    for name, s in zip(problem.output_names, problem.output_slices):
        ok = problem.valid[s]
        rs = r[s][ok]
        if rs.size < 3:
            continue
        sc = _robust_scale(rs)
        z = np.abs(r[s]) / sc
        hw = np.where(z <= k, 1.0, k / np.maximum(z, 1e-300))
        hw[z > reject] = 0.0
        w[s] = np.where(ok, hw / sc, 0.0)
        scales[name] = sc
    return w, scales


def robust_fit(problem: JointProblem, x0: np.ndarray, *, method: str,
               rng: np.random.Generator | int | None = None,
               options: dict[str, Any] | None = None, rounds: int = 3,
               k: float = HUBER_K, reject: float = REJECT_Z, tol: float = 0.05,
               first_ftol: float | None = FIRST_ROUND_FTOL,
               callback: Callable[[int], Any] | None = None) -> RobustFit:
    """Fit by iteratively reweighted least squares with Huber weights.

    Parameters
    ----------
    problem : JointProblem
        Its ``row_weight`` is updated in place.
    x0 : ndarray
        Starting point.
    method : str
        Optimizer name (:func:`fprlog.optimizers.available`).
    rng, options
        Passed to :func:`fprlog.optimizers.minimize`.
    rounds : int
        Fits after the first (each with re-estimated weights).
    k, reject : float
        Huber constant and rejection threshold (robust scale units).
    tol : float
        Stop when no slice's scale changed by more than this fraction and the
        set of rejected samples is unchanged.
    first_ftol : float or None
        With ``rounds`` >= 1, the first fit (on the prior weights, which the next
        round replaces) stops at this relative cost change (or ``options``' larger
        ``ftol``) when the method has an ``ftol`` option; the robust scales are
        medians, which an estimate that close to the optimum no longer moves.
    callback : callable, optional
        Called with the round number before each fit.

    Returns
    -------
    RobustFit
    """
    from fprlog.optimizers import minimize

    x = np.asarray(x0, float)
    results = []
    prev_scales: dict[str, float] | None = None
    prev_zero = None
    nfev0 = problem.nfev
    first = dict(options or {})
    if rounds >= 1 and first_ftol is not None:
        from fprlog.optimizers import get

        if "ftol" in getattr(get(method), "options", dict)():
            first["ftol"] = max(float(first.get("ftol", 0.0)), first_ftol)
    for rnd in range(rounds + 1):
        if callback is not None:
            callback(rnd)
        res = minimize(problem, x, method=method, rng=rng,
                       options=first if rnd == 0 else options)
        results.append(res)
        x = np.asarray(res.x, float)
        w, scales = huber_weights(problem, x, k=k, reject=reject)
        problem.row_weight = w
        zero = problem.valid & (w == 0)
        if prev_scales is not None and np.array_equal(zero, prev_zero):
            change = max((abs(scales[n] / prev_scales[n] - 1.0) for n in scales
                          if n in prev_scales), default=0.0)
            if change < tol:
                break
        prev_scales, prev_zero = scales, zero
    rejected: dict[str, int] = {}
    for name, s in zip(problem.output_names, problem.output_slices):
        n = int(np.count_nonzero(problem.valid[s] & (problem.row_weight[s] == 0)))
        if n:
            ch = name.split(".", 1)[1]
            rejected[ch] = rejected.get(ch, 0) + n
    down = int(np.count_nonzero(problem.valid & (w > 0) & (w * _scales_per_row(problem, scales)
                                                       < 1.0 - 1e-12)))
    return RobustFit(x, results, rejected, down, scales, len(results),
                     nfev=problem.nfev - nfev0)

