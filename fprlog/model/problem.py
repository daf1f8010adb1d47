"""OutputErrorProblem: the output-error parameter estimation problem of a flight.

Residuals are the weighted differences between the model's outputs (driven by
the corrected IMU signals, :mod:`fprlog.model.kernels`) and the measured ones,
``r = (y_model - y_measured) / sigma`` per sample; the cost is ``0.5 * ||r||^2``
(maximum likelihood for Gaussian output noise of known sigma: Maine & Iliff,
NASA RP-1168, 1986; Klein & Morelli 2006 ch. 6). It satisfies the optimizer
contract of :class:`fprlog.optimizers.base.Problem`.

Counting: every simulated parameter vector adds one to ``nfev`` (the study's
index I3); ``residuals_batch`` of B vectors adds B; a Jacobian of n free parameters
simulates the point and n perturbed vectors (forward differences, :meth:`jacobian`, an
optimizer's) or 2n (central, the covariance's), and adds n + 1 or 2n + 1.
"""

from __future__ import annotations

import copy
import logging
from typing import Iterable, Sequence

import numpy as np

from fprlog.model.channels import CHANNELS, estimate_noise_sigma
from fprlog.model.kernels import midpoint_weights, sweep
from fprlog.model.parameters import (GPS_LEVER_PARAMS, IMU_PARAMS, RANGE_PRESETS,
                                     InstrumentRanges, ParameterSpec, imu_spec, nuisance_spec,
                                     state_names)
from fprlog.model.segment import GPS_GROUP, Segment
from fprlog.model.uncertainty import Covariance, ErrorModel, MarkovError, parameter_covariance
from fprlog.noise import white_noise_sigma
from fprlog.rotations import euler2quat
from fprlog.threads import run_parallel, thread_count as _threads

__all__ = ["OutputErrorProblem", "BatchedMethods", "ATTITUDE_ERROR", "ATTITUDE_ERROR_TAU",
           "AIR_DATA_ERROR", "AIR_DATA_ERROR_TAU",
           "GPS_WANDER_DEFAULT", "GPS_WANDER_TAU", "IMU_REPLAYS"]

_logger = logging.getLogger(__name__)

_TWO_PI = 2.0 * np.pi
#: central-difference step as a fraction of each parameter's scale (its bound half-width):
#: about eps^(1/3), balancing the O(h^2) truncation against the O(eps / h) rounding
CENTRAL_STEP = 1e-5
#: forward-difference step, likewise (about eps^(1/2))
FORWARD_STEP = 1e-7

#: default slow error of an autopilot EKF's roll, pitch, yaw (rad) and its correlation
#: time (s): the UKF's defaults (docs/ukf.md), typical of an EKF's misalignment
ATTITUDE_ERROR = {"roll": float(np.radians(0.2)), "pitch": float(np.radians(0.2)),
                  "yaw": float(np.radians(1.0))}
ATTITUDE_ERROR_TAU = 30.0
#: slow error of the air data (m/s of airspeed, rad of angle of attack and sideslip) and its
#: correlation time (s): turbulence (the wind's gusts about the fitted wind; JSBSim's light
#: Dryden turbulence is 2 m/s rms on each axis, correlated over the time the aircraft
#: takes to cross its scale length, 533 m) and a pitot's lag, which no constant wind and
#: scale absorb
AIR_DATA_ERROR = {"pitot_airspeed": 1.0, "airspeed": 1.0, "alpha": 0.02, "beta": 0.02}
AIR_DATA_ERROR_TAU = 15.0
#: GPS position wander (m) when the receiver reports no accuracy, and its correlation time (s)
GPS_WANDER_DEFAULT = {"pos_n": 2.0, "pos_e": 2.0, "pos_d": 3.0}
GPS_WANDER_TAU = 100.0
#: Monte-Carlo replays of the IMU noise for the process-noise covariance
IMU_REPLAYS = 100


