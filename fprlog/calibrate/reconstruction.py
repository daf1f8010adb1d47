"""The reconstructed flight at any time: the joint problem's model evaluated where no output
was measured (the true motion, before the outputs' gains, biases and attitude offsets).

Used by the report's histories (the model's airspeed and flow angles) and the compass stage
(the attitude at each compass sample).
"""

from __future__ import annotations

import numpy as np

from fprlog.model.problem import OutputErrorProblem
from fprlog.model.segment import MeasurementGroup, Segment

__all__ = ["probe_outputs", "model_attitude", "segment_pairs"]


def probe_outputs(prob: OutputErrorProblem, x: np.ndarray, times: np.ndarray,
                  channels: tuple[str, ...]) -> dict[str, np.ndarray]:
    """The model's values of ``channels`` at ``times`` (inside the segment) for a
    one-segment problem at ``x``: the true motion, before any output gain, bias or attitude
    offset.

    The segment's IMU and initial state drive a probe problem whose one group holds the
    channels with every value missing: its
    :meth:`~fprlog.model.problem.OutputErrorProblem.predict` is the model there, with the
    wind and every other parameter of ``x`` and the output gains and biases at 1 and 0.
    """
    seg = prob.segments[0]
    missing = np.full(times.size, np.nan)
    probe = Segment(seg.t, seg.gyro, seg.accel, seg.gravity, seg.initial_state,
                    [MeasurementGroup("probe", times, {c: missing for c in channels})],
                    seg.label, earth_rate_ned=seg.earth_rate_ned)
    p = OutputErrorProblem(probe, form=prob.form, estimate=[], ranges=prob.ranges)
    values = prob.full_parameters(x)
    p = p.with_free([], {n: v for n, v in values.items()
                         if n in p.all_names and not n.startswith("out.")})
    y = p.predict(np.zeros(0))
    return {ch: y[sl] for ch, _, sl in p.output_rows()}


def model_attitude(pairs, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The reconstructed attitude at ``times`` (s): roll, pitch, yaw (n, 3) (rad) from the
    segment problems that cover them (:func:`probe_outputs`), NaN elsewhere, and the index
    of the segment each time came from (-1 where none covers it).

    ``pairs``: (one-segment OutputErrorProblem, its x) per segment.
    """
    t = np.asarray(times, float)
    out = np.full((t.size, 3), np.nan)
    which = np.full(t.size, -1)
    for k, (prob, x) in enumerate(pairs):
        seg = prob.segments[0]
        inside = (t >= seg.t[0]) & (t <= seg.t[-1]) & (which < 0)
        if not inside.any():
            continue
        rows = probe_outputs(prob, x, t[inside], ("roll", "pitch", "yaw"))
        out[inside] = np.column_stack([rows["roll"], rows["pitch"], rows["yaw"]])
        which[inside] = k
    return out, which


def segment_pairs(problem, x: np.ndarray) -> list:
    """(one-segment problem, its x) of each segment of a joint problem at ``x``."""
    theta = np.atleast_2d(np.asarray(x, float))
    return [(p, problem.segment_theta(theta, k)[0]) for k, p in enumerate(problem.problems)]
