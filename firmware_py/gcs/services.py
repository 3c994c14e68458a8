"""MAVLink services on the GCS/API links (PX4 dialect): heartbeat, telemetry streams,
commands, parameters, MAVFTP (gcs/ftp.py, over the files given), and the small answers clients
probe for (PING, TIMESYNC).

One ``handle_<message>`` method per message, as in PX4's mavlink_receiver, and one
``_cmd_<name>`` per MAV_CMD. The services know the vehicle only through a small view
(``vehicle.Vehicle``: estimate, reference, last_gps, batteries(), pwm_us(), load(),
sensor_health_bits(), geodetic(), home_altitude_amsl()) and the commander; they never touch
sockets (the HAL links do) or the clock directly. Commander methods are looked up when a command arrives,
so a commander without (say) ``rtl`` answers that command UNSUPPORTED instead of crashing.

Streams are per link (``LinkState.intervals_us``), changed by MAV_CMD_SET_MESSAGE_INTERVAL
(interval -1 disables, 0 restores the default) and read by MAV_CMD_GET_MESSAGE_INTERVAL.
Any streamable message can also be asked for once with MAV_CMD_REQUEST_MESSAGE.
`update` runs every tick (a request is answered on the tick it arrives); what it sends runs
at its own rate, each stream when it is due.
"""
from __future__ import annotations

import math
import struct
from collections import deque
from dataclasses import dataclass
from typing import Callable

from quadsitl_common.geodesy import ned_to_geodetic
from quadsitl_common.mavlink_udp import mavlink, new_codec, parse_datagram

from ..navigation.commander import CommandResult, NavState, Outcome
from ..storage.eeprom import WRITE_US_PER_BYTE
from . import px4_modes
from .ftp import HEADER as FTP_HEADER, FtpServer   # noqa: F401 - FTP_HEADER: the payload header, for tests

M = mavlink
FORCE_MAGIC = 21196             # PX4/MAVLink: param2 of ARM_DISARM that forces it
SENSOR_BITS = (M.MAV_SYS_STATUS_SENSOR_3D_GYRO | M.MAV_SYS_STATUS_SENSOR_3D_ACCEL |
               M.MAV_SYS_STATUS_SENSOR_3D_MAG | M.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE |
               M.MAV_SYS_STATUS_SENSOR_GPS | M.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS |
               M.MAV_SYS_STATUS_AHRS | M.MAV_SYS_STATUS_SENSOR_BATTERY)
PREARM_BIT = getattr(M, "MAV_SYS_STATUS_PREARM_CHECK", 1 << 28)
INT32_MAX = 2**31 - 1           # COMMAND_INT x/y "not set"
DUPLICATE_WINDOW_US = 1_000_000  # a repeat of an executed command within this is re-acked only
HOME_PERIOD_US = 2_000_000      # HOME_POSITION re-broadcast (and when home changes, checked at 10 Hz)
HOME_CHECK_US = 100_000
HOME_MOVED_M = 0.5

# What we really do (AUTOPILOT_VERSION.capabilities): MISSION_ITEM_INT missions, COMMAND_INT,
# bytewise PARAM_VALUE encoding, MAVLink 2. Not: offboard setpoints, terrain; nor FTP yet (gcs/ftp.py serves it).
CAPABILITIES = (M.MAV_PROTOCOL_CAPABILITY_MISSION_INT | M.MAV_PROTOCOL_CAPABILITY_COMMAND_INT |
                M.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE | M.MAV_PROTOCOL_CAPABILITY_MAVLINK2)
FIRMWARE_VERSION = (0, 4, 0)    # major, minor, patch of this firmware: AUTOPILOT_VERSION.middleware_sw_version
# flight_sw_version is the PX4 release whose dialect and behaviour this emulates: QGroundControl
# warns ("supports PX4 Pro firmware Version 1.4.1 and above") on anything older, 0 included
PX4_COMPATIBLE_VERSION = (1, 15, 0)
FIRMWARE_VERSION_TYPE_DEV = 0
UID_PREFIX = 0x5153_4954_0000_0000   # "QSIT": uid = prefix | system id, stable across reboots

ATTITUDE_ONLY_MASK = (M.ATTITUDE_TARGET_TYPEMASK_BODY_ROLL_RATE_IGNORE | M.ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE
                      | M.ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE | M.ATTITUDE_TARGET_TYPEMASK_THROTTLE_IGNORE)

# default streams per link [Hz] (PX4's "normal" mode rates, fewer where the data is slow)
DEFAULT_STREAMS = {"HEARTBEAT": 1.0, "SYS_STATUS": 1.0, "ATTITUDE": 20.0, "ATTITUDE_QUATERNION": 5.0,
                   "LOCAL_POSITION_NED": 10.0, "GLOBAL_POSITION_INT": 10.0, "GPS_RAW_INT": 1.0,
                   "VFR_HUD": 4.0, "BATTERY_STATUS": 0.5, "EXTENDED_SYS_STATE": 1.0,
                   "ESTIMATOR_STATUS": 1.0, "SERVO_OUTPUT_RAW": 5.0, "POSITION_TARGET_LOCAL_NED": 10.0,
                   "ATTITUDE_TARGET": 10.0}
# what can be streamed or requested; HOME_POSITION and AUTOPILOT_VERSION are on request (and
# HOME_POSITION on change), like PX4. HIL_STATE_QUATERNION relays the plant's truth from the sim
# link, off unless a GCS asks (SET_MESSAGE_INTERVAL 115): a flight report compares it with the estimate
STREAMABLE = (*DEFAULT_STREAMS, "HOME_POSITION", "AUTOPILOT_VERSION", "HIL_STATE_QUATERNION")
ON_REQUEST_ONLY = ("AUTOPILOT_VERSION",)
# PX4 (MavlinkReceiver::evaluate_target_ok) answers this whatever component it names: a GCS
# probing a new system does not know its component ids yet. (PROTOCOL_VERSION, 519's answer,
# is not in pymavlink's common dialect, so 519 stays UNSUPPORTED.)
ANY_COMPONENT_COMMANDS = {M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES}
MSG_IDS = {name: getattr(M, f"MAVLINK_MSG_ID_{name}") for name in STREAMABLE}
MSG_NAMES = {msgid: name for name, msgid in MSG_IDS.items()}
# commands that only query: a repeat is answered again rather than re-acked from memory
IDEMPOTENT_COMMANDS = {M.MAV_CMD_REQUEST_MESSAGE, M.MAV_CMD_SET_MESSAGE_INTERVAL,
                       M.MAV_CMD_GET_MESSAGE_INTERVAL, M.MAV_CMD_GET_HOME_POSITION,
                       M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES}