class _SegmentData:
    """Kernel-ready arrays of one segment (built once)."""

    def __init__(self, seg: Segment, index: int, row0: int, shift_margin: float) -> None:
        self.segment = seg
        self.t = seg.t
        self.um = np.ascontiguousarray(np.hstack([seg.gyro, seg.accel]))
        idx, w = midpoint_weights(seg.t)
        self.umid = np.ascontiguousarray(np.einsum("ij,ijk->ik", w, self.um[idx]))
        self.gravity = float(seg.gravity)
        self.earth = np.array([self.gravity, *seg.earth_rate_ned])
        ev_t, grp_start, grp_gps, grp_chan = [], [0], [], [0]
        self.channels: list[tuple[str, np.ndarray, object]] = []  # (name, values, sigma)
        self.group_of_channel: list[str] = []
        self.chan_time: list[np.ndarray] = []
        codes, rows0 = [], []
        row = row0
        for grp in seg.groups:
            gps = grp.name == GPS_GROUP
            margin = shift_margin if gps else 0.0
            g = grp.window(seg.t[0] + margin, seg.t[-1] - margin)
            if g.time.size == 0:
                continue
            ev_t.append(g.time)
            grp_start.append(grp_start[-1] + g.time.size)
            grp_gps.append(gps)
            for ch in g.channels:
                codes.append(CHANNELS[ch][0])
                rows0.append(row)
                row += g.time.size
                self.channels.append((ch, g.values[ch], g.sigma.get(ch)))
                self.group_of_channel.append(g.name)
                self.chan_time.append(g.time)
            grp_chan.append(grp_chan[-1] + len(g.channels))
        self.ev_t = np.concatenate(ev_t) if ev_t else np.zeros(0)
        self.grp_start = np.array(grp_start, dtype=np.int64)
        self.grp_gps = np.array(grp_gps, dtype=np.bool_)
        self.grp_chan_start = np.array(grp_chan, dtype=np.int64)
        self.chan_code = np.array(codes, dtype=np.int64)
        self.chan_row0 = np.array(rows0, dtype=np.int64)
        self.row0, self.row1 = row0, row
        self.index = index


class _Run:
    """One kernel call: trajectories ``b0:b1`` of one segment, written into ``R``'s rows."""

    __slots__ = ("sd", "nav", "args", "ymeas", "wts", "R")

    def __init__(self, sd: _SegmentData, nav: bool, args: list[np.ndarray], ymeas: np.ndarray,
                 wts: np.ndarray, R: np.ndarray) -> None:
        self.sd, self.nav, self.args, self.ymeas, self.wts, self.R = sd, nav, args, ymeas, wts, R

    def __call__(self) -> None:
        sd = self.sd
        imu, x0, wind, lever, dt, outk, outd = self.args
        sweep(sd.t, sd.um, sd.umid, sd.earth, self.nav, imu, x0, wind, lever, dt, sd.grp_start,
              sd.grp_gps, sd.ev_t, sd.grp_chan_start, sd.chan_code, sd.chan_row0, outk, outd,
              self.ymeas, self.wts, self.R)


class BatchedMethods:
    """The single-vector methods of the optimizer contract
    (:class:`fprlog.optimizers.base.Problem`) from a class's ``residuals_batch(thetas)``
    and ``_rmse(R)`` (per-objective RMS of residual rows), so that every problem counts
    and weights its simulations one way."""

    def residuals(self, theta: np.ndarray) -> np.ndarray:
        """Weighted residuals of one parameter vector, shape (m,); one simulation."""
        return self.residuals_batch(np.asarray(theta, float)[None, :])[0]

    def cost(self, theta: np.ndarray) -> float:
        """``0.5 * ||residuals||^2``; one simulation."""
        r = self.residuals(theta)
        return 0.5 * float(r @ r)

    def objectives(self, theta: np.ndarray) -> np.ndarray:
        """RMS of the weighted residuals per objective, (n_objectives,); one simulation."""
        return self._rmse(self.residuals_batch(np.asarray(theta, float)[None, :]))[0]

    def objectives_batch(self, thetas: np.ndarray) -> np.ndarray:
        """Objectives of many vectors, shape (B, n_objectives); counts B simulations."""
        return self._rmse(self.residuals_batch(thetas))


