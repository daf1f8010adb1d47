"""``fprlog simulate``: write a synthetic flight log and its truth file.

Exit codes: 0 written; 2 bad options, an unwritable output, JSBSim missing, or a sensor
the format has no message for (``--vanes`` with .tlog or .bin,
:class:`~fprlog.errors.UnsupportedOutputError`).
"""

from __future__ import annotations

import json
from pathlib import Path

import click

from fprlog.cli._options import check_outputs
from fprlog.cli.sections import SectionedCommand
from fprlog.sim.profiles import PROFILE_NAMES

__all__ = ["simulate"]

#: aircraft of the JSBSim engine (fprlog.sim.jsbsim_engine.AIRCRAFT; kept here so that the
#: CLI loads without importing the engine)
JSBSIM_AIRCRAFT = ("c172p", "c172x", "J3Cub", "F450")
TURBULENCE_LEVELS = ("none", "light", "moderate")
#: ``--help``'s sections
SECTIONS = (
    ("Flight", ["engine", "profile", "aircraft", "plan", "turbulence", "seed", "duration",
                "wind", "rest_s"]),
    ("IMU", ["noise", "imu_rate", "errors", "error_ranges", "bias_drift", "gyro_bias_ramp",
             "imus"]),
    ("GPS, attitude and air data", ["gps_rate", "att_rate", "gps_latency", "gps_lever",
                                    "gps_lever_undeclared", "aux_noise",
                                    "pressure_scale", "offset_pa", "noise_pa", "vanes"]),
    ("Output", ["fmt", "imu_message"]),
)


def _floats(value: str | None, n: tuple[int, ...], what: str):
    if value is None:
        return None
    try:
        parts = tuple(float(v) for v in value.split(","))
    except ValueError:
        parts = ()
    if len(parts) not in n:
        raise click.BadParameter(f"expected {what}, got {value!r}")
    return parts


def _plan_flight(path: Path, aircraft: str | None, duration: float | None):
    """(aircraft, duration s, schedule, home) of a plan file (``fprlog plan``)."""
    from fprlog.plan.library import AIRCRAFT_OF, schedule_from_steps
    from fprlog.plan.mission import read_mission, steps_from_items

    try:
        items, vehicle = read_mission(path)
        steps = steps_from_items(items, vehicle)
    except ValueError as exc:
        raise click.BadParameter(str(exc), param_hint="--plan") from None
    aircraft = aircraft or AIRCRAFT_OF[vehicle]
    plane = aircraft.lower() != "f450"
    if plane != (vehicle == "fixed_wing"):
        raise click.BadParameter(f"{path} is a {vehicle} plan; --aircraft {aircraft} is not",
                                 param_hint="--plan")
    schedule = schedule_from_steps(steps, vehicle)
    home = (items[0].lat, items[0].lon, items[0].alt)
    return aircraft, duration or schedule[-1].t_end, schedule, home


def _wind(ctx, param, value: str | None):
    parts = _floats(value, (2, 3), "N,E[,D] in m/s")
    if parts is not None and not all(abs(v) < float("inf") for v in parts):
        raise click.BadParameter(f"expected finite values, got {value!r}")
    return None if parts is None else (parts + (0.0,))[:3]


def _rest(ctx, param, value: str | None):
    parts = _floats(value, (2,), "PRE,POST in seconds >= 0")
    if parts is not None and not all(v >= 0 for v in parts):
        raise click.BadParameter(f"expected PRE,POST in seconds >= 0, got {value!r}")
    return parts


def _ramp(ctx, param, value: str | None):
    parts = _floats(value, (1, 3), "X,Y,Z (or one value) in rad/s per s")
    if parts is not None and not all(abs(v) < float("inf") for v in parts):
        raise click.BadParameter(f"expected finite values, got {value!r}")
    return parts


def _vec3(ctx, param, value: str | None):
    parts = _floats(value, (3,), "X,Y,Z in mGauss")
    if parts is not None and not all(abs(v) < float("inf") for v in parts):
        raise click.BadParameter(f"expected finite values, got {value!r}")
    return parts


def _lever(ctx, param, value: str | None):
    parts = _floats(value, (3,), "X,Y,Z in m (body forward, right, down)")
    if parts is not None and not all(abs(v) < float("inf") for v in parts):
        raise click.BadParameter(f"expected finite values, got {value!r}")
    return parts


