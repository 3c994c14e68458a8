"""``quadsitl fly MISSION``: the one-shot form for CI. Launch a vehicle, upload the mission,
arm, fly it to completion, land, write a tlog and a report; exit 0 only if all of that went
well, otherwise 1 with the reason (bad file, vehicle refused, failsafe, crash, timeout).

    quadsitl fly mission.plan                     # lockstep at --speed max, report in sitl-run/
    quadsitl fly path.geojson --alt 10            # a polyline flown at 10 m
    quadsitl fly mission.waypoints --fail link-loss@30   # prove the failsafe path fails the run
    quadsitl fly mission.plan --in-process        # plant and firmware in this process: faster
    quadsitl fly --scenario circle-step --controller pd-track-dob   # a scenario (quadsitl compare's)

A mission that does not end on the ground (no RTL/LAND item) is followed by RTL.
"""
from __future__ import annotations

import math
import signal
import sys
from dataclasses import dataclass, field
from pathlib import Path

from . import mission_client, mission_files
from .link import Link, LinkError, M
from .sitl import Fleet, SitlError
from .flight_run import CRASH_TILT_DEG, close_flight, open_fleet, write_report
from .sitl_cli import add_fleet_args, fleet_options

MS_ACTIVE, MS_COMPLETE = 3, 5                     # MISSION_CURRENT.mission_state
CRASH_IMPACT_M_S = 3.0                            # truth vertical speed at touchdown
FAILURE_KINDS = ("link-loss", "geofence", "battery")


class FlightFailed(Exception):
    """The flight did not complete; the message is the reason a CI log shows."""


@dataclass
class FlightResult:
    items_total: int
    reached: set[int] = field(default_factory=set)
    failsafes: list[str] = field(default_factory=list)
    texts: list[tuple[float, str]] = field(default_factory=list)
    t_start_s: float = math.nan
    t_end_s: float = math.nan
    max_speed_m_s: float = 0.0
    max_tilt_deg: float = 0.0
    photos: int = 0                     # CAMERA_TRIGGER messages (DO_SET_CAM_TRIGG_DIST)
    crash: str | None = None
    tlog: Path | None = None


def parse_failure(text: str | None) -> tuple[str, float] | None:
    """``KIND[@T]`` -> (kind, sim seconds after mission start); T defaults to 10 s."""
    import argparse
    if not text:
        return None
    kind, _, at = text.partition("@")
    if kind not in FAILURE_KINDS:
        raise argparse.ArgumentTypeError(f"{text!r}: kind must be one of {', '.join(FAILURE_KINDS)}")
    try:
        t = float(at) if at else 10.0
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: time {at!r} is not a number") from None
    return kind, t


FENCE_CLOSED_M = 15.0      # --fail geofence: GF_MAX_HOR_DIST set in flight


def failure_setup(kind: str | None) -> tuple[list[str], list[str]]:
    """(vehicle boot parameters, plant options) that make a failsafe certain: the pack starts just
    above the low-battery threshold (BAT_LOW_THR 15 %). The geofence is closed in flight (a fence
    the mission crosses is refused before take-off, as PX4's feasibility check does)."""
    if kind == "battery":
        return [], ["--set", "battery.initial_soc=0.16"]
    return [], []


