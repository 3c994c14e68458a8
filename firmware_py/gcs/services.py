"""MAVLink services on the GCS/API links (PX4 dialect): heartbeat, telemetry streams,
commands and parameters.

One ``handle_<message>`` method per message, as in PX4's mavlink_receiver. The
services know the vehicle only through a small ``VehicleView`` and the
commander; they never touch sockets (the HAL links do) or the clock directly.
"""
from __future__ import annotations

import math
import struct
from dataclasses import dataclass, field
from typing import Callable

from quadsitl_common.mavlink_udp import mavlink, new_codec, parse_datagram

from ..navigation.commander import CommandResult, NavState, Outcome
from . import px4_modes

M = mavlink
FORCE_MAGIC = 21196             # PX4/MAVLink: param2 of ARM_DISARM that forces it
SENSOR_BITS = (M.MAV_SYS_STATUS_SENSOR_3D_GYRO | M.MAV_SYS_STATUS_SENSOR_3D_ACCEL |
               M.MAV_SYS_STATUS_SENSOR_3D_MAG | M.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE |
               M.MAV_SYS_STATUS_SENSOR_GPS | M.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS |
               M.MAV_SYS_STATUS_AHRS | M.MAV_SYS_STATUS_SENSOR_BATTERY)
PREARM_BIT = getattr(M, "MAV_SYS_STATUS_PREARM_CHECK", 1 << 28)

# default streams per link [Hz] (PX4's "normal" mode rates, fewer where we have no data)
DEFAULT_STREAMS = {"HEARTBEAT": 1.0, "SYS_STATUS": 1.0, "ATTITUDE": 20.0, "LOCAL_POSITION_NED": 10.0,
                   "GLOBAL_POSITION_INT": 10.0, "SERVO_OUTPUT_RAW": 5.0}


@dataclass
class LinkState:
    link: object
    mav: mavlink.MAVLink
    next_due_us: dict[str, int] = field(default_factory=dict)
    intervals_us: dict[str, int] = field(default_factory=dict)
    last_gcs_heartbeat_us: int | None = None


