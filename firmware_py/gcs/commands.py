"""COMMAND_LONG / COMMAND_INT: decode, the duplicate filter, COMMAND_ACK, deferred results.

One handler per MAV_CMD in a table (``handler(command, link_state, now_us) -> CommandResult``)
that the rooms fill: the vehicle commands here (arming, modes, navigation, camera, reboot),
the stream requests in streams/, PREFLIGHT_STORAGE in parameters.py. A command not in the
table is UNSUPPORTED. A handler may answer `Reply` (ACCEPTED, then messages on the asking
link after the ACK) or `Deferred` (IN_PROGRESS now, the final ACK when the work is done).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

from quadsitl_common.mavlink_udp import mavlink

from ..navigation.commander import CommandResult, Outcome
from . import px4_modes
from .flight_commands import FlightCommands
from .router import LinkState, Router
from .views import CommanderView, ParamStoreView, VehicleView

M = mavlink
FORCE_MAGIC = 21196             # PX4/MAVLink: param2 of ARM_DISARM that forces it
INT32_MAX = 2**31 - 1           # COMMAND_INT x/y "not set"
DUPLICATE_WINDOW_US = 1_000_000  # a repeat of an executed command within this is re-acked only
GLOBAL_FRAMES = (M.MAV_FRAME_GLOBAL, M.MAV_FRAME_GLOBAL_INT, M.MAV_FRAME_GLOBAL_RELATIVE_ALT,
                 M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)
RELATIVE_ALT_FRAMES = (M.MAV_FRAME_GLOBAL_RELATIVE_ALT, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)
# PX4 (MavlinkReceiver::evaluate_target_ok) answers this whatever component it names: a GCS
# probing a new system does not know its component ids yet. (PROTOCOL_VERSION, 519's answer,
# is not in pymavlink's common dialect, so 519 stays UNSUPPORTED.)
ANY_COMPONENT_COMMANDS = {M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES}
# commands that only query: a repeat is answered again rather than re-acked from memory
IDEMPOTENT_COMMANDS = {M.MAV_CMD_REQUEST_MESSAGE, M.MAV_CMD_SET_MESSAGE_INTERVAL,
                       M.MAV_CMD_GET_MESSAGE_INTERVAL, M.MAV_CMD_GET_HOME_POSITION,
                       M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES}
RESULT_CODE = {Outcome.ACCEPTED: M.MAV_RESULT_ACCEPTED, Outcome.DENIED: M.MAV_RESULT_DENIED,
               Outcome.TEMPORARILY_REJECTED: M.MAV_RESULT_TEMPORARILY_REJECTED,
               Outcome.FAILED: M.MAV_RESULT_FAILED, Outcome.IN_PROGRESS: M.MAV_RESULT_IN_PROGRESS}


class Unsupported(CommandResult):
    """A command (or a variant of it) this vehicle does not implement: MAV_RESULT_UNSUPPORTED."""


@dataclass
class Deferred(CommandResult):
    """A command that takes time: ACK IN_PROGRESS now, and `final` `after_us` later."""
    after_us: int = 0
    final: CommandResult | None = None


@dataclass
class Reply(CommandResult):
    """ACCEPTED, and `messages` follow the COMMAND_ACK on the link that asked."""
    messages: tuple = ()


def unsupported(why: str = "") -> CommandResult:
    return Unsupported(Outcome.DENIED, why)


def is_set(x: float) -> bool:
    """MAVSDK sends NaN for every parameter it does not use."""
    return x is not None and math.isfinite(x)


@dataclass(frozen=True)
class Command:
    """One COMMAND_LONG or COMMAND_INT, decoded. For COMMAND_INT, p[4] and p[5] are x and y
    scaled to degrees (NaN when INT32_MAX, "not set") and `frame` is its MAV_FRAME."""
    command: int
    p: tuple[float, float, float, float, float, float, float]
    frame: int | None = None        # None: COMMAND_LONG (PX4 takes global coordinates as AMSL)


CommandHandler = Callable[[Command, LinkState, int], CommandResult]


@dataclass
class _Pending:
    """A Deferred command waiting for its final ACK."""
    done_us: int
    ls: LinkState
    command: int
    src: tuple[int, int]
    final: CommandResult


class CommandService:
    """The command protocol on the router's links, over a table MAV_CMD -> handler."""

    def __init__(self, router: Router):
        self.router = router
        self.table: dict[int, CommandHandler] = {}
        # per (link, sender): the last command run, as (key, time_us, MAV_RESULT)
        self._recent: dict[tuple, tuple[tuple, int, int]] = {}
        self._deferred: list[_Pending] = []

    def add(self, handlers: dict[int, CommandHandler]) -> None:
        self.table.update(handlers)

    def handlers(self) -> dict[str, Callable]:
        return {"COMMAND_LONG": self.handle_command_long, "COMMAND_INT": self.handle_command_int,
                "SET_MODE": self.handle_set_mode}

    def handle_command_long(self, ls: LinkState, msg, now: int) -> None:
        if not self._addressed(msg):
            return
        params = (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7)
        self.run(ls, msg, Command(msg.command, params), now)

    def handle_command_int(self, ls: LinkState, msg, now: int) -> None:
        if not self._addressed(msg):
            return
        scale = 1e-7 if msg.frame in GLOBAL_FRAMES else 1.0
        x = math.nan if msg.x == INT32_MAX else msg.x * scale
        y = math.nan if msg.y == INT32_MAX else msg.y * scale
        params = (msg.param1, msg.param2, msg.param3, msg.param4, x, y, msg.z)
        self.run(ls, msg, Command(msg.command, params, msg.frame), now)

    def handle_set_mode(self, ls: LinkState, msg, now: int) -> None:
        """The legacy SET_MODE message: PX4 (handle_message_set_mode) runs it as DO_SET_MODE and
        acks that command."""
        if not self.router.for_us(msg):
            return
        main, sub = px4_modes.decode(msg.custom_mode)
        cmd = Command(M.MAV_CMD_DO_SET_MODE, (float(msg.base_mode), float(main), float(sub),
                                               math.nan, math.nan, math.nan, math.nan))
        self.run(ls, msg, cmd, now)

    def _addressed(self, msg) -> bool:
        r = self.router
        return r.for_our_component(msg) or (r.for_us(msg) and msg.command in ANY_COMPONENT_COMMANDS)

    def run(self, ls: LinkState, msg, cmd: Command, now: int) -> None:
        """Run `cmd` from the sender of `msg` (unless it is a duplicate) and ACK it."""
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        # A duplicate is the sender's last command again within DUPLICATE_WINDOW_US: a datagram
        # the network doubled, or a retransmission after a lost ack (confirmation + 1, as MAVSDK
        # sends it), so confirmation is not part of what makes it new. arm, disarm, arm is three
        # commands: only a repeat of the very last one is re-acked without running.
        key = (cmd.command, cmd.frame, tuple(repr(x) for x in cmd.p))
        sender = (id(ls), src)
        last = self._recent.get(sender)
        follow: tuple = ()
        if last is not None and last[0] == key and now - last[1] < DUPLICATE_WINDOW_US:
            code = last[2]
        else:
            fn = self.table.get(cmd.command)
            result = fn(cmd, ls, now) if fn is not None else unsupported()
            code = self._code(result)
            if isinstance(result, Deferred):
                self._deferred.append(_Pending(now + result.after_us, ls, cmd.command, src, result.final))
            elif isinstance(result, Reply):
                follow = result.messages
            if cmd.command in IDEMPOTENT_COMMANDS:
                pass                                # queries are answered afresh and leave it be
            elif code in (M.MAV_RESULT_ACCEPTED, M.MAV_RESULT_IN_PROGRESS):
                self._recent[sender] = (key, now, code)
            else:
                self._recent.pop(sender, None)      # a refusal: asking again is evaluated again
        ls.send(ls.mav.command_ack_encode(cmd.command, code, 0, 0, *src))
        for m in follow:                        # e.g. the message a REQUEST_MESSAGE asked for
            ls.send(m)

    def _code(self, result: CommandResult) -> int:
        """The MAV_RESULT of `result`; a refusal says why by STATUSTEXT (as PX4), once."""
        if isinstance(result, Unsupported):
            return M.MAV_RESULT_UNSUPPORTED
        if result.outcome is not Outcome.ACCEPTED and result.reason and not self.router.text_queued(result.reason):
            self.router.statustext(M.MAV_SEVERITY_WARNING, result.reason)
        return RESULT_CODE[result.outcome]

    def update(self, now: int) -> None:
        """The final COMMAND_ACK of commands that answered IN_PROGRESS, once their work is done."""
        if not self._deferred:
            return
        due = [d for d in self._deferred if d.done_us <= now]
        if not due:
            return
        self._deferred = [d for d in self._deferred if d.done_us > now]
        for d in due:
            code = RESULT_CODE.get(d.final.outcome, M.MAV_RESULT_FAILED)
            if d.final.reason:
                self.router.statustext(M.MAV_SEVERITY_INFO if code == M.MAV_RESULT_ACCEPTED
                                       else M.MAV_SEVERITY_WARNING, d.final.reason)
            d.ls.send(d.ls.mav.command_ack_encode(d.command, code, 100, 0, *d.src))


