"""The advice table calibrate reads."""

from fprlog.model.parameters import IMU_PARAMS
from fprlog.plan.advice import add_plan_advice, advice, load_table
from fprlog.plan.library import BLOCKS

TABLE = {"vehicles": {"multirotor": {"accel_gain_z": {
    "block": "pumps", "text": "vertical pumps", "sigma": 0.004, "shown": "0.4 %",
    "plan_s": 148.0}}}}


def test_advice_names_the_block_and_its_sigma():
    text = advice("multirotor", "accel_gain_z", TABLE)
    assert text.startswith("vertical pumps (block pumps of the 148 s flight")
    assert "predicts 1-sigma 0.4 %" in text
    assert advice("fixed_wing", "accel_gain_z", TABLE) == ""
    assert advice(None, "accel_gain_z", TABLE) == ""


def test_add_plan_advice_only_to_parameters_not_identified():
    params = {n: {"identifiable": n != "accel_gain_y"} for n in IMU_PARAMS}
    params["accel_gain_x"]["identifiable"] = False
    add_plan_advice(params, "fixed_wing")
    assert all("fly" not in p for n, p in params.items() if p["identifiable"])
    # accel_gain_x is in the shipped fixed-wing plan's reach, accel_gain_y is not
    assert "block speed_steps" in params["accel_gain_x"]["fly"]
    assert "fly" not in params["accel_gain_y"]


def test_the_shipped_table_names_library_blocks_of_its_class():
    t = load_table()
    assert set(t["vehicles"]) == {"fixed_wing", "multirotor"}
    for vehicle, entries in t["vehicles"].items():
        assert set(entries) <= set(IMU_PARAMS)
        for e in entries.values():
            assert BLOCKS[e["block"]].vehicle == vehicle
            assert e["text"] == BLOCKS[e["block"]].text and e["sigma"] > 0
    assert "provenance" in t and "bench_plan.py" in t["provenance"]["command"]