def _soft_iron(ctx, param, value: str | None):
    parts = _floats(value, (6,), "XX,YY,ZZ,XY,XZ,YZ (the symmetric matrix's six entries)")
    if parts is None:
        return None
    xx, yy, zz, xy, xz, yz = parts
    return ((xx, xy, xz), (xy, yy, yz), (xz, yz, zz))


def _noise(ctx, param, value: str | None):
    if value is None:
        return None
    if value.strip().lower() == "mems":
        return "mems"
    try:
        k = float(value)
    except ValueError:
        k = -1.0
    if not k >= 0:
        raise click.BadParameter(f"expected a factor >= 0 or 'mems', got {value!r}")
    return k


def _errors(ctx, param, value: str):
    if value in ("random", "none"):
        return value
    path = Path(value)
    if not path.is_file():
        raise click.BadParameter(f"{value}: not 'random', 'none' or an existing JSON file")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise click.BadParameter(f"{value}: not readable JSON ({exc})") from None
    params = data.get("parameters", data) if isinstance(data, dict) else None
    if not isinstance(params, dict):
        raise click.BadParameter(f"{value}: expected an object of sensor parameters")
    from fprlog.sim.sensors import SensorErrors

    try:
        return SensorErrors.from_params(params)
    except (ValueError, TypeError, KeyError) as exc:
        raise click.BadParameter(f"{value}: {exc}") from None


def _positive(ctx, param, value):
    if value is not None and not value > 0:
        raise click.BadParameter(f"must be > 0, got {value}")
    return value


def _non_negative(ctx, param, value):
    if value is not None and not value >= 0:
        raise click.BadParameter(f"must be >= 0, got {value}")
    return value


def _finite(ctx, param, value):
    if value is not None and not abs(value) < float("inf"):
        raise click.BadParameter(f"must be finite, got {value}")
    return value


@click.command("simulate", cls=SectionedCommand, sections=SECTIONS)
@click.argument("out", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--engine", type=click.Choice(["own", "jsbsim"], case_sensitive=False),
              default="own", show_default=True,
              help="own: fprlog's exact kinematic profiles (--profile); jsbsim: JSBSim 6-DoF "
                   "physics on a rotating WGS-84 Earth, flown by an autopilot (--aircraft).")
@click.option("--profile", "profile", default=None,
              type=click.Choice(PROFILE_NAMES, case_sensitive=False),
              help="Own engine: the study's m1, m2, m3, or the longer plane, copter and "
                   "copter_cal (the copter flight with vertical pumps: the multirotor "
                   "calibration flight) flights.")
@click.option("--aircraft", default=None,
              type=click.Choice(JSBSIM_AIRCRAFT, case_sensitive=False),
              help="JSBSim engine: the aircraft model [default: c172p].")
@click.option("--turbulence", default=None,
              type=click.Choice(TURBULENCE_LEVELS, case_sensitive=False),
              help="JSBSim engine: Dryden turbulence (MIL-F-8785C) [default: light].")
@click.option("--seed", type=int, required=True, help="Seeds every random draw.")
@click.option("--noise", default=None, callback=_noise,
              help="IMU white noise: K x the study's sigmas (0.07 rad/s, 0.12 m/s^2), or "
                   "'mems' (0.003 rad/s, 0.03 m/s^2) [default: 1 with the own engine, mems "
                   "with jsbsim].")
@click.option("--imu-rate", type=float, default=None, callback=_positive,
              help="IMU rate, Hz [default: 20 for m1-m3, 50 for plane/copter and jsbsim].")
@click.option("--gps-rate", type=float, default=5.0, show_default=True, callback=_positive,
              help="GPS rate, Hz.")
@click.option("--att-rate", type=float, default=10.0, show_default=True, callback=_positive,
              help="Attitude (and airspeed and barometer) rate, Hz.")
@click.option("--errors", "errors", default="random", callback=_errors, show_default=True,
              help="Sensor gains/biases: random, none, or a JSON file (truth or report).")
@click.option("--error-ranges", type=click.Choice(["mems", "study"]), default="mems",
              show_default=True, help="Ranges of random errors.")
@click.option("--format", "fmt",
              type=click.Choice(["tlog", "bin", "ulg", "csv"], case_sensitive=False),
              default=None, help="Log format [default: from OUT's extension].")