class VehicleCommands:
    """The MAV_CMDs the commander carries out, each checked and translated here: MAVLink
    units, NaN for "not set", PX4's reading of each parameter. `reboot_requested` is read by
    the main loop after the tick (MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN)."""

    def __init__(self, commander: CommanderView, view: VehicleView, params: ParamStoreView,
                 router: Router, missions=None):
        self.commander, self.view, self.params = commander, view, params
        self.router = router
        self.missions = missions                # MissionService or None: DO_SET_MISSION_CURRENT -1
        self.reboot_requested = False
        self.flight = FlightCommands(commander, view)     # orbit, altitude, yaw, home, camera

    def table(self) -> dict[int, CommandHandler]:
        c = self.commander
        return {**self.flight.table(),
            M.MAV_CMD_COMPONENT_ARM_DISARM: self.arm_disarm,
            M.MAV_CMD_NAV_TAKEOFF: self.takeoff,
            M.MAV_CMD_NAV_LAND: lambda cmd, ls, now: c.land(),
            M.MAV_CMD_NAV_RETURN_TO_LAUNCH: lambda cmd, ls, now: c.rtl(),
            M.MAV_CMD_DO_SET_MODE: self.set_mode,
            M.MAV_CMD_MISSION_START: self.mission_start,
            M.MAV_CMD_DO_SET_MISSION_CURRENT: self.set_mission_current,
            M.MAV_CMD_DO_CHANGE_SPEED: self.change_speed,
            M.MAV_CMD_DO_REPOSITION: self.reposition,
            M.MAV_CMD_DO_LAND_START: lambda cmd, ls, now: c.land_start(),
            M.MAV_CMD_DO_SET_CAM_TRIGG_DIST: self.trigger_distance,
            M.MAV_CMD_IMAGE_START_CAPTURE: lambda cmd, ls, now: c.start_capture(cmd.p[1], cmd.p[2]),
            M.MAV_CMD_IMAGE_STOP_CAPTURE: lambda cmd, ls, now: c.stop_capture(),
            M.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN: self.reboot,
        }

    def arm_disarm(self, c: Command, ls, now) -> CommandResult:
        p1, p2 = c.p[0], c.p[1]
        force = is_set(p2) and abs(p2 - FORCE_MAGIC) < 0.5      # NaN: not forced
        if p1 == 1.0:
            return self.commander.arm(force)
        if p1 == 0.0:
            return self.commander.disarm(force)
        return CommandResult(Outcome.DENIED, "Arming: param1 must be 0 or 1")

    def takeoff(self, c: Command, ls, now) -> CommandResult:
        # PX4: param7 is the take-off altitude AMSL; NaN means MIS_TAKEOFF_ALT above home
        alt_amsl = c.p[6]
        if c.frame in RELATIVE_ALT_FRAMES and is_set(alt_amsl):
            return self.commander.takeoff(alt_amsl)
        if is_set(alt_amsl):
            home_alt = self.view.home_altitude_amsl()
            if home_alt is None:
                return CommandResult(Outcome.DENIED, "Takeoff denied: home not set")
            return self.commander.takeoff(alt_amsl - home_alt)
        return self.commander.takeoff(None)

    def set_mode(self, c: Command, ls, now) -> CommandResult:
        """DO_SET_MODE as PX4's commander: param1 base mode with MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
        param2 the PX4 main mode, param3 the sub mode (AUTO with sub 0 is MISSION). Without the
        custom flag the base mode alone decides: AUTO_ENABLED is MISSION, MANUAL_INPUT with
        GUIDED is POSCTL. Other base-mode bits (armed) are ignored."""
        base, main, sub = c.p[0], c.p[1], c.p[2]
        if not is_set(base):
            return unsupported("no base mode")
        if not int(base) & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            if int(base) & M.MAV_MODE_FLAG_AUTO_ENABLED:
                main, sub = px4_modes.MAIN["AUTO"], px4_modes.AUTO_SUB["MISSION"]
            elif int(base) & M.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED and int(base) & M.MAV_MODE_FLAG_GUIDED_ENABLED:
                main, sub = px4_modes.MAIN["POSCTL"], 0
            else:
                return unsupported("base mode without a custom mode")
        elif not is_set(main):
            return unsupported("no main mode")
        main, sub = int(main), int(sub) if is_set(sub) else 0
        if main == px4_modes.MAIN["AUTO"] and sub == 0:
            sub = px4_modes.AUTO_SUB["MISSION"]
        if main == px4_modes.MAIN["AUTO"] and sub not in px4_modes.AUTO_SUB.values():
            return CommandResult(Outcome.TEMPORARILY_REJECTED, "Unsupported auto mode")
        nav = px4_modes.nav_state(main, sub)
        if nav is None:
            return unsupported(f"mode {main}.{sub}")
        return self.commander.set_mode(nav)

    def mission_start(self, c: Command, ls, now) -> CommandResult:
        first = c.p[0]
        return self.commander.mission_start(int(first) if is_set(first) and first > 0 else None)

    def set_mission_current(self, c: Command, ls, now) -> CommandResult:
        seq, reset = c.p[0], is_set(c.p[1]) and c.p[1] == 1
        if (not is_set(seq) or seq == -1) and reset and self.missions is not None:
            seq = self.missions.current            # -1 with reset: reset, stay on the current item
        if not is_set(seq) or seq == -1:
            return CommandResult(Outcome.ACCEPTED, "no change")
        return self.commander.set_mission_current(int(seq), reset)

    def change_speed(self, c: Command, ls, now) -> CommandResult:
        speed = c.p[1]          # param1 speed type (ground/air: the same here), param2 m/s, -1 no change
        if not is_set(speed):
            return CommandResult(Outcome.DENIED, "Change speed: param2 (speed) not set")
        if speed == -1:
            return CommandResult(Outcome.ACCEPTED, "no change")
        if speed == -2:         # MAVLink: back to the default cruise speed
            speed = self.params.get("MPC_XY_VEL_MAX")
        if speed <= 0:
            return CommandResult(Outcome.DENIED, f"Change speed: {speed:g} m/s not positive")
        return self.commander.change_speed(float(speed))

    def reposition(self, c: Command, ls, now) -> CommandResult:
        """DO_REPOSITION: go to lat/lon (param5/6 or COMMAND_INT x/y) at altitude param7 and hold
        there; unset coordinates keep the current ones, NaN yaw (param4) keeps the heading."""
        lat, lon, alt, yaw = c.p[4], c.p[5], c.p[6], c.p[3]
        est = self.view.estimate
        if est is None or est.origin is None:
            return CommandResult(Outcome.TEMPORARILY_REJECTED, "Reposition denied: no global position")
        cur_lat, cur_lon, cur_alt = self.view.geodetic()
        if is_set(alt) and c.frame in RELATIVE_ALT_FRAMES:
            home_alt = self.view.home_altitude_amsl()
            if home_alt is None:
                return CommandResult(Outcome.DENIED, "Reposition denied: home not set")
            alt += home_alt
        lat = lat if is_set(lat) and lat != 0 else cur_lat
        lon = lon if is_set(lon) and lon != 0 else cur_lon
        alt = alt if is_set(alt) else cur_alt
        if not (abs(lat) <= 90 and abs(lon) <= 180):
            return CommandResult(Outcome.DENIED, f"Reposition denied: {lat:g}, {lon:g} not a position")
        return self.commander.reposition(lat, lon, alt, yaw if is_set(yaw) else math.nan)

    def trigger_distance(self, c: Command, ls, now) -> CommandResult:
        dist = c.p[0]
        if not is_set(dist) or dist < 0:
            return CommandResult(Outcome.DENIED, f"Trigger distance {dist} not valid")
        return self.commander.set_trigger_distance(dist) or CommandResult(Outcome.ACCEPTED)

    def reboot(self, c: Command, ls, now) -> CommandResult:
        """param1 1: reboot the autopilot (the EEPROM is kept). __main__ sees `reboot_requested`
        after this tick, saves and restarts the process. 0 does nothing; shutdown and
        bootloader are not supported."""
        action = c.p[0]
        if action == 0.0:
            return CommandResult(Outcome.ACCEPTED, "no action")
        if action != 1.0:
            return unsupported("only reboot (param1 = 1)")
        if self.commander.armed:
            return CommandResult(Outcome.DENIED, "Reboot denied: armed")
        self.reboot_requested = True
        self.router.statustext(M.MAV_SEVERITY_INFO, "Rebooting")
        return CommandResult(Outcome.ACCEPTED)
