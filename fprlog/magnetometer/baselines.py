"""Attitude-free baselines: the sphere fit and ArduPilot's bounded ellipsoid fit.

Both fit the raw samples alone, the way the ground "compass dance" does:

* **Sphere** (hard iron and radius): ``|y_i - o| = r``. The algebraic form
  ``|y|^2 = 2 y.o + (r^2 - |o|^2)`` is linear in ``o`` and ``r^2 - |o|^2`` (one
  least-squares solve), then refined geometrically (``scipy.optimize.least_squares``).
* **Ellipsoid** (hard and soft iron), as ArduPilot's ``CompassCalibrator`` does it
  (libraries/AP_Compass/CompassCalibrator.cpp): the residual ``r - |M (y_i + ofs)|`` with
  ``M`` symmetric (diagonals and off-diagonals), the radius kept from the sphere fit,
  least squares over the offsets, diagonals and off-diagonals on a buffer of 300
  samples, bounded by MagFit's default box (:data:`BOX_DIAG`), then the calibrator's
  acceptance bounds: 150 < r < 950 mGauss, ``|ofs| < 1800``
  mGauss, diagonals 0.2..5, off-diagonals within +-1 (a result outside is reported not
  accepted, and scored all the same).

The correction each writes, with the field scaled to the reference intensity ``|m|`` as
ArduPilot's calibrator scales its radius to the WMM's (``COMPASS_SCALE``):
``corrected = (|m| / r) M (y + ofs)`` (``M = I`` for the sphere). As :mod:`fit`'s
``A, b``: ``A = (r / |m|) M^-1``, ``b = -ofs``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

__all__ = ["SphereFit", "EllipsoidFit", "sphere_fit", "ellipsoid_fit", "RADIUS_BOUNDS",
           "OFFSET_MAX", "DIAG_BOUNDS", "OFFDIAG_MAX", "SAMPLES", "ITERATIONS"]

#: ArduPilot CompassCalibrator's acceptance bounds (mGauss, 1)
RADIUS_BOUNDS = (150.0, 950.0)
OFFSET_MAX = 1800.0
DIAG_BOUNDS = (0.2, 5.0)
OFFDIAG_MAX = 1.0
#: the calibrator's sample buffer and its ellipsoid steps
SAMPLES = 300
ITERATIONS = 20
#: the solver's box: MagFit's default bounds (pymavlink tools/magfit_WMM.py: offsets
#: +-1500 mGauss, diagonals 0.8..1.2, off-diagonals +-0.2); unbounded, the fit of a flight's
#: samples runs away to a flat ellipsoid far off-centre (the attitudes of a flight do not
#: cover the sphere)
BOX_OFFSET = 1500.0
BOX_DIAG = (0.8, 1.2)
BOX_OFFDIAG = 0.2


@dataclass
class SphereFit:
    """Centre ``center`` (mGauss; the hard iron b = center) and radius (mGauss)."""

    center: np.ndarray
    radius: float
    rms_mgauss: float

    def theta(self, total_mgauss: float) -> np.ndarray:
        """The correction as :mod:`fprlog.magnetometer.fit`'s theta, scaled to ``total``."""
        k = self.radius / total_mgauss
        return np.array([k, k, k, 0, 0, 0, *self.center, 0, 0, 0], float)


@dataclass
class EllipsoidFit:
    """ArduPilot-form ellipsoid: offsets ``ofs`` (mGauss), symmetric ``M``, the sphere's
    radius; ``at_bounds`` names the parameters on the solver's box (:data:`BOX_DIAG`...),
    ``accepted`` whether ArduPilot's acceptance bounds hold."""

    offsets: np.ndarray
    M: np.ndarray
    radius: float
    rms_mgauss: float
    at_bounds: list[str]
    accepted: bool

    def theta(self, total_mgauss: float) -> np.ndarray:
        """The correction as :mod:`fprlog.magnetometer.fit`'s theta, scaled to ``total``."""
        A = (self.radius / total_mgauss) * np.linalg.inv(self.M)
        A = 0.5 * (A + A.T)
        return np.array([A[0, 0], A[1, 1], A[2, 2], A[0, 1], A[0, 2], A[1, 2],
                         *(-self.offsets), 0, 0, 0], float)