@click.option("--duration", type=float, default=None, callback=_positive,
              help="Cut or extend the profile, s [default: the profile's; 180 with jsbsim].")
@click.option("--wind", default=None, callback=_wind, metavar="N,E[,D]",
              help="Constant wind in m/s, NED, the direction it blows toward (D = 0 if left "
                   "out) [default: none with the own engine, a seeded 2-7 m/s (quadrotor "
                   "1-4 m/s) with jsbsim].")
@click.option("--gps-latency", type=float, default=0.0, show_default=True,
              help="GPS fixes report the state this many seconds earlier.")
@click.option("--bias-drift", is_flag=True, help="Add a bias random walk (MEMS intensities).")
@click.option("--aux-noise", type=float, default=1.0, show_default=True,
              help="Multiplies GPS, attitude, pitot and vane noise (0 = noise-free; the "
                   "hidden pitot and vane errors stay).")
@click.option("--airspeed-ratio-error", "pressure_scale", type=float, default=None,
              callback=_positive, metavar="S",
              help="Fixed wing: the pitot's hidden pressure scale ARSPD_RATIO / true ratio "
                   "(1 = a correctly configured ratio; indicated airspeed x sqrt(S)) "
                   "[default: seeded, 0.86-1.16].")
@click.option("--pitot-offset-pa", "offset_pa", type=float, default=None, callback=_finite,
              metavar="PA",
              help="Fixed wing: the pitot's hidden residual zero offset, Pa [default: seeded, "
                   "-2..2].")
@click.option("--pitot-noise-pa", "noise_pa", type=float, default=None, callback=_non_negative,
              metavar="PA", help="Fixed wing: white noise on the differential pressure, Pa "
                                 "(times --aux-noise) [default: 3].")
@click.option("--vanes", is_flag=True,
              help="Fixed wing: fit angle-of-attack and sideslip vanes with seeded hidden "
                   "biases (+-1 deg) and scales (0.95-1.05); .ulg and .csv only (ArduPilot "
                   "logs no vane angles).")
@click.option("--rest-s", "rest_s", default=None, callback=_rest, metavar="PRE,POST",
              help="Seconds at rest on the ground before and after the flight, each "
                   "separated from it by a 30 s logging gap (taxi and take-off not logged) "
                   "[default: 0,0].")
@click.option("--gyro-bias-ramp", default=None, callback=_ramp, metavar="X,Y,Z",
              help="Linear gyro-bias change over the log, rad/s per s per axis (zero at "
                   "the flight's start) [default: 0].")
@click.option("--gps-lever", default=None, callback=_lever, metavar="X,Y,Z",
              help="The GPS antenna's hidden position relative to the IMU, m (body forward, "
                   "right, down): the GPS measures the antenna [default: 0,0,0].")
@click.option("--gps-lever-undeclared", is_flag=True,
              help="Leave that offset out of the log's parameters (GPS_POS1_X|Y|Z, PX4 "
                   "EKF2_GPS_POS_X|Y|Z): the autopilot was not told.")
@click.option("--no-compass", "no_compass", is_flag=True,
              help="Fit no magnetometer (the tlog's compass fields then hold the error-free "
                   "field, as before compasses were simulated).")
@click.option("--compass-errors", type=click.Choice(["random", "none"], case_sensitive=False),
              default="random", show_default=True,
              help="The compass's hidden errors: seeded (hard iron +-250 mGauss, soft iron "
                   "1 +- 0.06 / +-0.03, motor +-40 mGauss per throttle) or none (noise only); "
                   "the options below set single parts.")
@click.option("--compass-hard-iron", default=None, callback=_vec3, metavar="X,Y,Z",
              help="The compass's hidden hard iron b, mGauss (body FRD).")
@click.option("--compass-soft-iron", default=None, callback=_soft_iron,
              metavar="XX,YY,ZZ,XY,XZ,YZ", help="The compass's hidden soft iron A (symmetric).")
@click.option("--compass-motor", default=None, callback=_vec3, metavar="X,Y,Z",
              help="The compass's hidden motor interference c, mGauss per unit of throttle.")
@click.option("--compass-noise", type=float, default=None, callback=_non_negative,
              metavar="MGAUSS", help="The compass's white noise, mGauss [default: 1.5].")
@click.option("--compass-in-effect", type=click.Choice(["stale", "exact", "none"],
                                                       case_sensitive=False),
              default="stale", show_default=True,
              help="The COMPASS_* calibration the autopilot applies in flight (and the log "
                   "records): the exact one perturbed, the exact one, or none.")