# PARAM_SET integer types in bytewise encoding (mavlink.io parameter protocol)
BYTEWISE_FORMAT = {M.MAV_PARAM_TYPE_INT8: "<b", M.MAV_PARAM_TYPE_UINT8: "<B", M.MAV_PARAM_TYPE_INT16: "<h",
                   M.MAV_PARAM_TYPE_UINT16: "<H", M.MAV_PARAM_TYPE_INT32: "<i", M.MAV_PARAM_TYPE_UINT32: "<I"}
RESULT_CODE = {Outcome.ACCEPTED: M.MAV_RESULT_ACCEPTED, Outcome.DENIED: M.MAV_RESULT_DENIED,
               Outcome.TEMPORARILY_REJECTED: M.MAV_RESULT_TEMPORARILY_REJECTED,
               Outcome.FAILED: M.MAV_RESULT_FAILED, Outcome.IN_PROGRESS: M.MAV_RESULT_IN_PROGRESS}


class Unsupported(CommandResult):
    """A command (or a variant of it) this vehicle does not implement: MAV_RESULT_UNSUPPORTED."""


@dataclass
class Deferred(CommandResult):
    """A command that takes time: ACK IN_PROGRESS now, and `final` when the clock reaches `done_us`."""
    done_us: int = 0
    final: CommandResult | None = None


def unsupported(why: str = "") -> CommandResult:
    return Unsupported(Outcome.DENIED, why)


def is_set(x: float) -> bool:
    """MAVSDK sends NaN for every parameter it does not use."""
    return x is not None and math.isfinite(x)


def _msgid_ok(x: float) -> bool:
    """A MAVLink 2 message id (24 bits) in a float command parameter."""
    return is_set(x) and 0 <= x < 1 << 24 and x == int(x)


@dataclass(frozen=True)
class Command:
    """One COMMAND_LONG or COMMAND_INT, decoded. For COMMAND_INT, p[4] and p[5] are x and y
    scaled to degrees (NaN when INT32_MAX, "not set") and `frame` is its MAV_FRAME."""
    command: int
    p: tuple[float, float, float, float, float, float, float]
    frame: int | None = None        # None: COMMAND_LONG (PX4 takes global coordinates as AMSL)


class LinkState:
    """One GCS link: the HAL link, its MAVLink codec and its telemetry streams.

    ``intervals_us`` maps a stream's message name to its interval (-1: off), ``next_due_us`` to
    the firmware time it is due next. ``next_stream_us`` is the earliest of those due times, so
    a tick with no stream due costs one comparison (most ticks: the fastest default stream is
    20 Hz, the loop 400 Hz). Replacing either map, or `set_interval`, makes it due at once."""

    def __init__(self, link, mav: mavlink.MAVLink, intervals_us: dict[str, int] | None = None):
        self.link, self.mav = link, mav
        self.last_gcs_heartbeat_us: int | None = None
        self._intervals_us: dict[str, int] = dict(intervals_us or {})
        self._next_due_us: dict[str, int] = {}
        self.next_stream_us = 0

    @property
    def intervals_us(self) -> dict[str, int]:
        return self._intervals_us

    @intervals_us.setter
    def intervals_us(self, intervals: dict[str, int]) -> None:
        self._intervals_us, self.next_stream_us = intervals, 0

    @property
    def next_due_us(self) -> dict[str, int]:
        return self._next_due_us

    @next_due_us.setter
    def next_due_us(self, due: dict[str, int]) -> None:
        self._next_due_us, self.next_stream_us = due, 0

    def set_interval(self, name: str, interval_us: int | None, *, now: bool = False) -> None:
        """Stream `name` every `interval_us` (-1: off; None: not a stream on this link), the
        next one at once when `now`, else on its old schedule."""
        if interval_us is None:
            self._intervals_us.pop(name, None)
        else:
            self._intervals_us[name] = interval_us
        if now:
            self._next_due_us[name] = 0
        self.next_stream_us = 0


