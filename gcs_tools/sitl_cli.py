"""`quadsitl sitl`: the launcher's command line (gcs_tools/sitl.py starts the processes).

    quadsitl sitl                       # one vehicle, lockstep paced to wall clock
    quadsitl sitl --count 3 --speed max # three vehicles, instance i: every port + i, sysid i + 1

The vehicle options are checked here with the plant's and firmware's own parsers, so a typo is
a usage error (exit 2) before anything starts. `quadsitl fly` takes the same options.

Home, as PX4 SITL: ``--home LAT,LON,ALT`` (degrees, metres AMSL), else the environment's
PX4_HOME_LAT / PX4_HOME_LON / PX4_HOME_ALT, each on its own (one not set keeps the plant's
default for that coordinate), else the plant's default (Brasilia, DESIGN.md). The option wins
over the environment; a bad value is a usage error naming the option or the variable.
"""
from __future__ import annotations

import argparse
import math
import os
import signal
import sys
import threading
from pathlib import Path

from firmware_py.storage.param_table import TABLE as PARAM_TABLE
from firmware_py.storage.params import parse_setting
from quadsitl_common.controllers import controller_params
from sitl_plant import airframes
from sitl_plant import options as plant_options
from sitl_plant.plant import DEFAULT_HOME

from .sitl import Fleet, FleetOptions, SitlError


def add_fleet_args(ap, *, count: bool = True) -> None:
    """Options of the vehicles, shared by `quadsitl sitl` and `quadsitl fly`."""
    if count:
        ap.add_argument("--count", type=int, default=1, help="number of vehicles (instance i: ports + i, sysid i+1)")
    ap.add_argument("--instance", dest="instance_base", type=int, default=0, metavar="N",
                    help="first instance number (default 0)")
    ap.add_argument("--speed", type=_speed, default=None,
                    help="S x wall clock or 'max' (default: 1 for sitl, max for fly)")
    ap.add_argument("--realtime", action="store_true", help="wall-clock plant and firmware instead of lockstep")
    ap.add_argument("--airframe", type=_airframe, default="savs", help="plant airframe preset or JSON path (default savs)")
    ap.add_argument("--board", choices=("pixhawk", "mega2560"), default="pixhawk")
    ap.add_argument("--controller", type=_controller, default=None, metavar="NAME",
                    help="lqr (gain table), ismc, smc, pd, lead, pid, pid-opt and their variants "
                         "(-sat, -track, -dob, ...: quadsitl_common/controllers.py); default: what "
                         "the EEPROM holds (lqr when blank); a --param overrides its settings")
    ap.add_argument("--seed", type=int, default=0, help="noise seed; vehicle i uses seed + i")
    ap.add_argument("--home", type=_home, default=_HOME_FROM_ENV, metavar="LAT,LON,ALT",
                    help="home [deg, deg, m AMSL] (default: PX4_HOME_LAT/LON/ALT from the "
                         "environment, each one not set the plant's default %s)" % ",".join(map(str, DEFAULT_HOME)))
    ap.add_argument("--wind", type=_wind, default=None, metavar="N,E,D", help="constant wind [m/s NED]")
    ap.add_argument("--workdir", default=None, help="EEPROM images and logs (default ./sitl-run)")
    ap.add_argument("--wipe", action="store_true", help="start from erased EEPROMs")
    ap.add_argument("--param", type=_param, action="append", default=[], metavar="NAME=VALUE",
                    help="vehicle parameter at boot")
    ap.add_argument("--no-pin", action="store_true", help="let the OS place the processes")
    ap.add_argument("--plant-arg", action="append", default=[], help="extra plant option (repeatable)")
    ap.add_argument("--firmware-arg", action="append", default=[], help="extra firmware option (repeatable)")
    ap.add_argument("--signing-key", type=_signing_key, default=None, metavar="FILE",
                    help="MAVLink 2 signing key of every vehicle (64 hex characters or a MAVProxy "
                         "passphrase): the firmware's --signing-key-file; tools then need --signing-key")
    ap.add_argument("--sim-port-base", type=int, default=None, help=argparse.SUPPRESS)
    ap.add_argument("--gcs-port-base", type=int, default=None, help="GCS port of the first vehicle (default 14550 + instance)")
    ap.add_argument("--api-port-base", type=int, default=None, help="API port of the first vehicle (default 14540 + instance)")
    ap.add_argument("--ready-timeout", type=float, default=120.0, help="seconds to wait for the vehicles to be ready")


