"""SET_POSITION_TARGET_LOCAL_NED, SET_POSITION_TARGET_GLOBAL_INT and SET_ATTITUDE_TARGET, read as
PX4's mavlink_receiver reads them, turned into local NED and handed to navigation/offboard.py.

type_mask: a set bit ignores the field (POSITION_TARGET_TYPEMASK_*); bits above YAW_RATE (4096 and
up) are unknown and refused; FORCE_SET with an acceleration is refused ("force not supported", PX4).
Frames (PX4 takes LOCAL_NED and BODY_NED; the offset frames are taken here too, as MAVLink defines them):
- LOCAL_NED: as sent. LOCAL_OFFSET_NED: a position is an offset from the vehicle; the same offset
  streamed again keeps the same target (a 20 Hz stream does not walk away), a new one is taken from
  where the vehicle is then; velocity and acceleration as LOCAL_NED.
- BODY_NED: velocity and acceleration rotated by the vehicle's heading (vertical stays down, as
  PX4 does since 1.14); a position is refused (PX4 ignores it). BODY_OFFSET_NED: a position offset
  in heading axes (kept like LOCAL_OFFSET_NED), velocity and acceleration as BODY_NED.
- GLOBAL_INT (altitude AMSL), GLOBAL_RELATIVE_ALT_INT (above home); GLOBAL_TERRAIN_ALT_INT is
  refused (no terrain estimate; PX4 ignores it too without one). A global position is all or nothing.
- SET_ATTITUDE_TARGET (PX4 handle_message_set_attitude_target): a quaternion (tilt within 30 deg)
  held as ALTCTL holds one, or with ATTITUDE_IGNORE and a rate bit clear the body rates (an
  ignored rate axis is 0); the thrust field (0..1) is the collective, NaN or THROTTLE_IGNORE:
  the altitude is held instead; a thrust outside 0..1 or a non-finite rate is refused.
A refused message changes nothing; why is said in a STATUSTEXT at most once a second per message.
"""
from __future__ import annotations

import math

from quadsitl_common.geodesy import geodetic_to_ned
from quadsitl_common.mavlink_udp import mavlink
from quadsitl_common.rotations import euler_from_quat

from ..navigation.flight_commands import MAX_GOTO_M
from ..navigation.offboard import NONE3, Setpoint
from ..navigation.reference import attitude_refusal
from .router import LinkState, Router

M = mavlink
POS_BITS = (M.POSITION_TARGET_TYPEMASK_X_IGNORE, M.POSITION_TARGET_TYPEMASK_Y_IGNORE,
            M.POSITION_TARGET_TYPEMASK_Z_IGNORE)
VEL_BITS = (M.POSITION_TARGET_TYPEMASK_VX_IGNORE, M.POSITION_TARGET_TYPEMASK_VY_IGNORE,
            M.POSITION_TARGET_TYPEMASK_VZ_IGNORE)
ACC_BITS = (M.POSITION_TARGET_TYPEMASK_AX_IGNORE, M.POSITION_TARGET_TYPEMASK_AY_IGNORE,
            M.POSITION_TARGET_TYPEMASK_AZ_IGNORE)
FORCE, YAW, YAW_RATE = (M.POSITION_TARGET_TYPEMASK_FORCE_SET, M.POSITION_TARGET_TYPEMASK_YAW_IGNORE,
                        M.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE)
KNOWN_BITS = sum(POS_BITS + VEL_BITS + ACC_BITS) | FORCE | YAW | YAW_RATE
LOCAL, LOCAL_OFFSET, BODY, BODY_OFFSET = (M.MAV_FRAME_LOCAL_NED, M.MAV_FRAME_LOCAL_OFFSET_NED,
                                          M.MAV_FRAME_BODY_NED, M.MAV_FRAME_BODY_OFFSET_NED)
ATT_RATE_BITS = (M.ATTITUDE_TARGET_TYPEMASK_BODY_ROLL_RATE_IGNORE | M.ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE
                 | M.ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE)
ATT_IGNORE = M.ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE
ATT_KNOWN = ATT_RATE_BITS | ATT_IGNORE | M.ATTITUDE_TARGET_TYPEMASK_THROTTLE_IGNORE | 32   # 32: THRUST_BODY_SET
SAY_EVERY_US = 1_000_000
MAX_RATE_RAD_S = 2.0 * math.pi   # a body rate beyond one turn a second is a unit error (deg/s sent)
MAX_SPEED_M_S = 100.0       # a velocity or acceleration beyond this is a unit error, not a flight


class Refused(Exception):
    """Why a setpoint is ignored (said in a STATUSTEXT)."""