class Pilot:
    """Flies one mission over one link, watching for what makes the flight a failure."""

    def __init__(self, link: Link, mission, *, timeout_s: float, failure: tuple[str, float] | None,
                 fleet: Fleet | None = None, say=print):
        self.link = link
        self.mission = mission
        self.timeout_s = timeout_s
        self.failure = failure
        self.fleet = fleet
        self.say = say
        self.r = FlightResult(items_total=len(mission.items))
        self.t_s = 0.0                      # vehicle time (time_boot_ms), so --speed does not matter
        self.armed = False
        self.was_armed = False
        self.mission_state = 0
        self._injected = False
        self._ground_alt_m: float | None = None
        self._last_vd_m_s = 0.0

    def fly(self) -> FlightResult:
        link = self.link
        warnings = mission_client.upload(link, self.mission)
        n = len(self.mission.items)
        self.say(f"uploaded {n} item{'s' if n != 1 else ''}")
        for text in warnings:
            self.say(f"vehicle: {text}")
        link.command_ok(M.MAV_CMD_COMPONENT_ARM_DISARM, 1, what="arming")
        self.say("armed")
        link.command_ok(M.MAV_CMD_MISSION_START, 0, 0, what="mission start")
        self._wait_time()
        self.r.t_start_s = self.t_s
        self.say(f"mission started at t={self.t_s:.1f} s")
        rtl_sent = False
        while True:
            msg = link.recv(None, timeout_s=5.0)
            if msg is None:
                why = self.fleet.failure() if self.fleet else None
                raise FlightFailed(why or "the vehicle went silent (no message for 5 s)")
            self._see(msg)
            if self.r.crash:
                raise FlightFailed(f"crash: {self.r.crash}")
            if self.was_armed and not self.armed:
                break
            if self.mission_state == MS_COMPLETE and self.armed and not rtl_sent and self._ends_in_air():
                link.command_ok(M.MAV_CMD_NAV_RETURN_TO_LAUNCH, what="return to launch")
                rtl_sent = True
                self.say("mission complete in the air: returning to launch")
            if self.t_s - self.r.t_start_s > self.timeout_s:
                raise FlightFailed(f"timeout: not landed {self.timeout_s:g} s (vehicle time) after the start; "
                                   f"{len(self.r.reached)}/{self.r.items_total} items reached")
            self._inject()
        self.r.t_end_s = self.t_s
        return self.r

    def _ends_in_air(self) -> bool:
        last = self.mission.items[-1].command if self.mission.items else None
        return last not in (M.MAV_CMD_NAV_LAND, M.MAV_CMD_NAV_RETURN_TO_LAUNCH)

    def _wait_time(self) -> None:
        self.link.wait(lambda m: True, "ATTITUDE", 10, "attitude")
        self.t_s = self.link.last["ATTITUDE"].time_boot_ms / 1000.0

    def _inject(self) -> None:
        if self.failure is None or self._injected:
            return
        kind, after_s = self.failure
        if self.t_s - self.r.t_start_s < after_s:
            return
        if kind == "link-loss":
            self.link.send_heartbeats = False          # the vehicle's COM_DL_LOSS_T runs from here
            self._injected = True
            self.say(f"--fail link-loss: ground heartbeats stopped at t={self.t_s:.1f} s")
        elif kind == "geofence":
            self.link.mav.param_set_send(self.link.target_system, self.link.target_component, b"GF_MAX_HOR_DIST",
                                         FENCE_CLOSED_M, M.MAV_PARAM_TYPE_REAL32)
            self._injected = True
            self.say(f"--fail geofence: GF_MAX_HOR_DIST set to {FENCE_CLOSED_M:g} m at t={self.t_s:.1f} s")

    def _see(self, msg) -> None:
        kind = msg.get_type()
        boot_ms = getattr(msg, "time_boot_ms", None)
        if boot_ms is not None and kind != "SYSTEM_TIME":
            self.t_s = max(self.t_s, boot_ms / 1000.0)
        if kind == "HEARTBEAT" and msg.get_srcSystem() == self.link.target_system:
            self.armed = bool(msg.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)
            self.was_armed |= self.armed
        elif kind == "MISSION_CURRENT":
            self.mission_state = getattr(msg, "mission_state", 0)
        elif kind == "MISSION_ITEM_REACHED":
            if msg.seq not in self.r.reached:
                self.r.reached.add(msg.seq)
        elif kind == "STATUSTEXT":
            text = msg.text.rstrip("\x00")
            self.r.texts.append((self.t_s, text))
            if msg.severity <= M.MAV_SEVERITY_CRITICAL or text.lower().startswith("failsafe"):
                if text not in self.r.failsafes:
                    self.r.failsafes.append(text)
                    self.say(f"t={self.t_s:.1f} s vehicle: {text}")
        elif kind == "CAMERA_TRIGGER":
            self.r.photos += 1
        elif kind == "LOCAL_POSITION_NED":
            self.r.max_speed_m_s = max(self.r.max_speed_m_s, math.hypot(msg.vx, msg.vy, msg.vz))
        elif kind == "HIL_STATE_QUATERNION":
            self._check_truth(msg)

    def _check_truth(self, msg) -> None:
        alt_m, vd_m_s = msg.alt / 1000.0, msg.vz / 100.0
        if self._ground_alt_m is None:
            self._ground_alt_m = alt_m                  # standing at home before the start
        near_ground = alt_m - self._ground_alt_m < 0.3
        if self.armed and near_ground and self._last_vd_m_s > CRASH_IMPACT_M_S:
            self.r.crash = f"hit the ground at {self._last_vd_m_s:.1f} m/s at t={self.t_s:.1f} s (truth)"
        self._last_vd_m_s = vd_m_s
        w, x, y, z = msg.attitude_quaternion
        # tilt: angle between body z and earth z, from the quaternion (body -> NED)
        cos_tilt = max(-1.0, min(1.0, 1.0 - 2.0 * (x * x + y * y)))
        tilt = math.degrees(math.acos(cos_tilt))
        self.r.max_tilt_deg = max(self.r.max_tilt_deg, tilt)
        if self.armed and tilt > CRASH_TILT_DEG:
            self.r.crash = f"tilt {tilt:.0f} deg at t={self.t_s:.1f} s (truth)"


def summary(r: FlightResult, mission) -> str:
    lines = [f"  items reached      {len(r.reached)}/{r.items_total}",
             f"  flight time        {r.t_end_s - r.t_start_s:7.1f} s (vehicle time)",
             f"  max speed          {r.max_speed_m_s:7.2f} m/s (estimate)",
             f"  max tilt           {r.max_tilt_deg:7.1f} deg (truth)"]
    if r.photos:
        lines.append(f"  photos             {r.photos:7d}   (CAMERA_TRIGGER)")
    if r.failsafes:
        lines.append(f"  failsafes          {'; '.join(r.failsafes)}")
    if r.tlog:
        lines.append(f"  telemetry log      {r.tlog}")
    return "\n".join(lines)


