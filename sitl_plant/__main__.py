"""``python -m sitl_plant``: the physics process of the SITL (simulator side of the lockstep)."""
from __future__ import annotations

import argparse
import json
import math
import os
import signal
import socket
import sys
import time

from quadsitl_common.lifetime import exit_with_parent
from quadsitl_common.px4_sitl import SIM_PORT
from quadsitl_common.sim_token import TOKEN_ENV, TokenError, token_from

from . import airframes
from .environment.wind import Wind, parse_steps
from .frame import FRAMES
from .integrators import INTEGRATORS
from .lockstep import LockstepSimulator
from .options import floats, speed
from .plant import DEFAULT_HOME, InitialState, Plant
from .truth_log import TruthLog



class OneLineParser(argparse.ArgumentParser):
    """Bad options get one clear line (and exit code 2), not a usage dump."""

    def error(self, message):
        self.exit(2, f"sitl_plant: error: {message}\n")


def _positive(kind):
    def parse(text: str):
        try:
            v = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a valid {kind.__name__}") from None
        if not v > 0:
            raise argparse.ArgumentTypeError(f"must be positive, got {text!r}")
        return v
    return parse


def _nonneg_int(text: str):
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text}")
    return v


def _steps(what):
    def parse(text: str):
        try:
            return parse_steps(text, what)
        except ValueError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None
    return parse


def _override(text: str):
    key, sep, value = text.partition("=")
    if not sep:
        raise argparse.ArgumentTypeError(f"--set expects GROUP.KEY=VALUE, got {text!r}")
    try:
        return key, json.loads(value)      # numbers and [lists]
    except json.JSONDecodeError:
        return key, value                  # enum words such as square_law


def build_parser() -> argparse.ArgumentParser:
    p = OneLineParser(prog="python -m sitl_plant", description=__doc__)
    p.add_argument("--instance", type=_nonneg_int, default=0, help="instance i: every port + i")
    p.add_argument("--sim-port", type=_nonneg_int, default=None, help=f"UDP sim port (default {SIM_PORT} + instance)")
    p.add_argument("--bind", default="127.0.0.1", help="address to bind the sim port on")
    p.add_argument("--speed", type=speed, default=None, metavar="S|max",
                   help="sim time = S x wall clock, or 'max' (default: max)")
    p.add_argument("--no-lockstep", action="store_true",
                   help="real-time mode: run on the wall clock (at --speed, default 1) with the newest controls")
    p.add_argument("--airframe", default="savs", help=f"preset name ({', '.join(airframes.available())}) or JSON path")
    p.add_argument("--set", dest="overrides", type=_override, action="append", default=[],
                   metavar="GROUP.KEY=VALUE", help="override one airframe value")
    p.add_argument("--frame", choices=sorted(FRAMES), default=None, help="motor layout (default: the airframe's)")
    p.add_argument("--seed", type=_nonneg_int, default=0)
    p.add_argument("--no-noise", action="store_true", help="noise-free sensors")
    p.add_argument("--no-motor-lag", action="store_true")
    p.add_argument("--integrator", choices=sorted(INTEGRATORS), default="rk4")
    p.add_argument("--sensor-rate", type=_positive(float), default=400.0, help="sensor rate [Hz] (lockstep period)")
    p.add_argument("--substeps", type=_positive(int), default=2, help="physics sub-steps per sensor period")
    p.add_argument("--home", type=floats(3), default=DEFAULT_HOME, metavar="LAT,LON,ALT")
    p.add_argument("--wind", type=floats(3), default=(0.0, 0.0, 0.0), metavar="N,E,D",
                   help="constant wind [m/s NED]")
    p.add_argument("--wind-step", type=_steps("wind"), default=[], metavar="T:N,E,D;...",
                   help="wind velocity steps [s: m/s NED]")
    p.add_argument("--disturbance", type=_steps("disturbance"), default=[], metavar="T:AX,AY,AZ;...",
                   help="acceleration disturbance steps [s: m/s^2 NED], e.g. seed 000's 5:0.5,0,0")
    p.add_argument("--turbulence", type=float, default=0.0, metavar="SIGMA", help="turbulence std [m/s]")
    p.add_argument("--initial", type=floats(6), default=(0, 0, 0, 0, 0, 0),
                   metavar="N,E,D,ROLL,PITCH,YAW", help="initial position [m NED] and attitude [deg]")
    p.add_argument("--duration", type=_positive(float), default=None, help="stop after this much sim time [s]")
    p.add_argument("--reply-timeout", type=_positive(float), default=0.05,
                   help="resend a sample after this wall time without a reply [s]")
    p.add_argument("--truth-log", default=None, metavar="PATH.csv|PATH.npz")
    p.add_argument("--cpu", type=_nonneg_int, default=None,
                   help="run on this CPU once the firmware is found (start-up uses them all)")
    p.add_argument("--sim-token-file", default=None, metavar="PATH",
                   help=f"the sim link's session token (first line); default ${TOKEN_ENV}, which "
                        "`quadsitl sitl` sets; without one the first firmware binds and a move is "
                        "accepted only from the same host and system id (docs/notes/sim_link_trust.md)")
    return p