class OffboardInput:
    """The three setpoint messages: checked, converted, handed to ``commander.offboard``."""

    def __init__(self, router: Router, commander, view):
        self.router, self.commander, self.view = router, commander, view
        self._said_us: dict[str, int] = {}
        self._offset: tuple | None = None       # (frame, offset sent, target NED) of an offset frame

    def handlers(self) -> dict:
        return {"SET_POSITION_TARGET_LOCAL_NED": self.handle_local_ned,
                "SET_POSITION_TARGET_GLOBAL_INT": self.handle_global_int,
                "SET_ATTITUDE_TARGET": self.handle_attitude_target}

    # ------------------------------------------------------------------ handlers
    def handle_local_ned(self, ls: LinkState, msg, now: int) -> None:
        self._run("SET_POSITION_TARGET_LOCAL_NED", msg, now, self._local)

    def handle_global_int(self, ls: LinkState, msg, now: int) -> None:
        self._run("SET_POSITION_TARGET_GLOBAL_INT", msg, now, self._global)

    def handle_attitude_target(self, ls: LinkState, msg, now: int) -> None:
        self._run("SET_ATTITUDE_TARGET", msg, now, self._attitude)

    def _run(self, name: str, msg, now: int, convert) -> None:
        if not self.router.for_our_component(msg):
            return
        try:
            est = self.view.estimate
            if est is None:
                raise Refused("no position estimate")
            sp = convert(msg, est, now)
        except Refused as why:
            self.router.count(f"{name} refused")
            last = self._said_us.get(name)
            if last is None or now - last >= SAY_EVERY_US:
                self._said_us[name] = now
                self.router.statustext(M.MAV_SEVERITY_WARNING, f"setpoint ignored: {why}")
            return
        self.commander.offboard.receive(sp)

    # ------------------------------------------------------------------ conversions
    def _local(self, msg, est, now: int) -> Setpoint:
        mask, frame = msg.type_mask, msg.coordinate_frame
        pos, vel, acc, yaw, rate = _fields(msg, mask)
        if frame not in (LOCAL, LOCAL_OFFSET, BODY, BODY_OFFSET):
            raise Refused(f"frame {frame} unsupported")
        psi = est.euler_rad[2]
        if frame in (BODY, BODY_OFFSET):
            vel, acc = _by_heading(vel, psi), _by_heading(acc, psi)
        if frame == BODY and pos != NONE3:
            raise Refused("position in BODY_NED")
        if frame in (LOCAL_OFFSET, BODY_OFFSET) and pos != NONE3:
            pos = self._offset_target(frame, pos, est, psi)
        else:
            self._offset = None
        self._check_position(pos, est)
        return Setpoint(now, pos, vel, acc, yaw, rate, mask, frame)

    def _offset_target(self, frame: int, offset, est, psi: float):
        """An offset from the vehicle, fixed when the offset is first sent (repeats keep it)."""
        if self._offset is not None and self._offset[:2] == (frame, offset):
            return self._offset[2]
        d = offset if frame == LOCAL_OFFSET else _by_heading(offset, psi)
        target = tuple(None if x is None else x + p for x, p in zip(d, est.pos_ned_m))
        self._offset = (frame, offset, target)
        return target

    def _global(self, msg, est, now: int) -> Setpoint:
        mask, frame = msg.type_mask, msg.coordinate_frame
        used = [not mask & b for b in POS_BITS]
        _, vel, acc, yaw, rate = _fields(msg, mask, pos_names=(), position_used=any(used))
        pos, target = NONE3, None
        if any(used):
            if not all(used):
                raise Refused("a global position needs lat, lon and alt")
            lat, lon, alt = msg.lat_int * 1e-7, msg.lon_int * 1e-7, msg.alt
            if not math.isfinite(alt) or abs(lat) > 90.0 or abs(lon) > 180.0:
                raise Refused(f"{lat:g}, {lon:g}, {alt} not a position")
            if frame == M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT:
                home = self.view.home_altitude_amsl()
                if home is None:
                    raise Refused("home not set")
                alt_amsl = alt + home
            elif frame == M.MAV_FRAME_GLOBAL_INT:
                alt_amsl = alt
            elif frame == M.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT:
                raise Refused("frame 11: no terrain estimate")
            else:
                raise Refused(f"frame {frame} unsupported")
            if est.origin is None:
                raise Refused("no global position")
            pos = geodetic_to_ned(lat, lon, alt_amsl, est.origin)
            target = (msg.lat_int, msg.lon_int, alt, frame)
        elif frame not in (M.MAV_FRAME_GLOBAL_INT, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                           M.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT):
            raise Refused(f"frame {frame} unsupported")
        self._check_position(pos, est)
        return Setpoint(now, pos, vel, acc, yaw, rate, mask, frame, global_target=target)

    def _attitude(self, msg, est, now: int) -> Setpoint:
        mask = msg.type_mask
        if mask & ~ATT_KNOWN & 0xFF:
            raise Refused(f"type_mask bits {mask & ~ATT_KNOWN:#x} unknown")
        thrust = None if mask & M.ATTITUDE_TARGET_TYPEMASK_THROTTLE_IGNORE else float(msg.thrust)
        if thrust is not None and math.isnan(thrust):
            thrust = None                       # NaN: no thrust asked, the altitude is held
        if thrust is not None and not 0.0 <= thrust <= 1.0:
            raise Refused(f"thrust {thrust:g} outside 0..1")
        if not self.commander.offboard.attitude_capable():
            raise Refused("controller cannot hold attitude")
        if mask & ATT_IGNORE:
            if (mask & ATT_RATE_BITS) == ATT_RATE_BITS:
                raise Refused("attitude and body rates ignored")
            rates = tuple(0.0 if mask & bit else float(getattr(msg, name)) for bit, name in zip(
                (M.ATTITUDE_TARGET_TYPEMASK_BODY_ROLL_RATE_IGNORE, M.ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE,
                 M.ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE), ("body_roll_rate", "body_pitch_rate", "body_yaw_rate")))
            if not all(math.isfinite(x) and abs(x) <= MAX_RATE_RAD_S for x in rates):
                raise Refused(f"body rate beyond {MAX_RATE_RAD_S:.3g} rad/s")
            return Setpoint(now, type_mask=mask, frame=M.MAV_FRAME_BODY_FRD, attitude_rad=est.euler_rad,
                            thrust=thrust, rates_frd_rad_s=rates)
        q = tuple(msg.q)
        norm = math.sqrt(sum(x * x for x in q)) if all(math.isfinite(x) for x in q) else math.nan
        if not 0.9 <= norm <= 1.1:
            raise Refused(f"quaternion norm {norm:.3g}")
        roll, pitch, yaw = euler_from_quat(*(x / norm for x in q))
        why = attitude_refusal(roll, pitch, yaw)
        if why:
            raise Refused(why)
        return Setpoint(now, type_mask=mask, frame=M.MAV_FRAME_BODY_FRD, attitude_rad=(roll, pitch, yaw),
                        thrust=thrust)

    def _check_position(self, pos, est) -> None:
        n, e, d = est.pos_ned_m
        pn, pe, _ = pos
        if pn is not None and pe is not None and math.hypot(pn - n, pe - e) > MAX_GOTO_M:
            raise Refused(f"position more than {MAX_GOTO_M / 1000:g} km away")
        home = self.commander.home_ned
        if pos[2] is not None and home is not None and home[2] - pos[2] > 1000.0:
            raise Refused("altitude > 1000 m above home")