@click.option("--plan", "plan", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Fly this calibration plan (.waypoints or .plan from `fprlog plan`) with "
                   "--engine jsbsim: its manoeuvres, home and length; the aircraft defaults to "
                   "the plan's class (c172p, F450).")
@click.option("--imus", type=click.IntRange(1, 3), default=1, show_default=True,
              help="IMU instances, each with its own hidden gains, biases and noise (tlog: "
                   "SCALED_IMU2/3; .bin: IMU instances; truth imu2, imu3).")
@click.option("--imu-message", type=click.Choice(["raw", "highres"], case_sensitive=False),
              default="raw", show_default=True,
              help="tlog IMU message: RAW_IMU (milli-g, mrad/s) or HIGHRES_IMU (float SI units).")
def simulate(out: Path, engine: str, profile: str | None, aircraft: str | None,
             turbulence: str | None, seed: int, noise, imu_rate, gps_rate, att_rate, errors,
             error_ranges, fmt, duration, wind, gps_latency, bias_drift, aux_noise,
             pressure_scale, offset_pa, noise_pa, vanes, rest_s, gyro_bias_ramp,
             gps_lever, gps_lever_undeclared, no_compass, compass_errors, compass_hard_iron,
             compass_soft_iron, compass_motor, compass_noise, compass_in_effect, imu_message,
             plan, imus) -> None:
    """Write a synthetic flight log OUT (.tlog, .bin, .ulg or .csv) and OUT's .truth.json."""
    from fprlog.sim.aiding import AirspeedNoise, GpsNoise
    from fprlog.sim.writers import check_format_holds, format_from_path, truth_path, write_log

    engine = engine.lower()
    if engine == "own":
        if profile is None:
            raise click.UsageError("--profile is required with --engine own")
        if aircraft is not None or turbulence is not None:
            raise click.UsageError("--aircraft and --turbulence need --engine jsbsim")
    elif profile is not None:
        raise click.UsageError("--profile is for --engine own; use --aircraft with jsbsim")
    if fmt is None:
        try:
            fmt = format_from_path(out)
        except ValueError as exc:
            raise click.BadParameter(str(exc), param_hint="OUT") from None
    check_outputs(("OUT", out), ("OUT's truth file", truth_path(out)))
    if imu_message.lower() != "raw" and fmt.lower() != "tlog":
        raise click.UsageError("--imu-message is for tlog output only")
    check_format_holds(fmt.lower(), vanes=vanes)
    if not gps_latency >= 0 or not aux_noise >= 0:
        raise click.UsageError("--gps-latency and --aux-noise must be >= 0")
    extra = {}
    if rest_s is not None:
        extra["rest_s"] = rest_s
    if gyro_bias_ramp is not None:
        extra["gyro_bias_ramp"] = gyro_bias_ramp
    if gps_lever is not None:
        extra.update(gps_lever=gps_lever, gps_lever_declared=not gps_lever_undeclared)
    pitot = {k: v for k, v in (("pressure_scale", pressure_scale), ("offset_pa", offset_pa))
             if v is not None}
    extra["pitot"] = pitot or "random"
    extra["vanes"] = vanes
    if noise_pa is not None:
        extra["airspeed_noise"] = AirspeedNoise(pressure_sigma=noise_pa)
    extra["compass"] = None if no_compass else _compass_spec(
        compass_errors.lower(), compass_hard_iron, compass_soft_iron, compass_motor,
        compass_noise, compass_in_effect.lower())
    if plan is not None:
        if engine != "jsbsim":
            raise click.UsageError("--plan needs --engine jsbsim")
        aircraft, duration, extra["schedule"], extra["home"] = _plan_flight(plan, aircraft,
                                                                            duration)
    try:
        if engine == "own":
            from fprlog.sim.flight import simulate_flight

            flight = simulate_flight(profile, seed=seed, noise=1.0 if noise is None else noise,
                                     errors=errors, imu_rate=imu_rate, gps_rate=gps_rate,
                                     att_rate=att_rate, airspeed_rate=att_rate,
                                     baro_rate=att_rate, duration_s=duration,
                                     wind_ned=(0.0, 0.0, 0.0) if wind is None else wind,
                                     error_ranges=error_ranges, bias_drift=bias_drift,
                                     gps=GpsNoise(latency=gps_latency), aux_noise=aux_noise,
                                     imus=imus, **extra)
        else:
            from fprlog.sim.jsbsim_engine import JsbsimUnavailable, simulate_jsbsim_flight

            try:
                flight = simulate_jsbsim_flight(
                    aircraft or "c172p", seed=seed, duration_s=duration or 180.0,
                    turbulence=(turbulence or "light").lower(), wind_ned=wind,
                    imu_rate=imu_rate or 50.0, gps_rate=gps_rate, att_rate=att_rate,
                    airspeed_rate=att_rate, baro_rate=att_rate,
                    noise="mems" if noise is None else noise,
                    errors=errors, error_ranges=error_ranges, bias_drift=bias_drift,
                    gps=GpsNoise(latency=gps_latency), aux_noise=aux_noise, imus=imus,
                    **extra)
            except JsbsimUnavailable as exc:
                click.echo(f"fprlog: error: {exc}", err=True)
                raise click.exceptions.Exit(2) from None
    except ValueError as exc:
        raise click.UsageError(str(exc)) from None
    log_path, truth_path = write_log(flight, out, fmt.lower(),
                                      imu_message=imu_message.lower())
    size = log_path.stat().st_size
    t = flight.truth
    what = (f"profile {t['profile']}" if engine == "own" else
            f"JSBSim {t['aircraft']}, {t['turbulence']['level']} turbulence")
    click.echo(f"wrote {log_path} ({fmt.lower()}, {size / 1e6:.2f} MB): {what}, "
               f"{t['duration_s']:g} s, {t['imu_samples']} IMU samples at "
               f"{t['rates_hz']['imu']:g} Hz")
    if engine == "own" and noise is None:
        click.echo("IMU noise: the source study's (0.07 rad/s, 0.12 m/s^2 per sample, 23 and 4 "
                   "times a MEMS IMU's); --noise mems gives a MEMS-grade IMU")
    if t.get("rest_windows"):
        spans = ", ".join(f"{a:g}-{b:g} s" for a, b in t["rest_windows"])
        click.echo(f"rest on the ground at {spans} (log clock), {t['rest']['gap_s']:g} s "
                   "logging gap to the flight")
    pit = t["air_data"]["pitot"]
    if pit is not None:
        click.echo(f"pitot: hidden pressure scale {pit['pressure_scale']:.4f} (indicated "
                   f"airspeed x {pit['airspeed_scale']:.4f}), offset {pit['offset_pa']:+.2f} Pa"
                   + (", vanes with hidden biases and scales" if t["air_data"]["vanes"] else ""))
    if t.get("gps_lever_m") is not None:
        click.echo("GPS antenna: hidden offset " + _vec_text(t["gps_lever_m"], "{:.3f}")
                   + " m from the IMU (body x, y, z), "
                   + ("declared in" if t["gps_lever_declared"] else "left out of")
                   + " the log's parameters")
    mag = t.get("mag")
    if mag is not None:
        click.echo("compass: hidden hard iron " + _vec_text(mag["b_mgauss"]) + " mGauss, soft "
                   "iron diagonal " + _vec_text([mag["A"][i][i] for i in range(3)], "{:.3f}")
                   + ", motor " + _vec_text(mag["c_mgauss_per_throttle"])
                   + " mGauss per throttle; field " + _vec_text(mag["field_ned_mgauss"])
                   + f" mGauss NED ({mag['field_source'].split(' (')[0]})")
    click.echo(f"wrote {truth_path} (true sensor errors and noise levels)")


def _vec_text(v, fmt: str = "{:.1f}") -> str:
    return "(" + ", ".join(fmt.format(x) for x in v) + ")"


def _compass_spec(errors: str, hard_iron, soft_iron, motor, noise, in_effect: str) -> dict:
    """The ``compass`` argument of the engines from the --compass-* options."""
    spec: dict = {"in_effect": in_effect}
    if errors == "none":
        spec.update(soft_iron=((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)),
                    hard_iron_mgauss=(0.0, 0.0, 0.0), motor_mgauss_per_throttle=(0.0, 0.0, 0.0))
    for key, value in (("hard_iron_mgauss", hard_iron), ("soft_iron", soft_iron),
                       ("motor_mgauss_per_throttle", motor), ("noise_mgauss", noise)):
        if value is not None:
            spec[key] = value
    return spec