def run_fly(args) -> int:
    if args.scenario:
        from .compare.fly_scenario import run_fly_scenario
        return run_fly_scenario(args)
    say = lambda text: print(f"quadsitl fly: {text}", flush=True)          # noqa: E731
    err = lambda text: print(f"quadsitl fly: error: {text}", file=sys.stderr, flush=True)   # noqa: E731
    if not args.mission:
        err("give a MISSION file or --scenario NAME|FILE")
        return 2
    failure = args.fail
    try:
        mission = mission_files.read_mission(args.mission, alt_m=args.alt)
    except (ValueError, OSError) as exc:            # MissionFileError is a ValueError
        err(str(exc))
        return 1
    if not mission.items:
        err(f"{args.mission}: the mission has no items")
        return 1
    opts = fleet_options(args, default_speed="max")
    opts.count = 1
    params, plant = failure_setup(failure[0] if failure else None)
    opts.params += params
    opts.plant_args += plant
    if args.truth_log:
        opts.truth_log = True
    workdir = Path(opts.workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    tlog = Path(args.tlog) if args.tlog else workdir / "flight.tlog"
    fleet = open_fleet(opts, in_process=args.in_process, echo=args.verbose)
    def on_signal(*_):
        raise KeyboardInterrupt
    old = signal.signal(signal.SIGTERM, on_signal)
    rec = None
    link = None
    pilot = None
    code = 1
    error = ""
    try:
        fleet.start()
        fleet.wait_ready(args.ready_timeout)
        v = fleet.vehicles[0]
        say(f"vehicle {v.instance} ready (sysid {v.sysid}); GCS link {v.gcs_master}")
        link = Link.open(v.gcs_master, source_system=args.source_system, target_system=v.sysid,
                         timeout_s=args.link_timeout)
        link.wait_heartbeat()
        from .record import Recorder
        rec = Recorder(link, tlog, overwrite=True).start(truth=True)
        pilot = Pilot(link, mission, timeout_s=args.timeout, failure=failure, fleet=fleet, say=say)
        r = pilot.fly()
        r.tlog = tlog
        if r.failsafes:
            raise FlightFailed("failsafe: " + "; ".join(t.removeprefix("Failsafe: ") for t in r.failsafes))
        missing = [it.seq for it in mission.items if it.seq not in r.reached]
        if missing:
            raise FlightFailed(f"landed without reaching item(s) {missing[:10]}")
        say("mission complete, landed and disarmed\n" + summary(r, mission))
        code = 0
    except (FlightFailed, LinkError, SitlError) as exc:
        error = str(exc)
    except KeyboardInterrupt:
        error = "interrupted"
        code = 130
    finally:
        close_flight(rec, link, fleet)
        signal.signal(signal.SIGTERM, old)
    flew = pilot is not None and pilot.was_armed
    if rec is not None and flew and not args.no_report and code in (0, 1):
        write_report(tlog, workdir / "report", say, err)
    if error:
        err(error)                  # the last line a CI log shows is the reason
    return code


def register(sub) -> None:
    ap = sub.add_parser("fly", help="launch, upload, arm, fly a mission to completion, land, report",
                        description=__doc__.split("\n\n")[0])
    ap.add_argument("mission", nargs="?", help="QGC WPL 110, QGroundControl .plan, GeoJSON or CSV polyline")
    ap.add_argument("--scenario", default=None, metavar="NAME|FILE",
                    help="fly a scenario instead (circle, circle-step, wind, bike-path or a scenario .toml: "
                         "gcs_tools/compare/scenario.py) to the end of its trajectory; the same report and "
                         "its Table 5.7 over the scenario's windows; exit 1 if a limit is broken")
    ap.add_argument("--alt", type=float, default=None, help="flight height [m] for a polyline without altitudes")
    ap.add_argument("--timeout", type=float, default=900.0, help="vehicle seconds from start to landed (default 900)")
    ap.add_argument("--link-timeout", type=float, default=30.0, help="seconds to wait for a vehicle reply")
    ap.add_argument("--fail", type=parse_failure, default=None, metavar="KIND[@T]",
                    help="force a failsafe (the run then fails): link-loss@T stops the ground heartbeats T s "
                         "after the start; geofence@T closes the fence to 15 m around home then; T defaults to 10; "
                         "battery starts the pack at 16 %%")
    ap.add_argument("--tlog", default=None, help="telemetry log path (default WORKDIR/flight.tlog)")
    ap.add_argument("--truth-log", action="store_true", help="also write the plant's truth-<i>.npz in WORKDIR")
    ap.add_argument("--no-report", action="store_true", help="skip the plots and metrics")
    ap.add_argument("--source-system", type=int, default=255)
    ap.add_argument("-v", "--verbose", action="store_true", help="echo the vehicle's log")
    ap.add_argument("--in-process", action="store_true",
                    help="plant and firmware in this process (no sim-link UDP, same trajectory; the GCS "
                         "links stay UDP)")
    add_fleet_args(ap, count=False)
    ap.set_defaults(func=run_fly)
