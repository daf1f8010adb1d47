"""``--fail-on``: parsing with units, the checks, and the exit-4 error."""

from __future__ import annotations

import math

import pytest

from fprlog.errors import ThresholdExceededError, exit_code_for
from fprlog.thresholds import check_thresholds, enforce_thresholds, parse_fail_on


def _params(**values):
    out = {}
    for name, v in values.items():
        unit = "rad/s" if name.startswith("gyro_bias") else "m/s^2" if "bias" in name else "1"
        out[name] = {"value": v, "sigma": 1e-4, "unit": unit, "identifiable": True}
    return out


def test_units_convert_to_si():
    th = parse_fail_on("gyro_bias>0.5deg/s, accel_bias > 20mg, gyro_gain_z>=2%, "
                       "accel_gain>500ppm, gyro_bias_y>3mrad/s, accel_bias_x>0.2m/s^2")
    assert [t.target for t in th] == ["gyro_bias", "accel_bias", "gyro_gain_z", "accel_gain",
                                      "gyro_bias_y", "accel_bias_x"]
    assert th[0].limit == pytest.approx(math.radians(0.5))
    assert th[1].limit == pytest.approx(0.020 * 9.80665)
    assert th[2].limit == pytest.approx(0.02) and th[2].op == ">="
    assert th[3].limit == pytest.approx(5e-4)
    assert th[4].limit == pytest.approx(3e-3)
    assert th[5].limit == pytest.approx(0.2)
    assert th[0].names() == ["gyro_bias_x", "gyro_bias_y", "gyro_bias_z"]
    assert th[2].names() == ["gyro_gain_z"]


def test_family_check_uses_magnitudes_and_gain_error():
    params = _params(gyro_bias_x=math.radians(-0.6), gyro_bias_y=math.radians(0.4),
                     gyro_gain_z=0.97, accel_bias_z=0.1)
    failed = check_thresholds(params, parse_fail_on("gyro_bias>0.5deg/s,gyro_gain>2%,"
                                                    "accel_bias>0.2m/s^2"))
    assert len(failed) == 2
    assert failed[0].startswith("gyro_bias_x") and "gyro_bias>0.5deg/s" in failed[0]
    assert failed[1].startswith("gyro_gain_z")


def test_strict_and_inclusive_limits():
    params = _params(gyro_gain_x=1.02)
    assert check_thresholds(params, parse_fail_on("gyro_gain_x>2.5%")) == []
    assert check_thresholds(params, parse_fail_on("gyro_gain_x>=2%"))
    assert check_thresholds(params, parse_fail_on("gyro_gain_x>0.0199"))


def test_not_identifiable_parameters_are_not_checked():
    params = _params(accel_bias_z=0.5)
    params["accel_bias_z"]["identifiable"] = False
    assert check_thresholds(params, parse_fail_on("accel_bias>0.1")) == []


def test_enforce_raises_exit_code_4_naming_the_parameters():
    params = _params(accel_bias_y=-0.3, accel_bias_x=0.05)
    with pytest.raises(ThresholdExceededError) as err:
        enforce_thresholds(params, parse_fail_on("accel_bias>0.2m/s^2"), "f.bin")
    assert exit_code_for(err.value) == 4
    assert "accel_bias_y" in str(err.value) and "accel_bias_x" not in str(err.value)
    assert str(err.value).startswith("f.bin: ")
    enforce_thresholds(params, parse_fail_on("accel_bias>0.5m/s^2"))  # passes silently


@pytest.mark.parametrize("text, needle", [
    ("gyro_bias>0.5m/s^2", "gyro_bias takes"),
    ("accel_gain>1deg/s", "accel_gain takes"),
    ("gyro_bias>0.5furlong", "unknown unit"),
    ("mag_bias>1", "cannot read"),
    ("gyro_bias<1deg/s", "cannot read"),
    ("", "no check"),
    ("gyro_bias>-1deg/s", "must not be negative"),
])
def test_bad_expressions_say_what_is_wrong(text, needle):
    with pytest.raises(ValueError, match=needle):
        parse_fail_on(text)


@pytest.mark.parametrize("expr, values, line", [
    ("gyro_bias>0.5deg/s", {"gyro_bias_x": 0.017054},
     "gyro_bias_x = 0.977 deg/s exceeds 0.5 deg/s (gyro_bias>0.5deg/s)"),
    ("gyro_bias_y>0.5deg/s", {"gyro_bias_y": -0.02},
     "gyro_bias_y = -1.15 deg/s exceeds 0.5 deg/s in magnitude (gyro_bias_y>0.5deg/s)"),
    ("accel_bias>20mg", {"accel_bias_z": 0.3},
     "accel_bias_z = 30.6 mg exceeds 20 mg (accel_bias>20mg)"),
    ("accel_bias>0.2", {"accel_bias_z": 0.3},
     "accel_bias_z = 0.3 m/s^2 exceeds 0.2 m/s^2 (accel_bias>0.2)"),
    ("gyro_gain>2%", {"gyro_gain_z": 0.97},
     "gyro_gain_z = 0.97 (gain error -3 %) exceeds 2 % (gyro_gain>2%)"),
    ("accel_gain_x>=0.03", {"accel_gain_x": 1.03},
     "accel_gain_x = 1.03 (gain error +0.03) reaches 0.03 (accel_gain_x>=0.03)"),
    ("gyro_bias>1deg/h", {"gyro_bias_x": 0.017054},
     "gyro_bias_x = 3518 deg/h exceeds 1 deg/h (gyro_bias>1deg/h)"),
    # three digits would print 0.5 exceeds 0.5: the message takes the digits it needs
    ("gyro_bias>0.5deg/s", {"gyro_bias_x": math.radians(0.5004)},
     "gyro_bias_x = 0.5004 deg/s exceeds 0.5 deg/s (gyro_bias>0.5deg/s)"),
])
def test_failures_speak_the_unit_of_the_check(expr, values, line):
    assert check_thresholds(_params(**values), parse_fail_on(expr)) == [line]