def quaternion_wxyz(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """Z-Y-X Euler angles -> scalar-first quaternion (body to NED)."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy)


class GcsServices:
    def __init__(self, links, *, system_id: int, params, commander, view, clock,
                 component_id: int = M.MAV_COMP_ID_AUTOPILOT1, missions=None, files=()):
        self.sysid, self.compid = system_id, component_id
        self.ftp = FtpServer(files)             # MAVFTP over these VirtualFiles (none: all FileNotFound)
        self.params = params
        self.commander = commander
        self.view = view                        # VehicleView: estimate, pwm, batteries, load, health
        self.clock = clock
        self.links = [LinkState(l, new_codec(system_id, component_id), self.default_intervals()) for l in links]
        self.bad: dict[str, int] = {}
        self.reboot_requested = False           # MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN: __main__ restarts
        self._statustext: list[tuple[int, str]] = []
        self._param_queue: deque[tuple[LinkState, int]] = deque()     # (link, index) still to send
        # per (link, sender): the last command run, as (key, time_us, MAV_RESULT)
        self._recent: dict[tuple, tuple[tuple, int, int]] = {}
        self._home_sent: tuple | None = None
        self._next_home_us = 0
        self._next_home_check_us = 0
        self._after_ack: list[Callable[[], None]] = []      # sends that follow the COMMAND_ACK
        self._photo_seq = 0
        self._text_id = 0                   # STATUSTEXT.id of the last chunked text
        self._deferred: list[tuple[int, LinkState, int, tuple[int, int], CommandResult]] = []
        self._handlers: dict[str, Callable] = {
            name[len("handle_"):].upper(): getattr(self, name) for name in dir(self)
            if name.startswith("handle_")}
        self._commands: dict[int, Callable[[Command, LinkState], CommandResult]] = {
            M.MAV_CMD_COMPONENT_ARM_DISARM: self._cmd_arm_disarm,
            M.MAV_CMD_NAV_TAKEOFF: self._cmd_takeoff,
            M.MAV_CMD_NAV_LAND: lambda c, ls: self._call("land"),
            M.MAV_CMD_NAV_RETURN_TO_LAUNCH: lambda c, ls: self._call("rtl"),
            M.MAV_CMD_DO_SET_MODE: self._cmd_set_mode,
            M.MAV_CMD_MISSION_START: self._cmd_mission_start,
            M.MAV_CMD_DO_SET_MISSION_CURRENT: self._cmd_set_mission_current,
            M.MAV_CMD_DO_CHANGE_SPEED: self._cmd_change_speed,
            M.MAV_CMD_DO_REPOSITION: self._cmd_reposition,
            M.MAV_CMD_DO_LAND_START: lambda c, ls: self._call("land_start"),
            M.MAV_CMD_DO_SET_CAM_TRIGG_DIST: self._cmd_trigger_distance,
            M.MAV_CMD_IMAGE_START_CAPTURE: lambda c, ls: self._call("start_capture", c.p[1], c.p[2]),
            M.MAV_CMD_IMAGE_STOP_CAPTURE: lambda c, ls: self._call("stop_capture"),
            M.MAV_CMD_PREFLIGHT_STORAGE: self._cmd_preflight_storage,
            M.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN: self._cmd_reboot,
            M.MAV_CMD_REQUEST_MESSAGE: self._cmd_request_message,
            M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
                lambda c, ls: self._send_requested(ls, "AUTOPILOT_VERSION"),
            M.MAV_CMD_GET_HOME_POSITION: lambda c, ls: self._send_requested(ls, "HOME_POSITION"),
            M.MAV_CMD_SET_MESSAGE_INTERVAL: self._cmd_set_message_interval,
            M.MAV_CMD_GET_MESSAGE_INTERVAL: self._cmd_get_message_interval,
        }
        # --- mission protocol (gcs/missions.py): MISSION_* handlers ---
        self.missions = missions                # MissionService or None
        if missions is not None:
            self._handlers.update(missions.handlers())
        # --- end mission protocol ---

    @staticmethod
    def default_intervals() -> dict[str, int]:
        return {k: round(1e6 / v) for k, v in DEFAULT_STREAMS.items()}

    # ------------------------------------------------------------------ outgoing
    def statustext(self, severity: int, text: str) -> None:
        """Queue a STATUSTEXT for every link (sent on the next update)."""
        self._statustext.append((severity, text))

    def _statustext_chunks(self, severity: int, text: str) -> list:
        """One STATUSTEXT, or for a text over 50 bytes MAVLink 2 chunks sharing a non-zero id
        (the last one shorter than 50 bytes, so a receiver knows it is complete)."""
        data = text.encode("utf-8", "replace")
        if len(data) <= 50:
            return [mavlink.MAVLink_statustext_message(severity, data, 0, 0)]
        self._text_id = self._text_id % 65535 + 1
        pieces = [data[i:i + 50] for i in range(0, len(data), 50)]
        if len(pieces[-1]) == 50:
            pieces.append(b"")
        return [mavlink.MAVLink_statustext_message(severity, p, self._text_id, k) for k, p in enumerate(pieces)]

    def _send_all(self, build: Callable[[mavlink.MAVLink], object]) -> None:
        for ls in self.links:
            ls.link.send(build(ls.mav).pack(ls.mav))

    def _unknown_param(self, text: str, severity: int) -> None:
        """No PARAM_VALUE for a parameter we do not have (as PX4), but say so every time, in
        PX4's words ("[pm] unknown param: NAME"): a typo in a script must not pass unseen."""
        self.bad["request for an unknown parameter"] = self.bad.get("request for an unknown parameter", 0) + 1
        self.statustext(severity, f"[pm] {text}"[:200])

    def _count_bad(self, kind: str) -> None:
        n = self.bad.get(kind, 0) + 1
        self.bad[kind] = n
        if n == 1:
            self.statustext(M.MAV_SEVERITY_WARNING, f"ignored {kind}"[:50])

    # ------------------------------------------------------------------ every tick
    def update(self) -> None:
        """Receive and answer (a client waits on every request), then send what is due: queued
        texts and parameters, mission retries, HOME_POSITION and the streams. Each part costs a
        comparison or two on a tick where it has nothing to do."""
        now = self.clock.now_us()
        for ls in self.links:
            for data in ls.link.receive():
                msgs, nbad = parse_datagram(ls.mav, data)
                if nbad:
                    self._count_bad("malformed MAVLink")
                for msg in msgs:
                    self._dispatch(ls, msg, now)
        if self._deferred:
            self._finish_deferred(now)
        self._send_camera_triggers()
        while self._statustext:
            sev, text = self._statustext.pop(0)
            for chunk in self._statustext_chunks(sev, text):
                self._send_all(lambda mav, c=chunk: c)
        if self._param_queue:
            self._send_params()
        if self.missions is not None:           # mission protocol: retries, MISSION_CURRENT 1 Hz
            self.missions.update(self.links, now)
        self._broadcast_home(now)
        built: dict[str, list] = {}         # a stream due on several links is built once
        for ls in self.links:
            if now >= ls.next_stream_us:
                self._send_streams(ls, now, built)

    def _send_streams(self, ls: LinkState, now: int, built: dict[str, list]) -> None:
        """Every stream of `ls` due at `now`, and when the next one is due."""
        soonest = math.inf
        due_us = ls.next_due_us
        for name, interval in ls.intervals_us.items():
            if interval <= 0:
                continue
            due = due_us.get(name, 0)
            if now >= due:
                nxt = due + interval
                due = due_us[name] = nxt if nxt > now else now + interval   # no burst after a pause
                msgs = built.get(name)
                if msgs is None:
                    msgs = built[name] = self._build(name, ls.mav, now)
                for msg in msgs:
                    ls.link.send(msg.pack(ls.mav))         # this link's sequence number
            if due < soonest:
                soonest = due
        ls.next_stream_us = soonest

    def _dispatch(self, ls: LinkState, msg, now: int) -> None:
        handler = self._handlers.get(msg.get_type())
        if handler is None:
            return                  # messages we have no service for are ignored, as PX4 does
        try:
            handler(ls, msg, now)
        except Exception as exc:   # noqa: BLE001 - input from the network never stops the loop
            self._count_bad(f"bad {msg.get_type()}: {type(exc).__name__}"[:40])

    def _for_us(self, msg) -> bool:
        # another vehicle's traffic is normal behind a router (MAVProxy, mavlink-router): ignored
        # silently, as PX4 does, not counted as an error
        return getattr(msg, "target_system", 0) in (0, self.sysid)

    def _for_our_component(self, msg) -> bool:
        """Addressed to our system (or all) and to our component (or all). Other components of
        our system (a camera, a gimbal) would answer for themselves: not an error."""
        return self._for_us(msg) and getattr(msg, "target_component", 0) in (0, self.compid)

    # ------------------------------------------------------------------ streams
    def _build(self, name: str, mav, now: int) -> list:
        """The messages of stream `name` now ([] when there is no data for it yet)."""
        msg = self._build_stream(name, mav, now)
        if msg is None:
            return []
        return msg if isinstance(msg, list) else [msg]

    def _build_stream(self, name: str, mav, now: int):
        v = self.view
        boot_ms = now // 1000
        if name == "HEARTBEAT":
            return mav.heartbeat_encode(M.MAV_TYPE_QUADROTOR, M.MAV_AUTOPILOT_PX4, self.base_mode(),
                                        self.custom_mode(), self.system_status())
        if name == "AUTOPILOT_VERSION":
            return self._autopilot_version(mav)
        if name == "HOME_POSITION":
            return self._home_position(mav, now)
        if name == "EXTENDED_SYS_STATE":
            return mav.extended_sys_state_encode(M.MAV_VTOL_STATE_UNDEFINED, self.landed_state())
        if name == "BATTERY_STATUS":
            return [self._battery_status(mav, b) for b in v.batteries()]
        if name == "SYS_STATUS":
            return self._sys_status(mav)
        if name == "SERVO_OUTPUT_RAW":
            pwm = [int(round(p)) for p in v.pwm_us()] + [0] * 8
            return mav.servo_output_raw_encode(now % 2**32, 0, *pwm[:8])
        if name == "GPS_RAW_INT":
            return self._gps_raw_int(mav, now)
        if name == "HIL_STATE_QUATERNION":
            return self._truth(mav)
        if name == "POSITION_TARGET_LOCAL_NED":
            return self._position_target(mav, boot_ms)
        if name == "ATTITUDE_TARGET":
            target = getattr(self.view, "attitude_target", lambda: None)()
            if target is None:
                return None
            # only the attitude is a setpoint here: body rates and thrust are marked ignored
            return mav.attitude_target_encode(boot_ms, ATTITUDE_ONLY_MASK, quaternion_wxyz(*target), 0.0, 0.0, 0.0, 0.0)
        est = v.estimate
        if est is None:
            return None
        if name == "ATTITUDE":
            r, p, y = est.euler_rad
            return mav.attitude_encode(boot_ms, r, p, y, *est.rates_frd_rad_s)
        if name == "ATTITUDE_QUATERNION":
            return mav.attitude_quaternion_encode(boot_ms, *quaternion_wxyz(*est.euler_rad),
                                                  *est.rates_frd_rad_s)
        if name == "LOCAL_POSITION_NED":
            return mav.local_position_ned_encode(boot_ms, *est.pos_ned_m, *est.vel_ned_m_s)
        if name == "ESTIMATOR_STATUS":
            return self._estimator_status(mav, est)
        if est.origin is None:
            return None
        vn, ve, vd = est.vel_ned_m_s
        hdg_deg = math.degrees(est.euler_rad[2]) % 360
        lat, lon, alt = v.geodetic()
        if name == "GLOBAL_POSITION_INT":
            home = self.commander.home_ned if self.commander is not None else None
            home_d = home[2] if home else 0.0
            return mav.global_position_int_encode(boot_ms, int(round(lat * 1e7)), int(round(lon * 1e7)),
                                                  int(round(alt * 1000)),
                                                  int(round((home_d - est.pos_ned_m[2]) * 1000)),
                                                  int(vn * 100), int(ve * 100), int(vd * 100),
                                                  int(hdg_deg * 100))
        if name == "VFR_HUD":
            pwm = list(v.pwm_us())
            throttle = sum(min(max((p - 1000.0) / 10.0, 0.0), 100.0) for p in pwm) / len(pwm) if pwm else 0
            ground = math.hypot(vn, ve)        # no airspeed sensor: PX4 reports ground speed too
            return mav.vfr_hud_encode(ground, ground, int(hdg_deg), int(round(throttle)), alt, -vd)
        return None

    def _position_target(self, mav, boot_ms: int):
        """The reference the controller tracks (position, velocity, acceleration, yaw, yaw rate)."""
        ref = self.view.reference
        if ref is None:
            return None
        return mav.position_target_local_ned_encode(boot_ms, M.MAV_FRAME_LOCAL_NED, 0, *ref.pos_ned_m,
                                                    *ref.vel_ned_m_s, *ref.accel_ned_m_s2, ref.yaw_rad,
                                                    ref.yaw_rate_rad_s)

    def _truth(self, mav):
        t = self.view.truth()
        if t is None:
            return None
        return mav.hil_state_quaternion_encode(t.time_usec, t.attitude_quaternion, t.rollspeed, t.pitchspeed,
                                               t.yawspeed, t.lat, t.lon, t.alt, t.vx, t.vy, t.vz,
                                               t.ind_airspeed, t.true_airspeed, t.xacc, t.yacc, t.zacc)

    def _sys_status(self, mav):
        v = self.view
        health = v.sensor_health_bits() & SENSOR_BITS
        present = SENSOR_BITS
        prearm = getattr(self.commander, "prearm_failure", None)
        if prearm is not None:              # only claim a prearm check we can evaluate
            present |= PREARM_BIT
            if prearm() is None:
                health |= PREARM_BIT
        b = v.batteries()
        volt_mv = int(b[0].voltage_v * 1000) if b and math.isfinite(b[0].voltage_v) else 65535
        amps_ca = int(sum(x.current_a for x in b) * 100) if b else -1
        remaining = int(min(x.remaining for x in b) * 100) if b and all(x.remaining >= 0 for x in b) else -1
        overruns, late, p99_us = v.loop_timing()
        # errors_count1..4 are autopilot-specific: sim-link bad input, task overruns, and in
        # real time the ticks that started > 0.5 ms late and the p99 tick-start lateness [us]
        return mav.sys_status_encode(present, present, health, min(int(v.load() * 1000), 1000), volt_mv,
                                     amps_ca, remaining, 0, sum(self.bad.values()) % 65536,
                                     v.bad_input_count() % 65536, min(overruns, 65535), min(late, 65535),
                                     min(int(p99_us), 65535))

    def _battery_status(self, mav, b):
        cells = self.params.get("BAT_N_CELLS") if self.params is not None else 1
        volts = [65535] * 10                # per cell [mV]; 65535: no such cell
        if math.isfinite(b.voltage_v):
            for i in range(min(int(cells), 10)):
                volts[i] = min(int(b.voltage_v / cells * 1000), 65534)
        amps_ca = int(b.current_a * 100) if math.isfinite(b.current_a) else -1
        remaining = int(round(b.remaining * 100)) if b.remaining >= 0 else -1
        return mav.battery_status_encode(b.index, M.MAV_BATTERY_FUNCTION_ALL, M.MAV_BATTERY_TYPE_LIPO,
                                         32767, volts, amps_ca, -1, -1, remaining)

    def _estimator_status(self, mav, est):
        flags = 0
        if est.valid:
            flags |= (M.ESTIMATOR_ATTITUDE | M.ESTIMATOR_VELOCITY_HORIZ | M.ESTIMATOR_VELOCITY_VERT |
                      M.ESTIMATOR_POS_HORIZ_REL | M.ESTIMATOR_POS_VERT_ABS | M.ESTIMATOR_PRED_POS_HORIZ_REL)
            if est.origin is not None:
                flags |= M.ESTIMATOR_POS_HORIZ_ABS | M.ESTIMATOR_PRED_POS_HORIZ_ABS
        # GPS velocity and position test ratios of the last fix (PX4: > 1 is rejected); the
        # magnetometer, height, airspeed and terrain ratios are not computed here: 0
        ratios = getattr(self.view, "estimator_test_ratios", None)
        vel_ratio, pos_ratio = ratios() if ratios is not None else (0.0, 0.0)
        p = self.params
        acc_h = p.get("EST_GPS_P_NOISE") if p is not None else 0.0
        return mav.estimator_status_encode(est.time_us, flags, vel_ratio, pos_ratio, 0, 0, 0, 0, acc_h, acc_h)

    def _gps_raw_int(self, mav, now: int):
        g = self.view.last_gps
        if g is None:
            return None
        vn, ve, _ = g.vel_ned_m_s
        cog = int(round(math.degrees(math.atan2(ve, vn)) % 360 * 100)) if math.hypot(vn, ve) > 0.2 else 65535
        return mav.gps_raw_int_encode(g.time_us, g.fix_type, int(round(g.lat_deg * 1e7)),
                                      int(round(g.lon_deg * 1e7)), int(round(g.alt_amsl_m * 1000)),
                                      min(int(g.eph_m * 100), 65535), min(int(g.epv_m * 100), 65535),
                                      min(int(math.hypot(vn, ve) * 100), 65534), cog,
                                      min(g.satellites, 255))

    def home(self) -> tuple[tuple[float, float, float], tuple[float, float, float]] | None:
        """((lat deg, lon deg, alt m AMSL), home NED) or None while there is no home.

        The commander's `home_geodetic` when it has one; otherwise home_ned (or, before the
        first arming, the estimator origin, which is home until then) placed by the origin."""
        c, est = self.commander, getattr(self.view, "estimate", None)
        if c is None:
            return None
        home_ned = c.home_ned
        geo = getattr(c, "home_geodetic", None)
        if geo is not None:
            return tuple(geo), tuple(home_ned) if home_ned else (0.0, 0.0, 0.0)
        if est is None or est.origin is None:
            return None
        ned = tuple(home_ned) if home_ned else (0.0, 0.0, 0.0)
        return ned_to_geodetic(*ned, est.origin), ned

    def _home_position(self, mav, now: int):
        h = self.home()
        if h is None:
            return None
        (lat, lon, alt), (n, e, d) = h
        return mav.home_position_encode(int(round(lat * 1e7)), int(round(lon * 1e7)), int(round(alt * 1000)),
                                        n, e, d, [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0, now)

    def _broadcast_home(self, now: int) -> None:
        """HOME_POSITION on every link when home changes, and every HOME_PERIOD_US."""
        if self.commander is None or now < self._next_home_check_us:
            return
        self._next_home_check_us = now + HOME_CHECK_US
        h = self.home()
        if h is None or (not self._home_moved(h) and now < self._next_home_us):
            return
        self._home_sent, self._next_home_us = h, now + HOME_PERIOD_US
        for ls in self.links:
            if ls.intervals_us.get("HOME_POSITION", 0) >= 0:     # -1 via SET_MESSAGE_INTERVAL: silent
                ls.link.send(self._home_position(ls.mav, now).pack(ls.mav))

    def _home_moved(self, h) -> bool:
        """More than HOME_MOVED_M from the home last broadcast (before arming, home follows the
        estimate: its noise is not a new home)."""
        if self._home_sent is None:
            return True
        (lat, lon, alt), _ = h
        (lat0, lon0, alt0), _ = self._home_sent
        north = (lat - lat0) * 111_320.0
        east = (lon - lon0) * 111_320.0 * math.cos(math.radians(lat0))
        return math.hypot(north, east) > HOME_MOVED_M or abs(alt - alt0) > HOME_MOVED_M

    def _autopilot_version(self, mav):
        def packed(version):
            major, minor, patch = version
            return (major << 24) | (minor << 16) | (patch << 8) | FIRMWARE_VERSION_TYPE_DEV
        return mav.autopilot_version_encode(CAPABILITIES, packed(PX4_COMPATIBLE_VERSION), packed(FIRMWARE_VERSION),
                                            0, 0, list(b"quadsitl"), [0] * 8, [0] * 8, 0, 0, UID_PREFIX | self.sysid)

    def landed_state(self) -> int:
        c = self.commander
        fn = getattr(c, "landed_state", None)
        if callable(fn):
            return fn()
        if not c.armed or c.landed:
            return M.MAV_LANDED_STATE_ON_GROUND
        name = c.nav.name
        return {"TAKEOFF": M.MAV_LANDED_STATE_TAKEOFF, "LAND": M.MAV_LANDED_STATE_LANDING}.get(
            name, M.MAV_LANDED_STATE_IN_AIR)

    def base_mode(self) -> int:
        main, _ = px4_modes.of_nav(self._mode().name)
        mode = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | M.MAV_MODE_FLAG_STABILIZE_ENABLED | \
            M.MAV_MODE_FLAG_GUIDED_ENABLED           # PX4 get_mavlink_navigation_mode()
        mode |= M.MAV_MODE_FLAG_AUTO_ENABLED if main == "AUTO" else M.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
        if self.commander.armed:
            mode |= M.MAV_MODE_FLAG_SAFETY_ARMED
        return mode

    def custom_mode(self) -> int:
        return px4_modes.custom_mode(*px4_modes.of_nav(self._mode().name))

    def _mode(self):
        """The mode a GCS sees (on the ground, the mode chosen there)."""
        return getattr(self.commander, "mode", self.commander.nav)

    def system_status(self) -> int:
        if getattr(self.commander, "failsafe", False):
            return M.MAV_STATE_CRITICAL
        return M.MAV_STATE_ACTIVE if self.commander.armed else M.MAV_STATE_STANDBY

    # ------------------------------------------------------------------ handlers
    def handle_heartbeat(self, ls: LinkState, msg, now: int) -> None:
        if msg.type == M.MAV_TYPE_GCS:
            ls.last_gcs_heartbeat_us = now
            fn = getattr(self.commander, "gcs_heartbeat", None)
            if fn is not None:
                fn(now)

    def handle_ping(self, ls: LinkState, msg, now: int) -> None:
        # a request has target 0/0; a PING addressed to us is someone's answer: nothing to do
        if msg.target_system == 0:
            ls.link.send(ls.mav.ping_encode(msg.time_usec, msg.seq, msg.get_srcSystem(),
                                            msg.get_srcComponent()).pack(ls.mav))

    def handle_timesync(self, ls: LinkState, msg, now: int) -> None:
        # tc1 == 0 is a request: answer with our clock (sim time) in ns, echoing ts1
        if msg.tc1 == 0:
            ls.link.send(ls.mav.timesync_encode(now * 1000, msg.ts1).pack(ls.mav))

    def handle_file_transfer_protocol(self, ls: LinkState, msg, now: int) -> None:
        """MAVFTP (gcs/ftp.py): every reply goes back on this link to the sender, and what the
        server has to say (an upload refused, and why) as STATUSTEXT. Files that are not served,
        MAVProxy's @PARAM/param.pck among them, are NAKed FileNotFound, so MAVProxy falls back
        to PARAM_REQUEST_LIST at once."""
        if msg.target_system not in (0, self.sysid) or msg.target_component not in (0, self.compid):
            return
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        result = self.ftp.handle(bytes(msg.payload), client=src, now_us=now)
        if result.bad_input:
            self._count_bad(result.bad_input)
        for reply in result.replies:
            ls.link.send(ls.mav.file_transfer_protocol_encode(0, *src, list(reply)).pack(ls.mav))
        for notice in result.notices:
            self.statustext(notice.severity, notice.text)

    def handle_set_mode(self, ls: LinkState, msg, now: int) -> None:
        """The legacy SET_MODE message: PX4 (handle_message_set_mode) runs it as DO_SET_MODE and
        acks that command."""
        if not self._for_us(msg):
            return
        main, sub = px4_modes.decode(msg.custom_mode)
        cmd = Command(M.MAV_CMD_DO_SET_MODE, (float(msg.base_mode), float(main), float(sub),
                                               math.nan, math.nan, math.nan, math.nan))
        self._run_command(ls, msg, cmd, 0, now)

    def handle_command_long(self, ls: LinkState, msg, now: int) -> None:
        if not (self._for_our_component(msg) or (self._for_us(msg) and msg.command in ANY_COMPONENT_COMMANDS)):
            return
        params = (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7)
        self._run_command(ls, msg, Command(msg.command, params), msg.confirmation, now)

    def handle_command_int(self, ls: LinkState, msg, now: int) -> None:
        if not (self._for_our_component(msg) or (self._for_us(msg) and msg.command in ANY_COMPONENT_COMMANDS)):
            return
        scale = 1e-7 if msg.frame in (M.MAV_FRAME_GLOBAL, M.MAV_FRAME_GLOBAL_INT, M.MAV_FRAME_GLOBAL_RELATIVE_ALT,
                                      M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT) else 1.0
        x = math.nan if msg.x == INT32_MAX else msg.x * scale
        y = math.nan if msg.y == INT32_MAX else msg.y * scale
        params = (msg.param1, msg.param2, msg.param3, msg.param4, x, y, msg.z)
        self._run_command(ls, msg, Command(msg.command, params, msg.frame), 0, now)

    def _run_command(self, ls: LinkState, msg, cmd: Command, confirmation: int, now: int) -> None:
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        # A duplicate is the sender's last command again within DUPLICATE_WINDOW_US: a datagram
        # the network doubled, or a retransmission after a lost ack (confirmation + 1, as MAVSDK
        # sends it), so confirmation is not part of what makes it new. arm, disarm, arm is three
        # commands: only a repeat of the very last one is re-acked without running.
        key = (cmd.command, cmd.frame, tuple(repr(x) for x in cmd.p))
        sender = (id(ls), src)
        last = self._recent.get(sender)
        if last is not None and last[0] == key and now - last[1] < DUPLICATE_WINDOW_US:
            code = last[2]
        else:
            fn = self._commands.get(cmd.command)
            result = fn(cmd, ls) if fn is not None else unsupported()
            if isinstance(result, Deferred):
                self._deferred.append((result.done_us, ls, cmd.command, src, result.final))
            if isinstance(result, Unsupported):
                code = M.MAV_RESULT_UNSUPPORTED
            else:
                code = RESULT_CODE.get(result.outcome,
                                       getattr(M, f"MAV_RESULT_{result.outcome.name}", M.MAV_RESULT_FAILED))
                if result.outcome is not Outcome.ACCEPTED and result.reason and \
                        all(t != result.reason for _, t in self._statustext):
                    self.statustext(M.MAV_SEVERITY_WARNING, result.reason)   # PX4 says why it refused
            if cmd.command in IDEMPOTENT_COMMANDS:
                pass                                # queries are answered afresh and leave it be
            elif code in (M.MAV_RESULT_ACCEPTED, M.MAV_RESULT_IN_PROGRESS):
                self._recent[sender] = (key, now, code)
            else:
                self._recent.pop(sender, None)      # a refusal: asking again is evaluated again
        ls.link.send(ls.mav.command_ack_encode(cmd.command, code, 0, 0, *src).pack(ls.mav))
        after, self._after_ack = self._after_ack, []
        for send in after:                      # e.g. the message a REQUEST_MESSAGE asked for
            send()

    def _finish_deferred(self, now: int) -> None:
        """The final COMMAND_ACK of commands that answered IN_PROGRESS, once their work is done."""
        due = [d for d in self._deferred if d[0] <= now]
        if not due:
            return
        self._deferred = [d for d in self._deferred if d[0] > now]
        for _, ls, command, src, final in due:
            code = RESULT_CODE.get(final.outcome, M.MAV_RESULT_FAILED)
            if final.reason:
                self.statustext(M.MAV_SEVERITY_INFO if code == M.MAV_RESULT_ACCEPTED else M.MAV_SEVERITY_WARNING,
                                final.reason)
            ls.link.send(ls.mav.command_ack_encode(command, code, 100, 0, *src).pack(ls.mav))

    def _call(self, method: str, *args) -> CommandResult:
        """commander.<method>(*args), or UNSUPPORTED if this commander has no such method."""
        fn = getattr(self.commander, method, None)
        if fn is None:
            return unsupported(f"commander has no {method}")
        return fn(*args)

    # ------------------------------------------------------------------ commands
    def _cmd_arm_disarm(self, c: Command, ls) -> CommandResult:
        p1, p2 = c.p[0], c.p[1]
        force = is_set(p2) and abs(p2 - FORCE_MAGIC) < 0.5      # NaN: not forced
        if p1 == 1.0:
            return self.commander.arm(force)
        if p1 == 0.0:
            return self.commander.disarm(force)
        return CommandResult(Outcome.DENIED, "Arming: param1 must be 0 or 1")

    def _cmd_takeoff(self, c: Command, ls) -> CommandResult:
        # PX4: param7 is the take-off altitude AMSL; NaN means MIS_TAKEOFF_ALT above home
        alt_amsl = c.p[6]
        if c.frame in (M.MAV_FRAME_GLOBAL_RELATIVE_ALT, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT) and is_set(alt_amsl):
            return self.commander.takeoff(alt_amsl)
        if is_set(alt_amsl):
            home_alt = self.view.home_altitude_amsl()
            if home_alt is None:
                return CommandResult(Outcome.DENIED, "Takeoff denied: home not set")
            return self.commander.takeoff(alt_amsl - home_alt)
        return self.commander.takeoff(None)

    def _cmd_set_mode(self, c: Command, ls) -> CommandResult:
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
        names = px4_modes.nav_names(main, sub)
        nav = next((NavState[n] for n in names if n in NavState.__members__), None)
        if nav is None:
            return unsupported(f"mode {main}.{sub}")
        if hasattr(self.commander, "set_mode"):
            return self.commander.set_mode(nav)
        # a commander without set_mode: the commands that enter these states
        if nav.name in ("LOITER", "HOLD"):
            return CommandResult(Outcome.ACCEPTED) if self.commander.nav is nav else self.commander.hold()
        if nav.name == "LAND":
            return self._call("land")
        if nav.name == "TAKEOFF":
            return self._call("takeoff", None)
        return unsupported(f"mode {nav.name}")

    def _cmd_mission_start(self, c: Command, ls) -> CommandResult:
        first = c.p[0]
        return self._call("mission_start", int(first) if is_set(first) and first > 0 else None)

    def _cmd_set_mission_current(self, c: Command, ls) -> CommandResult:
        seq, reset = c.p[0], is_set(c.p[1]) and c.p[1] == 1
        if (not is_set(seq) or seq == -1) and reset and self.missions is not None:
            seq = self.missions.current            # -1 with reset: reset, stay on the current item
        if not is_set(seq) or seq == -1:
            return CommandResult(Outcome.ACCEPTED, "no change")
        if hasattr(self.commander, "set_mission_current"):
            return self.commander.set_mission_current(int(seq), reset)
        if self.missions is None:
            return unsupported("no missions")
        if not self.missions.set_current(int(seq)):
            return CommandResult(Outcome.DENIED, f"Mission item {int(seq)} not in the mission")
        hook = self.missions.on_current_set
        if hook is not None:
            hook(int(seq))
        return CommandResult(Outcome.ACCEPTED)

    def _cmd_change_speed(self, c: Command, ls) -> CommandResult:
        speed = c.p[1]          # param1 speed type (ground/air: the same here), param2 m/s, -1 no change
        if not is_set(speed):
            return CommandResult(Outcome.DENIED, "Change speed: param2 (speed) not set")
        if speed == -1:
            return CommandResult(Outcome.ACCEPTED, "no change")
        if speed == -2:         # MAVLink: back to the default cruise speed
            speed = self.params.get("MPC_XY_VEL_MAX")
        if speed <= 0:
            return CommandResult(Outcome.DENIED, f"Change speed: {speed:g} m/s not positive")
        return self._call("change_speed", float(speed))

    def _cmd_reposition(self, c: Command, ls) -> CommandResult:
        """DO_REPOSITION: go to lat/lon (param5/6 or COMMAND_INT x/y) at altitude param7 and hold
        there; unset coordinates keep the current ones, NaN yaw (param4) keeps the heading."""
        lat, lon, alt, yaw = c.p[4], c.p[5], c.p[6], c.p[3]
        est = self.view.estimate
        if est is None or est.origin is None:
            return CommandResult(Outcome.TEMPORARILY_REJECTED, "Reposition denied: no global position")
        cur_lat, cur_lon, cur_alt = self.view.geodetic()
        if is_set(alt) and c.frame in (M.MAV_FRAME_GLOBAL_RELATIVE_ALT, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT):
            home_alt = self.view.home_altitude_amsl()
            if home_alt is None:
                return CommandResult(Outcome.DENIED, "Reposition denied: home not set")
            alt += home_alt
        lat = lat if is_set(lat) and lat != 0 else cur_lat
        lon = lon if is_set(lon) and lon != 0 else cur_lon
        alt = alt if is_set(alt) else cur_alt
        if not (abs(lat) <= 90 and abs(lon) <= 180):
            return CommandResult(Outcome.DENIED, f"Reposition denied: {lat:g}, {lon:g} not a position")
        return self._call("reposition", lat, lon, alt, yaw if is_set(yaw) else math.nan)

    def _cmd_trigger_distance(self, c: Command, ls) -> CommandResult:
        dist = c.p[0]
        if not is_set(dist) or dist < 0:
            return CommandResult(Outcome.DENIED, f"Trigger distance {dist} not valid")
        return self._call("set_trigger_distance", dist) or CommandResult(Outcome.ACCEPTED)

    def _send_camera_triggers(self) -> None:
        """CAMERA_TRIGGER for every photo the navigator took since the last tick (PX4 sends it too)."""
        shots = getattr(self.commander, "camera_triggers", None)
        if not shots:
            return
        for time_us in shots:
            self._photo_seq += 1
            self._send_all(lambda mav, t=time_us, n=self._photo_seq: mav.camera_trigger_encode(t, n))
        shots.clear()

    def _cmd_preflight_storage(self, c: Command, ls) -> CommandResult:
        """param1: 0 read the parameters from the EEPROM, 1 write them, 2 reset to defaults (and
        write). Read and reset change gains and limits, so not while armed."""
        action = c.p[0]
        if action not in (0.0, 1.0, 2.0):
            return unsupported("param1 must be 0, 1 or 2")
        if action != 1.0 and self.commander.armed:
            return CommandResult(Outcome.TEMPORARILY_REJECTED, "Parameter load/reset denied: armed")
        try:
            if action == 0.0:
                report = self.params.load()
                if report.problem:
                    self.statustext(M.MAV_SEVERITY_WARNING, f"params: {report.problem}")
            elif action == 2.0:
                self.params.reset_to_defaults()
                self.params.save()
            else:
                written = self.params.save()
                # an EEPROM write takes time (ATmega2560: 3.3 ms a byte); FRAM is instant
                write_us = written * WRITE_US_PER_BYTE.get(getattr(self.params.eeprom, "board", ""), 0)
                if write_us > 0:
                    return Deferred(Outcome.IN_PROGRESS, done_us=self.clock.now_us() + write_us,
                                    final=CommandResult(Outcome.ACCEPTED, "Parameters saved"))
        except Exception as exc:     # a full or failing EEPROM: report, never crash the loop
            return CommandResult(Outcome.FAILED, f"Parameter storage failed: {exc}")
        self.statustext(M.MAV_SEVERITY_INFO, {0.0: "Parameters loaded", 1.0: "Parameters saved",
                                              2.0: "Parameters reset to defaults"}[action])
        return CommandResult(Outcome.ACCEPTED)

    def _cmd_reboot(self, c: Command, ls) -> CommandResult:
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
        self.statustext(M.MAV_SEVERITY_INFO, "Rebooting")
        return CommandResult(Outcome.ACCEPTED)

    def _send_requested(self, ls: LinkState, name: str) -> CommandResult:
        msgs = self._build(name, ls.mav, self.clock.now_us())
        if not msgs:
            return CommandResult(Outcome.DENIED, "")        # e.g. HOME_POSITION before home is set (PX4: DENIED)
        self._after_ack.extend(lambda m=m: ls.link.send(m.pack(ls.mav)) for m in msgs)
        return CommandResult(Outcome.ACCEPTED)

    def _cmd_request_message(self, c: Command, ls) -> CommandResult:
        msgid = c.p[0]
        if is_set(msgid) and int(msgid) == M.MAVLINK_MSG_ID_MESSAGE_INTERVAL:   # param2: of which message
            return self._cmd_get_message_interval(Command(M.MAV_CMD_GET_MESSAGE_INTERVAL, (c.p[1], *c.p[1:])), ls)
        name = MSG_NAMES.get(int(msgid)) if _msgid_ok(msgid) else None
        if name is None:
            return CommandResult(Outcome.DENIED, "")         # PX4: a message it cannot send is DENIED
        return self._send_requested(ls, name)

    def _cmd_set_message_interval(self, c: Command, ls) -> CommandResult:
        msgid, interval = c.p[0], c.p[1]
        name = MSG_NAMES.get(int(msgid)) if _msgid_ok(msgid) else None
        # PX4 refuses to touch the heartbeat: a GCS that turned it off would lose the vehicle
        if name is None or name in ON_REQUEST_ONLY or name == "HEARTBEAT":
            return CommandResult(Outcome.FAILED, "")
        if not is_set(interval):
            return CommandResult(Outcome.DENIED, f"Message interval {interval} not valid")
        if interval < 0:                               # PX4: any negative interval is "off"
            ls.set_interval(name, -1)
        elif interval == 0:                        # back to the default (None: not a default stream)
            ls.set_interval(name, self.default_intervals().get(name))
        else:
            # at most 1 kHz (the loop is slower), at least once in INT32_MAX us (MESSAGE_INTERVAL's
            # field); the first one now
            ls.set_interval(name, min(max(int(interval), 1000), INT32_MAX), now=True)
        return CommandResult(Outcome.ACCEPTED)

    def _cmd_get_message_interval(self, c: Command, ls) -> CommandResult:
        msgid = c.p[0]
        if not _msgid_ok(msgid):
            return CommandResult(Outcome.DENIED, "")
        name = MSG_NAMES.get(int(msgid))
        interval = 0 if name is None else int(ls.intervals_us.get(name, -1))   # 0: not available here
        if name == "HOME_POSITION" and interval == -1 and ls.intervals_us.get(name) is None:
            interval = HOME_PERIOD_US                  # not streamed, but re-broadcast at this period
        msg = ls.mav.message_interval_encode(int(msgid), interval)
        self._after_ack.append(lambda: ls.link.send(msg.pack(ls.mav)))
        return CommandResult(Outcome.ACCEPTED)

    # ------------------------------------------------------------------ parameters
    def _param_value(self, mav, index: int):
        row, value = self.params.by_index(index)
        if row.type == "INT32":
            ptype = M.MAV_PARAM_TYPE_INT32
            wire = struct.unpack("<f", struct.pack("<i", int(value)))[0]   # bytewise encoding
        else:
            ptype = M.MAV_PARAM_TYPE_REAL32
            wire = float(value)
        return mav.param_value_encode(row.name.encode(), wire, ptype, self.params.count, index)

    def handle_param_request_list(self, ls: LinkState, msg, now: int) -> None:
        if not self._for_our_component(msg):
            return
        self._param_queue = deque(q for q in self._param_queue if q[0] is not ls)
        self._param_queue.extend((ls, i) for i in range(self.params.count))

    def _send_params(self, per_update: int = 20) -> None:
        # a list is paced over several ticks so telemetry keeps flowing
        for _ in range(min(per_update, len(self._param_queue))):
            ls, i = self._param_queue.popleft()
            ls.link.send(self._param_value(ls.mav, i).pack(ls.mav))

    def handle_param_request_read(self, ls: LinkState, msg, now: int) -> None:
        if not self._for_our_component(msg):
            return
        index = msg.param_index
        if index < 0:
            name = msg.param_id.rstrip("\x00") if isinstance(msg.param_id, str) else msg.param_id.decode()
            if name not in self.params.names():
                self._unknown_param(f"unknown param: {name}", M.MAV_SEVERITY_INFO)
                return
            index = self.params.index_of(name)
        if not 0 <= index < self.params.count:
            self._unknown_param(f"unknown param ID: {index}", M.MAV_SEVERITY_INFO)
            return
        ls.link.send(self._param_value(ls.mav, index).pack(ls.mav))

    def handle_param_set(self, ls: LinkState, msg, now: int) -> None:
        if not self._for_our_component(msg):
            return
        name = msg.param_id.rstrip("\x00") if isinstance(msg.param_id, str) else msg.param_id.decode()
        if name not in self.params.names():
            self._unknown_param(f"unknown param: {name}", M.MAV_SEVERITY_WARNING)
            return
        index = self.params.index_of(name)
        row = self.params.row(name)
        fmt = BYTEWISE_FORMAT.get(msg.param_type)
        if fmt is not None:      # bytewise: the integer sits in the low bytes of the float's four
            raw = struct.pack("<f", msg.param_value)
            value = struct.unpack(fmt, raw[:struct.calcsize(fmt)])[0]
        else:
            value = msg.param_value
        if row.type == "INT32" and msg.param_type == M.MAV_PARAM_TYPE_REAL32:
            value = msg.param_value            # a client that sends ints as floats (MAVProxy without bytewise)
            if math.isfinite(value) and value == int(value):
                value = int(value)
        ok, reason = self.params.set(name, value)
        if not ok:
            self.statustext(M.MAV_SEVERITY_WARNING, reason)     # the reason names the parameter
        for target in self.links:          # PX4 broadcasts the new value on every link
            target.link.send(self._param_value(target.mav, index).pack(target.mav))