def _fields(msg, mask: int, pos_names=("x", "y", "z"), position_used: bool = False):
    """(pos, vel, acc, yaw, yaw rate) of a SET_POSITION_TARGET_*: None where the mask ignores a
    field; a used field that is not finite, an unknown bit, or FORCE_SET refused."""
    if mask & ~KNOWN_BITS & 0xFFFF:
        raise Refused(f"type_mask bits {mask & ~KNOWN_BITS & 0xFFFF:#x} unknown")

    def take(names, bits, limit):
        out = []
        for name, bit in zip(names, bits):
            if mask & bit:
                out.append(None)
                continue
            v = float(getattr(msg, name))
            if not math.isfinite(v) or abs(v) > limit:
                raise Refused(f"{name} = {v}")
            out.append(v)
        return tuple(out) if out else NONE3

    pos = take(pos_names, POS_BITS, math.inf)
    vel = take(("vx", "vy", "vz"), VEL_BITS, MAX_SPEED_M_S)
    acc = take(("afx", "afy", "afz"), ACC_BITS, MAX_SPEED_M_S)
    if acc != NONE3 and mask & FORCE:
        raise Refused("force not supported")
    yaw = None if mask & YAW else float(msg.yaw)
    rate = None if mask & YAW_RATE else float(msg.yaw_rate)
    for name, v in (("yaw", yaw), ("yaw_rate", rate)):
        if v is not None and not math.isfinite(v):
            raise Refused(f"{name} = {v}")
    if pos == vel == acc == NONE3 and yaw is None and rate is None and not position_used:
        raise Refused("invalid: every field ignored")
    return pos, vel, acc, yaw, rate


def _by_heading(v, psi: float):
    """A body-axes (heading) vector in NED: rotated by the heading only, down stays down."""
    if v == NONE3:
        return v
    x, y, z = (0.0 if c is None else c for c in v)
    c, s = math.cos(psi), math.sin(psi)
    return (c * x - s * y, s * x + c * y, None if v[2] is None else z)