def sphere_fit(y: np.ndarray) -> SphereFit:
    """Least-squares sphere through the samples ``y`` (n, 3) (mGauss)."""
    y = np.asarray(y, float)
    D = np.column_stack([2.0 * y, np.ones(len(y))])
    sol, *_ = np.linalg.lstsq(D, np.sum(y ** 2, axis=1), rcond=None)
    o0 = sol[:3]
    r0 = float(np.sqrt(max(sol[3] + o0 @ o0, 1.0)))

    def res(p):
        return np.linalg.norm(y - p[:3], axis=1) - p[3]

    out = least_squares(res, np.r_[o0, r0], method="lm")
    o, r = out.x[:3], float(abs(out.x[3]))
    return SphereFit(o, r, float(np.sqrt(np.mean(res(out.x) ** 2))))


def ellipsoid_fit(y: np.ndarray, sphere: SphereFit | None = None) -> EllipsoidFit:
    """ArduPilot's ellipsoid fit of ``y`` (n, 3) (mGauss), checked against its acceptance box.

    As the calibrator: at most :data:`SAMPLES` samples (here evenly spread in time), the
    sphere fit's offsets and radius as the start, ``M = I``, then at most
    :data:`ITERATIONS` steps (trust-region, inside MagFit's box) on the offsets, diagonals
    and off-diagonals with the radius fixed; then ArduPilot's acceptance bounds."""
    y = np.asarray(y, float)
    sph = sphere or sphere_fit(y)
    take = np.unique(np.linspace(0, len(y) - 1, min(SAMPLES, len(y))).astype(int))
    ys = y[take]
    r = sph.radius

    def mat(p):
        dx, dy, dz, ox, oy, oz = p[3:9]
        return np.array([[dx, ox, oy], [ox, dy, oz], [oy, oz, dz]])

    def res(p):
        return r - np.linalg.norm((ys + p[:3]) @ mat(p).T, axis=1)

    box_lo = np.r_[[-BOX_OFFSET] * 3, [BOX_DIAG[0]] * 3, [-BOX_OFFDIAG] * 3]
    box_hi = np.r_[[BOX_OFFSET] * 3, [BOX_DIAG[1]] * 3, [BOX_OFFDIAG] * 3]
    p0 = np.clip(np.r_[-sph.center, 1, 1, 1, 0, 0, 0], box_lo + 1e-6, box_hi - 1e-6)
    out = least_squares(res, p0, method="trf", bounds=(box_lo, box_hi),
                        max_nfev=ITERATIONS * (len(p0) + 1),
                        x_scale=np.r_[[100.0] * 3, [0.1] * 6])
    lo = np.r_[[-OFFSET_MAX] * 3, [DIAG_BOUNDS[0]] * 3, [-OFFDIAG_MAX] * 3]
    hi = np.r_[[OFFSET_MAX] * 3, [DIAG_BOUNDS[1]] * 3, [OFFDIAG_MAX] * 3]
    on_box = [nm for nm, v, a, b in zip(names_of(), out.x, box_lo, box_hi)
              if min(v - a, b - v) < 1e-4 * (b - a)]
    bad = [nm for nm, v, a, b in zip(names_of(), out.x, lo, hi) if not a < v < b]
    if not RADIUS_BOUNDS[0] < r < RADIUS_BOUNDS[1]:
        bad.append("radius")
    M = mat(out.x)
    rms = float(np.sqrt(np.mean((r - np.linalg.norm((y + out.x[:3]) @ M.T, axis=1)) ** 2)))
    return EllipsoidFit(out.x[:3].copy(), M, r, rms, on_box, not bad)


def names_of() -> list[str]:
    """The ellipsoid's parameters in ArduPilot's order."""
    return ["offset_x", "offset_y", "offset_z", "diag_x", "diag_y", "diag_z", "offdiag_x",
            "offdiag_y", "offdiag_z"]
