"""The configured lever arm from the log's parameters, and its estimate on a short flight."""

import numpy as np
import pytest

from fprlog.calibrate import calibrate_log
from fprlog.calibrate.gps_lever import configured_lever
from fprlog.calibrate.histories import build_histories, histories_of, lever_values
from fprlog.sim import simulate_flight

TRUE_LEVER = (0.3, 0.05, -0.2)


@pytest.mark.parametrize("params, autopilot, lever, names", [
    ({"GPS_POS1_X": 0.3, "GPS_POS1_Y": 0.05, "GPS_POS1_Z": -0.2, "INS_POS1_X": 0.1,
      "INS_POS1_Z": 0.05}, "ardupilot", (0.2, 0.05, -0.25), "GPS_POS1_X"),
    ({"GPS1_POS_X": 0.4, "GPS1_POS_Y": 0.0, "GPS1_POS_Z": 0.0, "GPS_POS1_X": 9.0},
     "ardupilot", (0.4, 0.0, 0.0), "GPS1_POS_X"),
    ({"EKF2_GPS_POS_X": 0.5, "EKF2_GPS_POS_Y": 0.0, "EKF2_GPS_POS_Z": -0.1,
      "EKF2_IMU_POS_X": 0.1, "EKF2_IMU_POS_Y": 0.0, "EKF2_IMU_POS_Z": 0.0, "GPS_POS1_X": 9.0},
     "px4", (0.4, 0.0, -0.1), "EKF2_GPS_POS_X"),
])
def test_configured_lever_is_gps_less_imu_position(params, autopilot, lever, names):
    c = configured_lever(params, autopilot)
    assert np.allclose(c.lever_m, lever)
    assert c.gps_params[0] == names and c.note is None


@pytest.mark.parametrize("autopilot, instance, lever, imu_names", [
    ("ardupilot", 0, (0.2, 0.05, -0.25), "INS_POS1_X"),
    ("ardupilot", 1, (0.3, 0.0, -0.2), "INS_POS2_X"),
    ("ardupilot", 2, (0.3, 0.05, -0.2), None),
    ("px4", 1, (0.2, 0.0, -0.1), "EKF2_IMU_POS_X"),
])
def test_configured_lever_subtracts_the_calibrated_imus_position(autopilot, instance, lever,
                                                                imu_names):
    """INS_POS{k+1} for ArduPilot's IMU k (none logged for the third: 0); PX4 has one."""
    params = {"GPS_POS1_X": 0.3, "GPS_POS1_Y": 0.05, "GPS_POS1_Z": -0.2, "INS_POS1_X": 0.1,
              "INS_POS1_Z": 0.05, "INS_POS2_X": 0.0, "INS_POS2_Y": 0.05, "INS_POS2_Z": 0.0,
              "EKF2_GPS_POS_X": 0.3, "EKF2_GPS_POS_Z": -0.1, "EKF2_IMU_POS_X": 0.1}
    c = configured_lever(params, autopilot, instance)
    assert np.allclose(c.lever_m, lever)
    assert (c.imu_params[0] if c.imu_params else None) == imu_names


def test_no_parameters_means_zero_with_a_note():
    c = configured_lever({"INS_GYROFFS_X": 0.0}, "ardupilot")
    assert np.array_equal(c.lever_m, np.zeros(3)) and c.gps_params is None
    assert "no GPS_POS1_X|Y|Z" in c.note
    assert "no EKF2_GPS_POS_X|Y|Z" in configured_lever({}, "px4").note


def test_the_simulated_declaration_is_read_back():
    flight = simulate_flight("plane", seed=4, duration_s=20.0, gps_lever=TRUE_LEVER)
    assert np.allclose(configured_lever(flight.log.params, "ardupilot").lever_m, TRUE_LEVER)
    hidden = simulate_flight("plane", seed=4, duration_s=20.0, gps_lever=TRUE_LEVER,
                             gps_lever_declared=False)
    assert configured_lever(hidden.log.params, "ardupilot").gps_params is None


LEVER = (0.4, 0.25, -0.35)


@pytest.fixture(scope="module")
def copter_cal():
    """Two minutes of the multirotor's manoeuvres with an antenna offset of tens of
    centimetres the log does not declare, calibrated (the fit starts at 0)."""
    flight = simulate_flight("copter", seed=21, noise="mems", duration_s=120.0,
                             gps_lever=LEVER, gps_lever_declared=False)
    return flight, calibrate_log(flight.log)


def test_lever_estimated_on_a_short_flight(copter_cal):
    """The axes the flight identifies within 3 of their sigmas of the truth (a sign or axis
    mix-up would be off by many); the others held at the configured value, saying why."""
    flight, cal = copter_cal
    lever = LEVER
    block = cal.report["gps_lever"]
    assert block["configured"]["lever_m"] == [0.0, 0.0, 0.0] and block["configured"]["note"]
    par = block["parameters"]
    assert par["gps_lever_z"]["identifiable"]
    for a, truth in zip("xyz", lever):
        p = par[f"gps_lever_{a}"]
        if p["identifiable"]:
            assert abs(p["estimate"] - truth) < 3 * p["sigma"], (a, p)
        else:
            assert p["held"] and p["estimate"] is None and "held at the configured" in p["reason"]


def test_rebuilt_histories_use_the_results_lever_arm(copter_cal):
    """The report's histories rebuilt from the saved result put the GPS at the antenna as the
    fit did: the estimate where identified, the configured value (0) where held."""
    flight, cal = copter_cal
    lev = lever_values(cal.report)
    par = cal.report["gps_lever"]["parameters"]
    for a in "xyz":
        p = par[f"gps_lever_{a}"]
        assert lev[f"gps_lever_{a}"] == (p["estimate"] if p["identifiable"] else p["configured"])
    assert lever_values({}) == {}

    def vel_rmse(result):
        """RMS GPS velocity residual (m/s) of the histories rebuilt from ``result``."""
        res = [t.residual for t in build_histories(result, log=flight.log).outputs
               if t.channel in ("vel_n", "vel_e", "vel_d")]
        return float(np.sqrt(np.mean(np.concatenate(res) ** 2)))

    fitted = np.sqrt(np.mean(np.concatenate([t.residual for t in histories_of(cal).outputs
                                             if t.channel in ("vel_n", "vel_e", "vel_d")]) ** 2))
    with_lever = vel_rmse(cal.report)
    without = vel_rmse({k: v for k, v in cal.report.items() if k != "gps_lever"})
    assert with_lever < without and abs(with_lever - fitted) < abs(without - fitted), (
        with_lever, without, fitted)
