"""DataFlashReader's compass streams: MAG (I field) or MAG/MAG2/MAG3, ArduPilot's correction
undone with PARM and the logged motor offset; learned offsets; CTUN/BAT/CURR motor load."""

from __future__ import annotations

import numpy as np
import pytest

from fprlog.flightlog import MAG_COLUMNS
from fprlog.io import read_log
from fprlog.rotations import euler2dcm

OFS2 = np.array([-80.0, 55.0, 130.0])
DIA2 = np.array([0.96, 1.04, 1.02])
ODI2 = np.array([0.015, -0.02, 0.03])
M2 = np.array([[DIA2[0], ODI2[0], ODI2[1]], [ODI2[0], DIA2[1], ODI2[2]],
               [ODI2[1], ODI2[2], DIA2[2]]])
MOT2 = np.array([4.0, -2.0, 6.0])     # per amp (COMPASS_MOTCT 2)


def _raw_field(n: int) -> np.ndarray:
    yaw = np.linspace(0.0, 2 * np.pi, n)
    c_bn = np.transpose(euler2dcm(np.column_stack([0.3 * np.sin(yaw), 0.1 + 0 * yaw, yaw])),
                        (0, 2, 1))
    return c_bn @ np.array([220.0, 10.0, -380.0]) + np.array([40.0, -70.0, 15.0])


def _text_log(path, n=60, learned=False):
    """ArduCopter 4.x-like text log: compass 1 (the second, parameters COMPASS_*2) corrected in
    flight with current compensation; compass 0 without parameters beyond its offsets."""
    raw = _raw_field(n)
    amps = np.linspace(2.0, 30.0, n)
    ofs = np.tile(OFS2, (n, 1))
    if learned:
        ofs[n // 2:] += [25.0, 0.0, -10.0]          # COMPASS_LEARN moved the offsets
    mo = amps[:, None] * MOT2
    corrected = (raw + ofs) @ M2.T + mo
    lines = [
        "FMT, 128, 89, FMT, BBnNZ, Type,Length,Name,Format,Columns",
        "FMT, 129, 23, PARM, QNf, TimeUS,Name,Value",
        "FMT, 130, 40, MAG, QBhhhhhhhhhBI, TimeUS,I,MagX,MagY,MagZ,OfsX,OfsY,OfsZ,MOX,MOY,MOZ,"
        "Health,S",
        "FMT, 131, 40, CTUN, Qfff, TimeUS,ThI,ABst,ThO",
        "FMT, 132, 40, BAT, QBfff, TimeUS,Instance,Volt,VoltR,Curr",
        "PARM, 1000, COMPASS_OFS_X, 10", "PARM, 1000, COMPASS_OFS_Y, 0",
        "PARM, 1000, COMPASS_OFS_Z, 0", "PARM, 1000, COMPASS_MOTCT, 2",
    ] + [f"PARM, 1000, COMPASS_{g}2_{a}, {v[i]}" for g, v in (("OFS", OFS2), ("DIA", DIA2),
                                                              ("ODI", ODI2), ("MOT", MOT2))
         for i, a in enumerate("XYZ")]
    for k in range(n):
        t = 1_000_000 + 100_000 * k
        c = np.round(corrected[k]).astype(int)
        o, m = np.round(ofs[k]).astype(int), np.round(mo[k]).astype(int)
        lines.append(f"MAG, {t}, 1, {c[0]}, {c[1]}, {c[2]}, {o[0]}, {o[1]}, {o[2]}, {m[0]}, "
                     f"{m[1]}, {m[2]}, {0 if k == 7 else 1}, {t}")
        r0 = np.round(raw[k] + [10.0, 0, 0]).astype(int)
        lines.append(f"MAG, {t}, 0, {r0[0]}, {r0[1]}, {r0[2]}, 10, 0, 0, 0, 0, 0, 1, {t}")
        lines.append(f"CTUN, {t}, 0.5, 0, {0.3 + 0.001 * k}")
        lines.append(f"BAT, {t + 500}, 0, 16.0, 16.2, {amps[k]}")
    path.write_text("\n".join(lines) + "\n")
    return raw, amps


@pytest.mark.parametrize("learned", [False, True])
def test_mag_instances_undone_with_logged_motor_offset(tmp_path, learned):
    path = tmp_path / "copter.log"
    raw, amps = _text_log(path, learned=learned)
    flog = read_log(path)
    assert [(s.source, s.instance) for s in flog.mag] == [("MAG[0]", 0), ("MAG[1]", 1)]
    s0, s1 = flog.mag
    np.testing.assert_allclose(s0.stack(MAG_COLUMNS), raw, atol=0.6)
    keep = np.arange(len(raw)) != 7                     # Health 0: dropped and counted
    assert len(s1) == len(raw) - 1 and s1.notes["unhealthy"] == 1
    # int16 rounding of the corrected field, offsets and motor offset: within ~1.5 mGauss
    np.testing.assert_allclose(s1.stack(MAG_COLUMNS), raw[keep], atol=1.6)
    assert s1.notes["undone"] is True and s1.notes["logged_units"] == "mGauss"
    assert s1.notes["calibration_in_effect"]["COMPASS_MOT2_Z"] == 6.0
    assert s1.notes["calibration_in_effect"]["COMPASS_MOTCT"] == 2.0
    assert ("offsets" in s1.notes) is learned
    load = flog.extra["motor_load"]
    assert load.source == "CTUN+BAT"
    np.testing.assert_allclose(load["throttle"][:3], [0.3, 0.301, 0.302], rtol=1e-6)
    # BAT 0.5 ms after CTUN: interpolated onto the CTUN times, NaN before the first BAT
    assert np.isnan(load["current"][0])
    np.testing.assert_allclose(load["current"][1:], amps[1:], atol=0.01)


#: (source, instance, samples, spikes dropped, COMPASS_OFS*_X in effect, ThO in 0..1)
REAL_MAG = {
    "dkla_log171.bin": ([("MAG[0]", 0, 2384, 0, -97.79155731201172),
                         ("MAG2[1]", 1, 2383, 1, -141.84335327148438),
                         ("MAG3[2]", 2, 2379, 4, 0.0)], "CTUN+CURR"),
    "uob_2023-07-06_10-12-18.bin": ([("MAG[0]", 0, 980, 0, 13.84937572479248),
                                     ("MAG[1]", 1, 980, 0, 0.0)], "CTUN+BAT"),
}


@pytest.mark.realdata
@pytest.mark.parametrize("name", sorted(REAL_MAG))
def test_real_dataflash_mag_inventory(real_log, name):
    flog = read_log(real_log(name))
    want, load_source = REAL_MAG[name]
    got = [(s.source, s.instance, len(s), s.notes["spikes"],
            s.notes["calibration_in_effect"][f"COMPASS_OFS{'' if i == 0 else i + 1}_X"])
           for i, s in enumerate(flog.mag)]
    assert got == want
    for s in flog.mag:
        assert s.notes["undone"] is True and s.notes["saturated"] == 0
        assert 250.0 < np.median(np.linalg.norm(s.stack(MAG_COLUMNS), axis=1)) < 1000.0
    load = flog.extra["motor_load"]
    assert load.source == load_source and list(load.columns) == ["throttle", "current"]
    assert 0.0 <= np.nanmin(load["throttle"]) and np.nanmax(load["throttle"]) <= 1.0
    assert 0.0 < np.nanmax(load["current"]) < 200.0