class GcsServices:
    def __init__(self, links, *, system_id: int, params, commander, view, clock,
                 component_id: int = M.MAV_COMP_ID_AUTOPILOT1, missions=None):
        self.sysid, self.compid = system_id, component_id
        self.params = params
        self.commander = commander
        self.view = view                        # VehicleView: estimate, pwm, batteries, load, health
        self.clock = clock
        self.links = [LinkState(l, new_codec(system_id, component_id)) for l in links]
        for ls in self.links:
            ls.intervals_us = {k: round(1e6 / v) for k, v in DEFAULT_STREAMS.items()}
        self.bad: dict[str, int] = {}
        self._statustext: list[tuple[int, str]] = []
        self._param_queue: list[tuple[LinkState, int]] = []
        self._handlers: dict[str, Callable] = {
            name[len("handle_"):].upper(): getattr(self, name) for name in dir(self)
            if name.startswith("handle_")}
        self._commands: dict[int, Callable] = {
            M.MAV_CMD_COMPONENT_ARM_DISARM: self._cmd_arm_disarm,
            M.MAV_CMD_NAV_TAKEOFF: self._cmd_takeoff,
            M.MAV_CMD_NAV_LAND: lambda p, frame=None: self.commander.land(),
        }
        # --- mission protocol (gcs/missions.py): MISSION_* handlers ---
        self.missions = missions                # MissionService or None
        if missions is not None:
            self._handlers.update(missions.handlers())
        # --- end mission protocol ---

    # ------------------------------------------------------------------ outgoing
    def statustext(self, severity: int, text: str) -> None:
        """Queue a STATUSTEXT for every link (sent on the next update)."""
        self._statustext.append((severity, text[:50]))

    def _send_all(self, build: Callable[[mavlink.MAVLink], object]) -> None:
        for ls in self.links:
            ls.link.send(build(ls.mav).pack(ls.mav))

    def _count_bad(self, kind: str) -> None:
        n = self.bad.get(kind, 0) + 1
        self.bad[kind] = n
        if n == 1:
            self.statustext(M.MAV_SEVERITY_WARNING, f"ignored {kind}"[:50])

    # ------------------------------------------------------------------ every tick
    def update(self) -> None:
        now = self.clock.now_us()
        for ls in self.links:
            for data in ls.link.receive():
                msgs, nbad = parse_datagram(ls.mav, data)
                if nbad:
                    self._count_bad("malformed MAVLink")
                for msg in msgs:
                    self._dispatch(ls, msg, now)
        while self._statustext:
            sev, text = self._statustext.pop(0)
            self._send_all(lambda mav: mav.statustext_encode(sev, text.encode()))
        self._send_params()
        if self.missions is not None:           # mission protocol: retries, MISSION_CURRENT 1 Hz
            self.missions.update(self.links, now)
        for ls in self.links:
            for name, interval in ls.intervals_us.items():
                due = ls.next_due_us.get(name, 0)
                if now >= due and interval > 0:
                    ls.next_due_us[name] = max(due + interval, now - interval)   # no burst after a pause
                    msg = self._build_stream(name, ls.mav, now)
                    if msg is not None:
                        ls.link.send(msg.pack(ls.mav))

    def _dispatch(self, ls: LinkState, msg, now: int) -> None:
        handler = self._handlers.get(msg.get_type())
        if handler is None:
            return                  # messages we have no service for are ignored, as PX4 does
        try:
            handler(ls, msg, now)
        except (ValueError, OverflowError, TypeError) as exc:   # e.g. NaN into int(): never crash
            self._count_bad(f"bad {msg.get_type()}: {exc}"[:40])

    def _for_us(self, msg) -> bool:
        ts = getattr(msg, "target_system", 0)
        if ts not in (0, self.sysid):
            self._count_bad("message for another system")
            return False
        return True

    # ------------------------------------------------------------------ streams
    def _build_stream(self, name: str, mav, now: int):
        v = self.view
        est = v.estimate
        boot_ms = now // 1000
        if name == "HEARTBEAT":
            return mav.heartbeat_encode(M.MAV_TYPE_QUADROTOR, M.MAV_AUTOPILOT_PX4, self.base_mode(),
                                        self.custom_mode(), self.system_status())
        if name == "SYS_STATUS":
            health = v.sensor_health_bits() & SENSOR_BITS
            if self.commander.prearm_failure() is None:
                health |= PREARM_BIT
            b = v.batteries()
            volt_mv = int(b[0].voltage_v * 1000) if b and math.isfinite(b[0].voltage_v) else 65535
            amps_ca = int(sum(x.current_a for x in b) * 100) if b else -1
            remaining = int(min(x.remaining for x in b) * 100) if b and all(x.remaining >= 0 for x in b) else -1
            return mav.sys_status_encode(SENSOR_BITS | PREARM_BIT, SENSOR_BITS | PREARM_BIT, health,
                                         min(int(v.load() * 1000), 1000), volt_mv, amps_ca, remaining,
                                         0, sum(self.bad.values()) % 65536, v.bad_input_count() % 65536,
                                         0, 0, 0)
        if est is None:
            return None
        if name == "ATTITUDE":
            r, p, y = est.euler_rad
            return mav.attitude_encode(boot_ms, r, p, y, *est.rates_frd_rad_s)
        if name == "LOCAL_POSITION_NED":
            return mav.local_position_ned_encode(boot_ms, *est.pos_ned_m, *est.vel_ned_m_s)
        if name == "GLOBAL_POSITION_INT":
            if est.origin is None:
                return None
            lat, lon, alt = v.geodetic()
            home_d = self.commander.home_ned[2] if self.commander.home_ned else 0.0
            vn, ve, vd = est.vel_ned_m_s
            hdg = int(math.degrees(est.euler_rad[2]) % 360 * 100)
            return mav.global_position_int_encode(boot_ms, int(round(lat * 1e7)), int(round(lon * 1e7)),
                                                  int(round(alt * 1000)),
                                                  int(round((home_d - est.pos_ned_m[2]) * 1000)),
                                                  int(vn * 100), int(ve * 100), int(vd * 100), hdg)
        if name == "SERVO_OUTPUT_RAW":
            pwm = [int(round(p)) for p in v.pwm_us()] + [0] * 4
            return mav.servo_output_raw_encode(now % 2**32, 0, *pwm[:8])
        return None

    def base_mode(self) -> int:
        mode = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | M.MAV_MODE_FLAG_STABILIZE_ENABLED | \
            M.MAV_MODE_FLAG_GUIDED_ENABLED | M.MAV_MODE_FLAG_AUTO_ENABLED
        if self.commander.armed:
            mode |= M.MAV_MODE_FLAG_SAFETY_ARMED
        return mode

    def custom_mode(self) -> int:
        nav = self.commander.nav
        sub = {NavState.TAKEOFF: "TAKEOFF", NavState.LAND: "LAND"}.get(nav, "LOITER")
        return px4_modes.custom_mode("AUTO", sub)

    def system_status(self) -> int:
        return M.MAV_STATE_ACTIVE if self.commander.armed else M.MAV_STATE_STANDBY

    # ------------------------------------------------------------------ handlers
    def handle_heartbeat(self, ls: LinkState, msg, now: int) -> None:
        if msg.type == M.MAV_TYPE_GCS:
            ls.last_gcs_heartbeat_us = now

    def handle_command_long(self, ls: LinkState, msg, now: int) -> None:
        if not self._for_us(msg):
            return
        params = (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7)
        self._run_command(ls, msg, msg.command, params)

    def handle_command_int(self, ls: LinkState, msg, now: int) -> None:
        if not self._for_us(msg):
            return
        params = (msg.param1, msg.param2, msg.param3, msg.param4, msg.x * 1e-7, msg.y * 1e-7, msg.z)
        self._run_command(ls, msg, msg.command, params)

    def _run_command(self, ls: LinkState, msg, command: int, params) -> None:
        fn = self._commands.get(command)
        if fn is None:
            result = CommandResult(Outcome.DENIED, "")
            code = M.MAV_RESULT_UNSUPPORTED
        else:
            result = fn(params)
            code = {Outcome.ACCEPTED: M.MAV_RESULT_ACCEPTED, Outcome.DENIED: M.MAV_RESULT_DENIED,
                    Outcome.TEMPORARILY_REJECTED: M.MAV_RESULT_TEMPORARILY_REJECTED,
                    Outcome.FAILED: M.MAV_RESULT_FAILED, Outcome.IN_PROGRESS: M.MAV_RESULT_IN_PROGRESS,
                    }[result.outcome]
        ls.link.send(ls.mav.command_ack_encode(command, code, 0, 0, msg.get_srcSystem(),
                                               msg.get_srcComponent()).pack(ls.mav))

    def _cmd_arm_disarm(self, p) -> CommandResult:
        force = abs(p[1] - FORCE_MAGIC) < 0.5
        if p[0] == 1.0:
            return self.commander.arm(force)
        if p[0] == 0.0:
            return self.commander.disarm(force)
        return CommandResult(Outcome.DENIED, "param1 must be 0 or 1")

    def _cmd_takeoff(self, p) -> CommandResult:
        # PX4: param7 is the take-off altitude AMSL; NaN means MIS_TAKEOFF_ALT above home
        alt_amsl = p[6]
        if math.isfinite(alt_amsl):
            home_alt = self.view.home_altitude_amsl()
            if home_alt is None:
                return CommandResult(Outcome.DENIED, "Takeoff denied: home not set")
            return self.commander.takeoff(alt_amsl - home_alt)
        return self.commander.takeoff(None)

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
        if not self._for_us(msg):
            return
        self._param_queue = [q for q in self._param_queue if q[0] is not ls]
        self._param_queue.extend((ls, i) for i in range(self.params.count))

    def _send_params(self, per_update: int = 20) -> None:
        # a list is paced over several ticks so telemetry keeps flowing
        for _ in range(min(per_update, len(self._param_queue))):
            ls, i = self._param_queue.pop(0)
            ls.link.send(self._param_value(ls.mav, i).pack(ls.mav))

    def handle_param_request_read(self, ls: LinkState, msg, now: int) -> None:
        if not self._for_us(msg):
            return
        index = msg.param_index
        if index < 0:
            name = msg.param_id.rstrip("\x00") if isinstance(msg.param_id, str) else msg.param_id.decode()
            if name not in self.params.names():
                self._count_bad("read of an unknown parameter")
                return
            index = self.params.index_of(name)
        if not 0 <= index < self.params.count:
            self._count_bad("read of a parameter index out of range")
            return
        ls.link.send(self._param_value(ls.mav, index).pack(ls.mav))

    def handle_param_set(self, ls: LinkState, msg, now: int) -> None:
        if not self._for_us(msg):
            return
        name = msg.param_id.rstrip("\x00") if isinstance(msg.param_id, str) else msg.param_id.decode()
        if name not in self.params.names():
            self._count_bad("set of an unknown parameter")
            return
        index = self.params.index_of(name)
        row = self.params.row(name)
        if msg.param_type in (M.MAV_PARAM_TYPE_INT32, M.MAV_PARAM_TYPE_UINT32, M.MAV_PARAM_TYPE_INT16,
                              M.MAV_PARAM_TYPE_UINT16, M.MAV_PARAM_TYPE_INT8, M.MAV_PARAM_TYPE_UINT8):
            value = struct.unpack("<i", struct.pack("<f", msg.param_value))[0]
        else:
            value = msg.param_value
        if row.type == "INT32" and msg.param_type == M.MAV_PARAM_TYPE_REAL32:
            value = msg.param_value            # a client that sends ints as floats (MAVProxy without bytewise)
            if math.isfinite(value) and value == int(value):
                value = int(value)
        ok, reason = self.params.set(name, value)
        if not ok:
            self.statustext(M.MAV_SEVERITY_WARNING, f"{name}: {reason}"[:50])
        for target in self.links:          # PX4 broadcasts the new value on every link
            target.link.send(self._param_value(target.mav, index).pack(target.mav))
