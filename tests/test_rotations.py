"""fprlog.rotations: Euler (ZYX) <-> DCM (body -> NED) <-> quaternion (w first, Hamilton)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from fprlog.rotations import (dcm2euler, elementary_dcm, euler2dcm, euler2quat, quat2dcm,
                              quat2euler, rotvec2dcm, wrap_pi)

D = np.radians

#: (roll, pitch, yaw) deg, the expected Euler angles back (deg) when they differ (yaw wrap),
#: and the round-trip tolerance (rad): near pitch +-90 deg the roll and yaw separate badly
#: (asin has slope 1 / cos(pitch) there, 570 at 89.9 deg)
REFERENCE = [
    pytest.param((0.0, 0.0, 0.0), None, 1e-15, id="level"),
    pytest.param((10.0, -20.0, 30.0), None, 1e-15, id="generic"),
    pytest.param((-170.0, 60.0, -120.0), None, 1e-14, id="inverted-ish"),
    pytest.param((5.0, 89.9, 40.0), None, 1e-12, id="pitch+89.9"),
    pytest.param((-5.0, -89.9, -40.0), None, 1e-12, id="pitch-89.9"),
    pytest.param((0.0, 0.0, 179.999), None, 1e-15, id="yaw-below-180"),
    pytest.param((0.0, 0.0, -179.999), None, 1e-15, id="yaw-above-minus-180"),
    pytest.param((0.0, 0.0, 190.0), (0.0, 0.0, -170.0), 1e-14, id="yaw-wraps"),
]


def _angle_err(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Absolute angle differences (rad), modulo 2 pi."""
    return np.abs(wrap_pi(np.asarray(a) - np.asarray(b) + 0.0))


@pytest.mark.parametrize("deg,back,tol_rad", REFERENCE)
def test_reference_round_trips(deg, back, tol_rad):
    e = D(np.array([deg]))
    want = e if back is None else D(np.array([back]))
    C = euler2dcm(e)
    q = euler2quat(e)
    assert np.max(_angle_err(dcm2euler(C), want)) <= tol_rad
    assert np.max(_angle_err(quat2euler(q), want)) <= tol_rad
    np.testing.assert_allclose(quat2dcm(q), C, rtol=0, atol=1e-15)  # dimensionless
    np.testing.assert_allclose(C, Rotation.from_euler("ZYX", e[:, ::-1]).as_matrix(), atol=1e-15)


def test_yaw_at_plus_minus_180_deg():
    C = euler2dcm(np.array([[0.0, 0.0, np.pi], [0.0, 0.0, -np.pi]]))
    np.testing.assert_allclose(C[0], C[1], atol=1e-15)
    yaw = dcm2euler(C)[:, 2]
    np.testing.assert_allclose(np.abs(yaw), np.pi, atol=1e-15)  # rad; atan2 gives +-pi
    assert wrap_pi(np.pi) == -np.pi and wrap_pi(-np.pi) == -np.pi


def test_frame_convention_body_to_ned():
    """Pitch up 90 deg points the body x axis up (-down); yaw 90 deg points it east."""
    x_body = np.array([1.0, 0.0, 0.0])
    np.testing.assert_allclose(euler2dcm([0.0, np.pi / 2, 0.0])[0] @ x_body, [0, 0, -1], atol=1e-15)
    np.testing.assert_allclose(euler2dcm([0.0, 0.0, np.pi / 2])[0] @ x_body, [0, 1, 0], atol=1e-15)
    c = np.cos(np.pi / 4)
    np.testing.assert_allclose(quat2euler([[c, 0, 0, c]]), [[0, 0, np.pi / 2]], atol=1e-12)  # rad
    for axis in range(3):
        angle = np.array([0.3])
        np.testing.assert_allclose(elementary_dcm(axis, angle)[0],
                                   Rotation.from_rotvec(0.3 * np.eye(3)[axis]).as_matrix(),
                                   atol=1e-15)


def test_against_scipy_on_random_rotations():
    rng = np.random.default_rng(9)
    e = np.column_stack([rng.uniform(-np.pi, np.pi, 500), rng.uniform(-1.5, 1.5, 500),
                         rng.uniform(-np.pi, np.pi, 500)])
    C = euler2dcm(e)
    np.testing.assert_allclose(C, Rotation.from_euler("ZYX", e[:, ::-1]).as_matrix(), atol=1e-14)
    np.testing.assert_allclose(dcm2euler(C), e, atol=1e-9)  # rad
    q = rng.normal(size=(500, 4))  # any norm: quat2euler and quat2dcm normalise
    ypr = Rotation.from_quat(q[:, [1, 2, 3, 0]]).as_euler("ZYX")
    np.testing.assert_allclose(quat2euler(q), ypr[:, ::-1], atol=1e-9)  # rad
    np.testing.assert_allclose(quat2dcm(q), Rotation.from_quat(q[:, [1, 2, 3, 0]]).as_matrix(),
                               atol=1e-14)
    phi = rng.normal(size=(50, 3)) * np.r_[np.full(25, 0.5), np.full(25, 1e-6)][:, None]
    np.testing.assert_allclose(rotvec2dcm(phi), Rotation.from_rotvec(phi).as_matrix(), atol=1e-15)


def test_zero_quaternion_gives_nan_and_complex_angles_pass():
    assert np.isnan(quat2euler(np.zeros((1, 4)))).all()
    e = np.array([[0.1 + 1e-20j, -0.2, 0.3]])  # complex-step input keeps its dtype
    q = euler2quat(e)
    assert q.dtype == complex
    np.testing.assert_allclose(q.real, euler2quat(e.real), atol=0)


def test_shapes():
    assert euler2dcm(np.zeros(3)).shape == (1, 3, 3)
    assert dcm2euler(np.eye(3)).shape == (1, 3)
    assert euler2quat(np.zeros((5, 3))).shape == (5, 4)
    assert quat2dcm(np.array([1.0, 0, 0, 0])).shape == (1, 3, 3)


try:
    from hypothesis import given, settings
    from hypothesis import strategies as st
except ImportError:  # pragma: no cover - hypothesis is a test extra
    given = None

if given is not None:
    _angle = st.floats(-np.pi + 1e-9, np.pi - 1e-9)
    _pitch = st.floats(-np.radians(89.9), np.radians(89.9))

    @settings(max_examples=300, deadline=None)
    @given(_angle, _pitch, _angle)
    def test_round_trips_property(roll, pitch, yaw):
        """Euler -> DCM -> Euler and Euler -> quaternion -> Euler within 2e-12 rad for
        |pitch| <= 89.9 deg; the quaternion's DCM equals the Euler one to 1e-15."""
        e = np.array([[roll, pitch, yaw]])
        assert np.max(_angle_err(dcm2euler(euler2dcm(e)), e)) <= 2e-12
        assert np.max(_angle_err(quat2euler(euler2quat(e)), e)) <= 2e-12
        np.testing.assert_allclose(quat2dcm(euler2quat(e)), euler2dcm(e), rtol=0, atol=2e-15)