# the options are checked here with the plant's and firmware's own parsers, so a typo is a
# usage error (exit 2) before anything starts; the text is passed on as given
def _controller(text: str) -> str:
    try:
        controller_params(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return text


HOME_ENV = ("PX4_HOME_LAT", "PX4_HOME_LON", "PX4_HOME_ALT")
_HOME_FROM_ENV = "\0environment"       # argparse converts a string default: the environment is read then
_HOME_LIMITS = ((-90.0, 90.0, "latitude", "deg"), (-180.0, 180.0, "longitude", "deg"),
                (-1000.0, 10000.0, "altitude", "m AMSL"))


def home_from_environment(environ=os.environ) -> str | None:
    """The home PX4_HOME_* give ("LAT,LON,ALT", a coordinate not set taken from the plant's
    default), or None when none is set. ValueError naming the variable when one is bad."""
    if not any(environ.get(name, "").strip() for name in HOME_ENV):
        return None
    vals = []
    for name, default, (lo, hi, what, unit) in zip(HOME_ENV, DEFAULT_HOME, _HOME_LIMITS):
        text = environ.get(name, "").strip()
        try:
            v = float(text) if text else default
        except ValueError:
            raise ValueError(f"{name}={text!r} is not a number ({what} in {unit})") from None
        if not (math.isfinite(v) and lo <= v <= hi):
            raise ValueError(f"{name}={text!r}: {what} must be in {lo:g}..{hi:g} {unit}")
        vals.append(v)
    return ",".join(repr(v) for v in vals)


def _home(text: str) -> str | None:
    if text == _HOME_FROM_ENV:
        try:
            return home_from_environment()
        except ValueError as exc:
            raise argparse.ArgumentTypeError(f"not given, and {exc}") from None
    try:
        vals = plant_options.floats(3)(text)
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(f"{text!r}: give LAT,LON,ALT (deg, deg, m AMSL); "
                                         f"write --home=-15.79,-47.88,1172 when LAT is negative") from None
    for v, (lo, hi, what, unit) in zip(vals, _HOME_LIMITS):
        if not lo <= v <= hi:
            raise argparse.ArgumentTypeError(f"{text!r}: {what} {v:g} outside {lo:g}..{hi:g} {unit}")
    return ",".join(repr(v) for v in vals)


def _wind(text: str) -> str:
    try:
        plant_options.floats(3)(text)
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(f"{text!r}: give three finite numbers N,E,D in m/s") from None
    return text


def _param(text: str) -> str:
    try:
        parse_setting(text, PARAM_TABLE)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc).removeprefix("--param ")) from None
    return text


def _airframe(text: str) -> str:
    try:
        airframes.load(text)
    except airframes.AirframeError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return text


def _signing_key(text: str) -> str:
    from quadsitl_common.signing_key import SigningKeyError, read_key_file
    try:
        read_key_file(text)
    except SigningKeyError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return str(Path(text).resolve())           # the firmware runs in the workdir


def _speed(text: str) -> str:
    plant_options.speed(text)
    return text


def fleet_options(args, *, default_speed: str, workdir: str = "sitl-run") -> FleetOptions:
    return FleetOptions(count=getattr(args, "count", 1), instance_base=args.instance_base,
                        speed=args.speed or default_speed, realtime=args.realtime, airframe=args.airframe, home=args.home,
                        board=args.board, controller=args.controller, seed=args.seed, wind=args.wind,
                        workdir=Path(args.workdir or workdir), wipe=args.wipe, pin=not args.no_pin,
                        params=list(args.param), plant_args=list(args.plant_arg),
                        firmware_args=list(args.firmware_arg) + _signing_args(args), sim_port_base=args.sim_port_base,
                        gcs_port_base=args.gcs_port_base, api_port_base=args.api_port_base)


def _signing_args(args) -> list[str]:
    return ["--signing-key-file", args.signing_key] if args.signing_key else []


def run_sitl(args) -> int:
    """`quadsitl sitl`: start, wait until ready, print how to connect, run until Ctrl-C."""
    if args.count < 1 or args.count > 50:
        print("quadsitl sitl: error: --count must be in 1..50", file=sys.stderr)
        return 2
    fleet = Fleet(fleet_options(args, default_speed="1"), echo=args.verbose)
    stop = threading.Event()
    old = {s: signal.signal(s, lambda *_: stop.set()) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        fleet.start()
        fleet.wait_ready(args.ready_timeout, stop)
        print(f"quadsitl sitl: {args.count} vehicle{'s' if args.count > 1 else ''} ready "
              f"({'real time' if args.realtime else 'lockstep, speed ' + fleet.o.speed}); Ctrl-C stops\n"
              + fleet.table(), flush=True)
        while not stop.is_set():
            why = fleet.failure()
            if why:
                print(f"quadsitl sitl: error: {why}", file=sys.stderr)
                return 1
            stop.wait(0.2)
        return 0
    except SitlError as exc:
        if stop.is_set():                   # Ctrl-C while starting: the children stopped on it too
            print("quadsitl sitl: interrupted", file=sys.stderr)
            return 130
        print(f"quadsitl sitl: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("quadsitl sitl: interrupted", file=sys.stderr)
        return 130
    finally:
        fleet.stop()
        for s, h in old.items():
            signal.signal(s, h)
        print("quadsitl sitl: stopped", file=sys.stderr)


def register(sub) -> None:
    ap = sub.add_parser("sitl", help="start plant + firmware for N vehicles and keep them running",
                        description="The SITL launcher: plant + firmware processes for one or more vehicles, "
                                    "like PX4's `make px4_sitl` / `sitl_multiple_run.sh`.")
    add_fleet_args(ap)
    ap.add_argument("-v", "--verbose", action="store_true", help="echo the vehicles' logs to the terminal")
    ap.set_defaults(func=run_sitl)


def main(argv=None) -> int:
    """`quadsitl-sitl` (kept for scripts written against it): the same as `quadsitl sitl`."""
    ap = argparse.ArgumentParser(prog="quadsitl-sitl")
    sub = ap.add_subparsers(dest="cmd")
    register(sub)
    return run_sitl(sub.choices["sitl"].parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