class OutputErrorProblem(BatchedMethods):
    """Fit IMU gains and biases (and nuisance parameters) to a flight's outputs.

    Parameters
    ----------
    segments : Segment or sequence of Segment
        Time windows fitted together: common sensor parameters, per-segment initial
        states (``seg<k>.<state>``).
    form : {"nav", "body"}
        State form: navigation (NED velocity, for logs) or the study's body
        velocity (u v w).
    estimate : sequence of str
        Names of the free parameters (any of :attr:`all_names`); the rest stay at
        their nominal values.
    ranges : {"mems", "study"} or InstrumentRanges
        Instrument ranges that set the IMU parameters' bounds (nominal +- range)
        and identifiability scales.
    nominal : dict of str -> float, optional
        Nominal values overriding the defaults (gain 1, bias 0, initial state from
        the data, no wind, no time offset).
    sigma : dict of channel -> float, optional
        Output noise sigmas (channel unit) where the data do not carry them
        (a group's own ``sigma`` wins). Missing ones are estimated from the data by
        third differences (:func:`fprlog.model.channels.estimate_noise_sigma`);
        :meth:`reweight` then re-estimates them from the fit residuals.
    time_offset_max : float
        Bound (s) of ``gps_time_offset``; GPS samples closer than this to a
        segment's ends are left out when the offset is free.
    wind_epoch : float, optional
        Time (s) at which the wind is ``wind_n|e|d``: a segment whose middle is at ``t``
        sees ``wind_n + wind_n_rate (t - wind_epoch)`` (and east alike), constant over the
        segment. Default: the mean of the segments' middles.

    Attributes
    ----------
    n_params, param_names, x_nominal, bounds, scale
        Free parameters, their nominal values, bounds and identifiability scales.
    output_names, output_slices
        One name and one residual slice per (segment, channel); with one segment
        the names are the channel names, else ``seg<k>.<channel>``.
    nfev : int
        Model simulations so far.
    """

    def __init__(self, segments: Segment | Sequence[Segment], *, form: str = "nav",
                 estimate: Iterable[str] = IMU_PARAMS, ranges: str | InstrumentRanges = "mems",
                 nominal: dict[str, float] | None = None, sigma: dict[str, float] | None = None,
                 time_offset_max: float = 0.5, wind_epoch: float | None = None) -> None:
        if isinstance(segments, Segment):
            segments = [segments]
        if form not in ("nav", "body"):
            raise ValueError(f"form must be 'nav' or 'body', got {form!r}")
        self.nav = form == "nav"
        self.form = form
        self.ranges = RANGE_PRESETS[ranges] if isinstance(ranges, str) else ranges
        estimate = list(estimate)
        shift_margin = time_offset_max if "gps_time_offset" in estimate else 0.0
        self._segs: list[_SegmentData] = []
        row = 0
        for k, seg in enumerate(segments):
            sd = _SegmentData(seg, k, row, shift_margin)
            row = sd.row1
            self._segs.append(sd)
        self.n_residuals = row
        self.wind_epoch = (float(np.mean([0.5 * (sd.t[0] + sd.t[-1]) for sd in self._segs]))
                           if wind_epoch is None else float(wind_epoch))
        self._build_table(time_offset_max, nominal or {})
        self._build_outputs(sigma or {})
        self.nfev = 0
        self.njev = 0
        self.set_free(estimate)

    # ------------------------------------------------------------------ setup
    def _build_table(self, time_offset_max: float, nominal: dict[str, float]) -> None:
        specs: list[ParameterSpec] = imu_spec(self.ranges)
        specs.append(nuisance_spec("time_offset", "gps_time_offset", 0.0,
                                   time_offset_max=time_offset_max))
        specs += [nuisance_spec("wind", f"wind_{a}", 0.0) for a in "ned"]
        specs += [nuisance_spec("wind_rate", f"wind_{a}_rate", 0.0) for a in "ne"]
        specs += [nuisance_spec("gps_lever", name, 0.0) for name in GPS_LEVER_PARAMS]
        chans = list(dict.fromkeys(ch for sd in self._segs for ch, _, _ in sd.channels))
        for ch in chans:
            specs.append(nuisance_spec("out_gain", f"out.{ch}.gain", 1.0))
            specs.append(nuisance_spec("out_bias", f"out.{ch}.bias", 0.0))
        snames = state_names(self.nav)
        for sd in self._segs:
            for s, v in zip(snames, sd.segment.initial_state):
                specs.append(nuisance_spec("state", f"seg{sd.index}.{s}", v))
        unknown = set(nominal) - {s.name for s in specs}
        if unknown:
            raise KeyError(f"unknown parameter(s) {sorted(unknown)}")
        specs = [s if s.name not in nominal else
                 ParameterSpec(s.name, float(nominal[s.name]),
                               s.lower - s.nominal + nominal[s.name],
                               s.upper - s.nominal + nominal[s.name], s.unit, s.scale)
                 for s in specs]
        self.specs = specs
        self.all_names = [s.name for s in specs]
        self._index = {n: i for i, n in enumerate(self.all_names)}
        self.nominal_full = np.array([s.nominal for s in specs])
        self._i_dt = self._index["gps_time_offset"]
        self._i_wind = [self._index[f"wind_{a}"] for a in "ned"]
        self._i_wind_rate = [self._index[f"wind_{a}_rate"] for a in "ne"]
        self._i_lever = [self._index[n] for n in GPS_LEVER_PARAMS]
        for sd in self._segs:
            sd.gain_idx = np.array([self._index[f"out.{ch}.gain"] for ch, _, _ in sd.channels],
                                   dtype=np.int64)
            sd.bias_idx = np.array([self._index[f"out.{ch}.bias"] for ch, _, _ in sd.channels],
                                   dtype=np.int64)
            sd.state_idx = np.array([self._index[f"seg{sd.index}.{s}"] for s in snames])

    def _build_outputs(self, sigma: dict[str, float]) -> None:
        m = self.n_residuals
        self._ymeas = np.zeros(m)
        self._wts = np.zeros(m)
        self.valid = np.zeros(m, dtype=bool)
        self._wrap_rows = np.zeros(m, dtype=bool)
        self._sigma_prior = np.zeros(m)
        self.output_slices: list[slice] = []
        self.output_names: list[str] = []
        self.sigma_source: dict[str, str] = {}
        multi = len(self._segs) > 1
        for sd in self._segs:
            for c, (ch, vals, sig) in enumerate(sd.channels):
                r0 = int(sd.chan_row0[c])
                sl = slice(r0, r0 + vals.size)
                name = f"seg{sd.index}.{ch}" if multi else ch
                if sig is not None:
                    s, src = np.broadcast_to(np.asarray(sig, float), vals.shape), "data"
                elif ch in sigma:
                    s, src = np.full(vals.shape, float(sigma[ch])), "given"
                else:
                    s, src = np.full(vals.shape, estimate_noise_sigma(vals, ch)), "estimated"
                ok = np.isfinite(vals) & np.isfinite(s) & (s > 0)
                self._sigma_prior[sl] = s
                self._ymeas[sl] = np.where(ok, vals, 0.0)
                self._wts[sl] = np.where(ok, 1.0 / np.where(ok, s, 1.0), 0.0)
                self.valid[sl] = ok
                self._wrap_rows[sl] = CHANNELS[ch][2]
                self.output_slices.append(sl)
                self.output_names.append(name)
                self.sigma_source[name] = src
        self._n_valid = np.array([max(int(self.valid[s].sum()), 1) for s in self.output_slices])

    def set_free(self, names: Iterable[str]) -> None:
        """Choose the free parameters (the others keep their nominal values)."""
        names = list(names)
        bad = [n for n in names if n not in self._index]
        if bad:
            raise KeyError(f"unknown parameter(s) {bad}; see OutputErrorProblem.all_names")
        if len(set(names)) != len(names):
            raise ValueError("duplicate parameter names")
        self.param_names = names
        self._free = np.array([self._index[n] for n in names], dtype=np.int64)
        self.n_params = len(names)
        self.x_nominal = self.nominal_full[self._free].copy()
        lo = np.array([self.specs[i].lower for i in self._free])
        hi = np.array([self.specs[i].upper for i in self._free])
        self.bounds = (lo, hi)
        self.scale = np.array([self.specs[i].scale for i in self._free])
        self.units = [self.specs[i].unit for i in self._free]

    def with_free(self, names: Iterable[str], values: dict[str, float] | None = None
                  ) -> "OutputErrorProblem":
        """A copy sharing the data, with other free parameters and nominal values.

        Parameters
        ----------
        names : iterable of str
            The new free set.
        values : dict, optional
            New nominal values (e.g. the current estimates of parameters now fixed).
        """
        new = copy.copy(self)
        new.nominal_full = self.nominal_full.copy()
        for k, v in (values or {}).items():
            new.nominal_full[self._index[k]] = float(v)
        new.nfev = 0
        new.njev = 0
        new.set_free(names)
        return new

    @property
    def n_objectives(self) -> int:
        """Number of objectives (one per output slice)."""
        return len(self.output_slices)

    @property
    def segments(self) -> list[Segment]:
        """The fitted segments."""
        return [sd.segment for sd in self._segs]

    def full_parameters(self, theta: np.ndarray) -> dict[str, float]:
        """Every parameter's value (free from ``theta``, the others nominal)."""
        P = self._expand(np.atleast_2d(np.asarray(theta, float)))[0]
        return dict(zip(self.all_names, P.tolist()))

    # --------------------------------------------------------------- simulate
    def _expand(self, thetas: np.ndarray) -> np.ndarray:
        B = thetas.shape[0]
        if thetas.shape[1] != self.n_params:
            raise ValueError(f"parameter vectors have {thetas.shape[1]} entries, "
                             f"the problem has {self.n_params}")
        P = np.empty((B, self.nominal_full.size), dtype=thetas.dtype)
        P[:] = self.nominal_full
        P[:, self._free] = thetas
        return P

    def _initial_states(self, P: np.ndarray, sd: _SegmentData) -> np.ndarray:
        S = P[:, sd.state_idx]
        q = euler2quat(S[:, 3:6])
        return np.ascontiguousarray(np.column_stack([S[:, 0], S[:, 1], S[:, 2], q,
                                                     S[:, 6], S[:, 7], S[:, 8]]))

    def _simulate(self, P: np.ndarray, ymeas: np.ndarray, wts: np.ndarray,
                  segs: list[_SegmentData] | None = None) -> np.ndarray:
        """Weighted residuals of the parameter rows ``P`` (B, n_all), the segments run in
        parallel threads (:func:`fprlog.threads.run_parallel`; a segment's trajectories are
        split between threads when there are fewer segments than threads)."""
        B = P.shape[0]
        R = np.empty((B, self.n_residuals))
        segs = [sd for sd in (self._segs if segs is None else segs) if sd.chan_code.size]
        jobs, costs = [], []
        n_split = max(1, min(B, -(-_threads() // max(len(segs), 1))))
        edges = np.linspace(0, B, n_split + 1).astype(int)
        for sd in segs:
            for b0, b1 in zip(edges[:-1], edges[1:]):
                if b1 > b0:
                    jobs.append(self._segment_run(P[b0:b1], sd, R[b0:b1], ymeas, wts))
                    costs.append(float(sd.t.size * (b1 - b0)))
        run_parallel(jobs, costs)
        return R

    def _segment_run(self, P: np.ndarray, sd: _SegmentData, R: np.ndarray,
                     ymeas: np.ndarray, wts: np.ndarray) -> "_Run":
        """The kernel call simulating parameter rows ``P`` over segment ``sd`` into ``R``
        (residuals against ``ymeas`` weighted by ``wts``)."""
        # the wind drifts linearly over the flight, constant within a segment
        wind = P[:, self._i_wind].copy()
        wind[:, :2] += P[:, self._i_wind_rate] * (0.5 * (sd.t[0] + sd.t[-1]) - self.wind_epoch)
        args = [np.ascontiguousarray(P[:, :12]), self._initial_states(P, sd), wind,
                np.ascontiguousarray(P[:, self._i_lever]),
                np.ascontiguousarray(P[:, self._i_dt]), np.ascontiguousarray(P[:, sd.gain_idx]),
                np.ascontiguousarray(P[:, sd.bias_idx])]
        return _Run(sd, self.nav, args, ymeas, wts, R)

    def residuals_batch(self, thetas: np.ndarray) -> np.ndarray:
        """Weighted residuals of many parameter vectors in one parallel simulation.

        Parameters
        ----------
        thetas : ndarray (B, n_params)

        Returns
        -------
        ndarray (B, m)
            Counts B simulations.
        """
        thetas = np.atleast_2d(np.asarray(thetas, dtype=np.float64))
        self.nfev += thetas.shape[0]
        return self._simulate(self._expand(thetas), self._ymeas, self._wts)

    def _rmse(self, R: np.ndarray) -> np.ndarray:
        R2 = R * R
        return np.sqrt(np.stack([R2[:, s].sum(axis=1) for s in self.output_slices], axis=1)
                       / self._n_valid)

    def residuals_and_jacobian(self, theta: np.ndarray, *, central: bool = True
                               ) -> tuple[np.ndarray, np.ndarray]:
        """Residuals and their Jacobian, by finite differences of the kernel.

        ``central``: ``J[:, k] = (r(theta + h_k e_k) - r(theta - h_k e_k)) / (2 h_k)`` with
        ``h_k`` = :data:`CENTRAL_STEP` x the parameter's scale: O(h^2) truncation and
        O(eps |r| / h) rounding, 1e-8 of a column's norm or better except in columns
        whose sensitivity is weak (1.4e-6 in the study's weakest,
        ``tests/model/test_model_jacobian.py``, against Richardson extrapolation);
        counts 2n + 1 simulations. Otherwise forward differences
        ``(r(theta + h_k e_k) - r(theta)) / h_k``, ``h_k`` = :data:`FORWARD_STEP` x the
        scale: about 1e-7 of a column at half the cost, which is all an optimizer's step
        needs; counts n + 1. The kernel has no fast-math flags, so either is the same in
        every process. An angle residual that wraps at +-pi between the two points is
        unwrapped (the change over a step is far below pi).

        Returns
        -------
        r : ndarray (m,)
        J : ndarray (m, n_params)
        """
        theta = np.asarray(theta, dtype=np.float64)
        n = self.n_params
        self.nfev += (2 * n + 1) if central else (n + 1)
        self.njev += 1
        r = np.zeros(self.n_residuals)
        J = np.zeros((self.n_residuals, n))
        owner = np.array([_segment_of(name) for name in self.param_names], dtype=np.int64)
        h = (CENTRAL_STEP if central else FORWARD_STEP) * self.scale
        for sd in self._segs:
            # a segment's residuals depend on the common parameters and its own initial
            # state only: simulate just those columns (block-sparse Jacobian)
            cols = np.flatnonzero((owner < 0) | (owner == sd.index))
            rows = slice(sd.row0, sd.row1)
            k = cols.size
            T = np.tile(theta, ((2 if central else 1) * k + 1, 1))
            T[1 + np.arange(k), cols] += h[cols]
            if central:
                T[1 + k + np.arange(k), cols] -= h[cols]
            R = self._simulate(self._expand(T), self._ymeas, self._wts, [sd])[:, rows]
            r[rows] = R[0]
            D = R[1:k + 1] - (R[k + 1:] if central else R[0])
            period = _TWO_PI * self._wts[rows][self._wrap_rows[rows]]
            if period.size:
                Dw = D[:, self._wrap_rows[rows]]
                Dw -= period * np.round(Dw / np.where(period > 0, period, 1.0))
                D[:, self._wrap_rows[rows]] = Dw
            J[rows, cols] = D.T / ((2.0 if central else 1.0) * h[cols])
        return r, J

    def jacobian(self, theta: np.ndarray) -> np.ndarray:
        """d residuals / d theta, shape (m, n_params), for an optimizer's steps: forward
        differences (see :meth:`residuals_and_jacobian`, ``central=False``); n + 1
        simulations. The covariance takes the central ones."""
        return self.residuals_and_jacobian(theta, central=False)[1]

    # ------------------------------------------------------------ outputs
    def predict(self, theta: np.ndarray) -> np.ndarray:
        """Model outputs (channel units, output gain/bias applied) in residual-row order.

        Angle channels are wrapped to [-pi, pi). Counts one simulation.
        """
        self.nfev += 1
        P = self._expand(np.asarray(theta, float)[None, :])
        m = self.n_residuals
        return self._simulate(P, np.zeros(m), np.ones(m))[0]

    def output_rows(self) -> list[tuple[str, np.ndarray, slice]]:
        """(channel, sample times (s), residual rows) of every output, in row order."""
        out = []
        for sd in self._segs:
            for c, (ch, vals, _) in enumerate(sd.channels):
                r0 = int(sd.chan_row0[c])
                out.append((ch, sd.chan_time[c], slice(r0, r0 + vals.size)))
        return out

    def measurements(self) -> np.ndarray:
        """Measured outputs in residual-row order (0 where missing)."""
        return self._ymeas.copy()

    def sigmas(self) -> np.ndarray:
        """Noise sigma of each residual row (inf where the sample is not used)."""
        with np.errstate(divide="ignore"):
            return np.where(self._wts > 0, 1.0 / self._wts, np.inf)

    def set_measurements(self, y: np.ndarray) -> None:
        """Replace the measured outputs (rows as :meth:`predict`); weights unchanged."""
        y = np.asarray(y, dtype=np.float64)
        if y.shape != (self.n_residuals,):
            raise ValueError(f"expected {self.n_residuals} values, got {y.shape}")
        self._ymeas = np.where(self.valid, y, 0.0)

    def reweight(self, theta: np.ndarray) -> np.ndarray:
        """Re-estimate each output's noise level from the residuals at ``theta``.

        Each slice's weights are divided by the RMS of its weighted residuals, so the
        weighted residuals of every output have unit RMS: the maximum-likelihood
        noise estimate of output-error practice (Maine & Iliff 1986; Klein &
        Morelli 2006 eq. 6.27), alternated with the parameter fit. Counts one
        simulation.

        Returns
        -------
        ndarray (n_objectives,)
            The factor each output's sigma was multiplied by.
        """
        rms = self.objectives(theta)
        factor = np.where(rms > 0, rms, 1.0)
        wts = self._wts.copy()
        for s, f in zip(self.output_slices, factor):
            wts[s] /= f
        self._wts = wts
        return factor

    # ------------------------------------------------------------ uncertainty
    def row_times(self) -> np.ndarray:
        """Measurement time (s, IMU clock, before any GPS time offset) of each residual row."""
        t = np.zeros(self.n_residuals)
        for sd in self._segs:
            for c, tc in enumerate(sd.chan_time):
                r0 = int(sd.chan_row0[c])
                t[r0:r0 + tc.size] = tc
        return t

    def imu_noise_sigma(self) -> np.ndarray:
        """White-noise level of the IMU samples, from their high-frequency content.

        :func:`fprlog.noise.white_noise_sigma` of order 3 (third differences remove
        locally quadratic motion), pooled over the segments.
        Vibration counts as noise here, which errs on the conservative side.

        Returns
        -------
        ndarray (6,)
            Gyro x y z (rad/s) and accelerometer x y z (m/s^2) sigma per sample.
        """
        return white_noise_sigma(*(sd.um for sd in self._segs), order=3)

    def imu_replays(self, theta: np.ndarray, n_replays: int = IMU_REPLAYS, *,
                    sigma: np.ndarray | None = None, seed: int = 0) -> np.ndarray:
        """Residual response to Monte-Carlo replays of the IMU's white noise.

        Each replay adds independent white noise of ``sigma`` per axis to every IMU
        sample (midpoint values re-interpolated from them, as for the data) and
        simulates at ``theta``: ``dr_k = r(theta; u + du_k) - r(theta; u)``. Counts
        ``n_replays + 1`` simulations.

        Parameters
        ----------
        theta : ndarray (n_params,)
        n_replays : int
            K, the number of replays.
        sigma : ndarray (6,), optional
            Gyro (rad/s) and accelerometer (m/s^2) sigma per sample; default
            :meth:`imu_noise_sigma`.
        seed : int
            Seed of the replay noise.

        Returns
        -------
        ndarray (K, m)
            Weighted-residual changes (0 on rows without data).
        """
        sigma = self.imu_noise_sigma() if sigma is None else np.asarray(sigma, float)
        rng = np.random.default_rng(seed)
        P = self._expand(np.asarray(theta, float)[None, :])
        base = self._simulate(P, self._ymeas, self._wts)[0]
        out = np.zeros((n_replays, self.n_residuals))
        mids = [midpoint_weights(sd.t) for sd in self._segs]
        simulated = [sd.chan_code.size > 0 for sd in self._segs]
        # replays in blocks of about 32 MB of drawn noise, each block's (replay, segment)
        # runs on the threads; the draws keep their order (replay, then segment)
        per_replay = sum(sd.um.size for sd in self._segs) * 8
        block = max(1, int(32e6 // max(per_replay, 1)))
        for k0 in range(0, n_replays, block):
            jobs, costs = [], []
            for k in range(k0, min(k0 + block, n_replays)):
                for sd, (idx, w), sim in zip(self._segs, mids, simulated):
                    pert = copy.copy(sd)
                    pert.um = np.ascontiguousarray(sd.um + sigma * rng.standard_normal(sd.um.shape))
                    pert.umid = np.ascontiguousarray(np.einsum("ij,ijk->ik", w, pert.um[idx]))
                    if sim:
                        jobs.append(self._segment_run(P, pert, out[k:k + 1], self._ymeas,
                                                      self._wts))
                        costs.append(float(sd.t.size))
            run_parallel(jobs, costs)
        out -= base
        self.nfev += n_replays + 1
        return np.where(self.valid, out, 0.0)

    def error_model(self, theta: np.ndarray, *, replays: int = IMU_REPLAYS,
                    imu_sigma: np.ndarray | None = None,
                    attitude_error: dict[str, float] | None = None,
                    attitude_tau: float = ATTITUDE_ERROR_TAU,
                    gps_wander: dict[str, float] | None = None,
                    gps_wander_tau: float = GPS_WANDER_TAU, seed: int = 0) -> ErrorModel:
        """The errors residuals cannot show, on the rows with data (``valid``), for
        :func:`fprlog.model.uncertainty.parameter_covariance`.

        * process noise: :meth:`imu_replays` (``replays`` of them; none if 0);
        * navigation form only (the study's body-form outputs are exact): a
          Gauss-Markov error on each attitude channel, ``attitude_error`` (rad,
          per channel, default :data:`ATTITUDE_ERROR`) with ``attitude_tau``, one on
          each air-data channel (:data:`AIR_DATA_ERROR`, :data:`AIR_DATA_ERROR_TAU`:
          turbulence about the fitted wind), and
          a GPS wander on each GPS position channel with ``gps_wander_tau``: of
          ``gps_wander[channel]`` (m) when given, else of the receiver's own
          ``h_acc`` / ``v_acc`` when the data carry them, else of
          :data:`GPS_WANDER_DEFAULT`. Each spans all segments (the error is
          continuous in time); a zero sigma leaves the channel out.

        Returns
        -------
        ErrorModel
        """
        v = self.valid
        new_row = np.cumsum(v) - 1
        process = None
        if replays > 0:
            process = self.imu_replays(theta, replays, sigma=imu_sigma, seed=seed)[:, v]
        markov: list[MarkovError] = []
        if self.nav:
            att = {**ATTITUDE_ERROR, **(attitude_error or {})}
            gps_given = dict(gps_wander or {})
            t_row = self.row_times()
            rows: dict[str, list[np.ndarray]] = {}
            sig: dict[str, list[np.ndarray]] = {}
            for sd in self._segs:
                for c, (ch, vals, given) in enumerate(sd.channels):
                    is_gps_pos = sd.group_of_channel[c] == GPS_GROUP and ch in GPS_WANDER_DEFAULT
                    if ch not in att and ch not in AIR_DATA_ERROR and not is_gps_pos:
                        continue
                    r0 = int(sd.chan_row0[c])
                    idx = np.arange(r0, r0 + vals.size)[v[r0:r0 + vals.size]]
                    if ch in att:
                        s = np.full(idx.size, att[ch])
                    elif ch in AIR_DATA_ERROR:
                        s = np.full(idx.size, AIR_DATA_ERROR[ch])
                    elif ch in gps_given:
                        s = np.full(idx.size, gps_given[ch])
                    elif given is not None:
                        s = self._sigma_prior[idx]     # the receiver's accuracy
                    else:
                        s = np.full(idx.size, GPS_WANDER_DEFAULT[ch])
                    rows.setdefault(ch, []).append(idx)
                    sig.setdefault(ch, []).append(s * self._wts[idx])
            for ch, parts in rows.items():
                idx = np.concatenate(parts)
                if not np.any(np.concatenate(sig[ch]) > 0):
                    continue
                tau = (attitude_tau if ch in att else AIR_DATA_ERROR_TAU
                       if ch in AIR_DATA_ERROR else gps_wander_tau)
                markov.append(MarkovError(new_row[idx], t_row[idx], np.concatenate(sig[ch]),
                                          tau, ch))
        return ErrorModel(process, markov)

    def covariance(self, theta: np.ndarray, *, colored: bool = True,
                   errors: ErrorModel | bool = True, adapt_levels: bool = True) -> Covariance:
        """Parameter covariance at ``theta`` (see :mod:`fprlog.model.uncertainty`).

        Uses the exact Jacobian (n simulations). With ``errors`` (default: the
        :meth:`error_model` with its defaults), the covariance of the IMU process
        noise, of the slow attitude and GPS errors and of the white noise left in
        the residuals; with ``errors=False``, the residual colour of each output
        slice only (Morelli & Klein 1997). ``colored=False`` gives the white one.
        ``adapt_levels`` scales the slow errors to the level the residuals show
        (:func:`fprlog.model.uncertainty.markov_levels`).
        """
        r, J = self.residuals_and_jacobian(theta)
        v = self.valid
        slices = _compress_slices(self.output_slices, v)
        if errors is True and colored:
            errors = self.error_model(theta)
        return parameter_covariance(J[v], r[v], slices, colored=colored,
                                    errors=errors if isinstance(errors, ErrorModel) else None,
                                    adapt_levels=adapt_levels)


def _segment_of(name: str) -> int:
    """Segment index of a ``seg<k>.<state>`` parameter, -1 for the common ones."""
    if name.startswith("seg") and "." in name:
        head = name.split(".", 1)[0][3:]
        if head.isdigit():
            return int(head)
    return -1


def _compress_slices(slices: list[slice], valid: np.ndarray) -> list[slice]:
    """The slices after dropping the rows where ``valid`` is False."""
    out, start = [], 0
    for s in slices:
        k = int(valid[s].sum())
        out.append(slice(start, start + k))
        start += k
    return out