def pin_to(cpu: int) -> None:
    """Bind this process to one CPU (the lockstep pair alternates: one CPU beats two)."""
    try:
        os.sched_setaffinity(0, {cpu})
    except (AttributeError, OSError) as exc:
        print(f"sitl_plant: --cpu {cpu} not applied ({exc})", file=sys.stderr)


def build_plant(args, af) -> Plant:
    """The plant of these (parsed) options; the UDP process and the in-process runner share it."""
    n, e, d, roll, pitch, yaw = args.initial
    wind = Wind(args.wind, args.wind_step, args.disturbance, args.turbulence)
    return Plant(af, frame=args.frame, home=args.home, sensor_rate_hz=args.sensor_rate,
                 substeps=args.substeps, integrator=args.integrator, seed=args.seed,
                 sensor_noise=not args.no_noise, motor_lag=not args.no_motor_lag, wind=wind,
                 initial=InitialState((n, e, d), tuple(math.radians(a) for a in (roll, pitch, yaw))))


def load_airframe(args):
    """(airframe, None) or (None, the error line) for these options."""
    if args.turbulence < 0 or not math.isfinite(args.turbulence):
        return None, "--turbulence must be a finite number >= 0"
    try:
        return airframes.load(args.airframe, dict(args.overrides)), None
    except airframes.AirframeError as exc:
        return None, str(exc)


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    exit_with_parent()                      # started by a launcher: end with it
    af, problem = load_airframe(args)
    if problem:
        print(f"sitl_plant: error: {problem}", file=sys.stderr)
        return 2
    try:
        token = token_from(args.sim_token_file)
    except TokenError as exc:
        print(f"sitl_plant: error: {exc}", file=sys.stderr)
        return 2
    plant = build_plant(args, af)
    port = SIM_PORT + args.instance if args.sim_port is None else args.sim_port
    if port > 65535:
        print(f"sitl_plant: error: sim port {port} is out of range", file=sys.stderr)
        return 2
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sock.bind((args.bind, port))
    except OSError as exc:
        why = "is in use (another plant running? try --instance)" if exc.errno == 98 else f"cannot be bound: {exc.strerror}"
        print(f"sitl_plant: error: sim port {args.bind}:{port} {why}", file=sys.stderr)
        return 2
    try:
        log = TruthLog(args.truth_log) if args.truth_log else None
    except (ValueError, OSError) as exc:
        print(f"sitl_plant: error: {exc}", file=sys.stderr)
        return 2
    sim = LockstepSimulator(plant, sock, speed=args.speed, reply_timeout_s=args.reply_timeout,
                            duration_s=args.duration, truth_log=log, system_id=1 + args.instance, token=token,
                            on_partner=(lambda: pin_to(args.cpu)) if args.cpu is not None else None)

    def stop(signum, frame):
        sim.stop_requested = True
    signal.signal(signal.SIGINT, stop)
    signal.signal(signal.SIGTERM, stop)
    t0 = time.monotonic()
    if args.no_lockstep and args.speed is None:
        sim.speed = 1.0
    try:
        sim.run_free() if args.no_lockstep else sim.run()
    finally:
        if log is not None:
            log.close()
        sock.close()
    print(f"sitl_plant: {sim.summary(time.monotonic() - t0)}", file=sys.stderr, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
