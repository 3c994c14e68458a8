"""``python -m firmware_py``: the flight-controller process (one per vehicle instance)."""
from __future__ import annotations

import argparse
import os
import signal
import sys
import time

from quadsitl_common.lifetime import exit_with_parent
from quadsitl_common.px4_sitl import API_LOCAL_PORT, API_PORT, GCS_LOCAL_PORT, GCS_PORT, SIM_PORT
from quadsitl_common.signing_key import SigningKeyError, read_key_file, timestamp_from_unix_s
from quadsitl_common.sim_token import TOKEN_ENV, TokenError, token_from

from .firmware import BootError, Firmware, FirmwareOptions
from .hal.sitl import UdpGcsLink, UdpRealtimeSimLink, UdpSimLink
from .storage.boards import BOARDS


class OneLineParser(argparse.ArgumentParser):
    def error(self, message):
        self.exit(2, f"firmware_py: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    p = OneLineParser(prog="python -m firmware_py", description=__doc__)
    p.add_argument("--board", choices=sorted(BOARDS), default="pixhawk")
    p.add_argument("--instance", type=int, default=0, help="instance i: sysid i+1 and every port + i")
    p.add_argument("--sim-port", type=int, default=None, help=f"plant UDP port (default {SIM_PORT} + i)")
    p.add_argument("--gcs-port", type=int, default=None, help=f"GCS UDP port we send to (default {GCS_PORT} + i)")
    p.add_argument("--api-port", type=int, default=None, help=f"API UDP port we send to (default {API_PORT} + i)")
    p.add_argument("--eeprom", default=None, help="EEPROM image file (default eeprom-<board>-<i>.bin)")
    p.add_argument("--wipe", action="store_true", help="start from an erased EEPROM")
    p.add_argument("--realtime", action="store_true", help="run on the wall clock (plant with --no-lockstep)")
    p.add_argument("--commands", default="", metavar="T:CMD;...",
                   help="commands at sim times, e.g. '1:arm;1.5:takeoff 2;20:land' (batch runs)")
    p.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                   help="set a parameter at boot and store it (repeatable), like `param set` in PX4's rcS")
    p.add_argument("--cpu", type=int, default=None,
                   help="run on this CPU from the first sensor frame (start-up uses them all)")
    p.add_argument("--sim-token-file", default=None, metavar="PATH",
                   help=f"the sim link's session token (first line); default ${TOKEN_ENV}, which "
                        "`quadsitl sitl` sets (docs/notes/sim_link_trust.md)")
    p.add_argument("--signing-key-file", default=None, metavar="FILE",
                   help="MAVLink 2 signing key (64 hex characters or a MAVProxy passphrase), stored "
                        "as SETUP_SIGNING would store it; unsigned GCS messages are then refused")
    p.add_argument("--fault-after-bytes", type=int, default=None, help=argparse.SUPPRESS)
    p.add_argument("--fault-kill", action="store_true", help=argparse.SUPPRESS)
    p.add_argument("--debug-slow-task-us", type=int, default=0, help=argparse.SUPPRESS)
    return p


def options_from_args(args) -> FirmwareOptions:
    key = None if args.signing_key_file is None else read_key_file(args.signing_key_file)
    return FirmwareOptions(signing_key=key, signing_timestamp=timestamp_from_unix_s(time.time()),
                           board=args.board, instance=args.instance, eeprom=args.eeprom, wipe=args.wipe,
                           realtime=args.realtime, commands=args.commands, params=args.param,
                           fault_after_bytes=args.fault_after_bytes, fault_kill=args.fault_kill,
                           debug_slow_task_us=args.debug_slow_task_us)


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    exit_with_parent()                      # started by a launcher: end with it
    say = lambda text: print(f"firmware_py: {text}", file=sys.stderr, flush=True)   # noqa: E731
    i = args.instance
    try:
        opts = options_from_args(args)
    except SigningKeyError as exc:
        say(f"error: {exc}")
        return 2
    sim_port = args.sim_port if args.sim_port is not None else SIM_PORT + i
    gcs_port = args.gcs_port if args.gcs_port is not None else GCS_PORT + i
    api_port = args.api_port if args.api_port is not None else API_PORT + i
    try:
        token = token_from(args.sim_token_file)
    except TokenError as exc:
        say(f"error: {exc}")
        return 2

    def make_sim(loop_hz, sysid):
        plant = ("127.0.0.1", sim_port)
        if args.realtime:
            return UdpRealtimeSimLink(plant, loop_rate_hz=loop_hz, system_id=sysid, token=token, say=say)
        return UdpSimLink(plant, system_id=sysid, token=token, say=say)

    try:
        fw = Firmware(opts, make_sim=make_sim, make_links=lambda sysid: udp_gcs_links(i, gcs_port, api_port),
                      say=say, log=lambda t: print(t, file=sys.stderr, flush=True))
    except BootError as exc:
        say(f"error: {exc}")
        return 2
    except OSError as exc:
        say(f"error: cannot bind the vehicle's UDP ports ({exc.strerror}); another instance running? "
            f"try --instance")
        return 2
    sim = fw.sim

    def stop(signum, frame):
        sim.stop_requested = True
    signal.signal(signal.SIGINT, stop)
    signal.signal(signal.SIGTERM, stop)
    say(f"{BOARDS[args.board].name} board, {fw.loop_hz} Hz loop, sysid {fw.system_id}, "
        f"{'real time' if args.realtime else 'lockstep'}; plant at udp 127.0.0.1:{sim_port}, "
        f"GCS {gcs_port}, API {api_port}")
    frame = sim.wait_frame()
    if frame is not None and args.cpu is not None:
        try:
            os.sched_setaffinity(0, {args.cpu})
        except (AttributeError, OSError) as exc:
            say(f"--cpu {args.cpu} not applied ({exc})")
    while frame is not None and fw.step(frame):
        frame = sim.wait_frame()
    fw.shutdown()
    if fw.reboot_requested:
        reboot(argv, [sim, *fw.links], say)
    return 0


def udp_gcs_links(instance: int, gcs_port: int, api_port: int) -> list[UdpGcsLink]:
    """PX4 SITL's two links: GCS (QGroundControl, MAVProxy) and API (MAVSDK, MAVROS)."""
    return [UdpGcsLink("gcs", ("127.0.0.1", GCS_LOCAL_PORT + instance), ("127.0.0.1", gcs_port)),
            UdpGcsLink("api", ("127.0.0.1", API_LOCAL_PORT + instance), ("127.0.0.1", api_port))]


def reboot(argv, links, say) -> None:
    """Restart this process as a reboot does (the EEPROM and mission store stay, never --wipe)."""
    args = [a for a in (sys.argv[1:] if argv is None else list(argv)) if a != "--wipe"]
    for link in links:
        link.close()
    say("rebooting")
    sys.stderr.flush()
    os.execv(sys.executable, [sys.executable, "-m", "firmware_py", *args])


if __name__ == "__main__":
    sys.exit(main())
