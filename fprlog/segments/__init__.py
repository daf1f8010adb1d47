"""Flight segments: airborne detection, splitting, excitation scores, maneuver classes.

The calibration runs on segments of flight short enough for open-loop
integration (tens of seconds). :func:`find_segments` does the whole job on a
:class:`~fprlog.prepare.PreparedFlight`:

1. :func:`detect_airborne` finds when the vehicle flew (GPS speed and height
   above the ground level, IMU vibration, arming and throttle where logged);
2. :func:`split_intervals` cuts that time at IMU / GPS / attitude gaps into
   pieces of at most ``length`` seconds;
3. :func:`excitation` scores each piece per sensor parameter (0..1, a
   linearised information proxy: how much of the prior uncertainty the piece
   removes) and :func:`classify_maneuver` names its maneuver;
4. the pieces long and excited enough are marked used, ranked by excitation.

See ``docs/segments.md`` for the meaning of the scores and the thresholds.
"""

from fprlog.segments.airborne import AirborneConfig, AirborneDetection, detect_airborne
from fprlog.segments.excitation import (OUTPUT_NAMES, PARAM_NAMES, PRIOR_SIGMA, Excitation,
                                        OutputNoise, excitation)
from fprlog.segments.maneuvers import KINDS, ManeuverConfig, classify_maneuver
from fprlog.segments.selection import (FoundSegment, find_segments, parse_segment_spec,
                                       require_usable)
from fprlog.segments.splitting import split_intervals

__all__ = [
    "AirborneConfig", "AirborneDetection", "detect_airborne",
    "OUTPUT_NAMES", "PARAM_NAMES", "PRIOR_SIGMA", "Excitation", "OutputNoise", "excitation",
    "KINDS", "ManeuverConfig", "classify_maneuver",
    "FoundSegment", "find_segments", "parse_segment_spec", "require_usable",
    "split_intervals",
]
