"""Manual control (a joystick over MAVLink MANUAL_CONTROL), as PX4's commander and flight tasks:

    sticks -> setpoints   POSCTL (FlightTaskManualPosition): pitch stick = forward speed, roll stick
                          = right speed (heading frame) up to min(MPC_VEL_MANUAL, MPC_XY_VEL_MAX),
                          throttle = climb rate (centre holds the altitude) up to MPC_Z_VEL_MAX_UP/DN,
                          yaw stick = yaw rate up to MC_YAWRATE_MAX; each axis through the deadzone
                          MPC_HOLD_DZ and PX4's expo (MPC_*_EXPO). Centred sticks hold the position.
                          ALTCTL (FlightTaskManualAltitude): roll/pitch stick = tilt up to
                          MPC_MAN_TILT_MAX (at most the attitude hold's 30 deg), throttle and yaw as
                          in POSCTL; only where the law can hold an attitude.
    stick arming          throttle low (< 10 %) and yaw right (> 90 %) held COM_RC_ARM_HYST, in a manual
                          mode, with the arm command's prearm checks; throttle low and yaw left on the
                          ground disarms (PX4 ManualControl::wantsArm / wantsDisarm).
    RC loss               no MANUAL_CONTROL for COM_RC_LOSS_T once one was seen: flying, NAV_RCL_ACT
                          (0 off, 1 hold, 2 return, 3 land; PX4 default return) unless COM_RCL_EXCEPT
                          exempts the mode (1 mission, 2 hold and take-off, 4 offboard), as PX4's
                          failsafe. Regained: said; the action in force goes on until a mode change
                          (PX4's clear condition OnModeChangeOrDisarm).

How the laws take it: the sticks move the target that the reference generator's tracker follows
(reference.py): it is put the tracker's stopping distance ahead along the stick velocity, so the
tracker runs at that velocity and its position is the integral of it; every controller tracks a
smooth position, velocity and acceleration. Centring the sticks leaves the last target, where the
tracker stops braking at MPC_ACC_HOR: the vehicle holds there (PX4's brake, then position lock).

The commander keeps the entry points (``manual_control``, a line in ``navigate`` and ``set_mode``);
this room owns the last sticks, the gesture timer and the loss state, and acts on the commander
(``c``) as flight_commands.py does. Every timer runs on the firmware clock (``StateEstimate.time_us``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from quadsitl_common.rotations import wrap_pi

from ..messages import StateEstimate
from .failsafe import RC_LOST, RCL_ACTIONS
from .modes import CommandResult, NavState, Outcome
from .reference import MAX_HOLD_TILT_RAD, YAW_ACC_RAD_S2
from .trajectory import PathLimits, direction_speed_limit

THROTTLE_LOW = 0.1          # PX4 isThrottleLow: throttle stick below 10 %
YAW_GESTURE = 0.9           # PX4: yaw stick beyond 90 % right (arm) or left (disarm)
LEAD_MARGIN_M = 0.02        # the stick target this far beyond the stopping distance (speed within a few %)
YAW_LEAD_MARGIN_RAD = 0.01
ALTCTL_YAW_LEAD_RAD = 0.3   # ALTCTL: the yaw setpoint stays this close to the heading
MANUAL_MODES = (NavState.POSCTL, NavState.ALTCTL, NavState.ORBIT)     # PX4 flag_control_manual_enabled
RCL_EXCEPT_BITS = {NavState.MISSION: 1, NavState.LOITER: 2, NavState.TAKEOFF: 2,      # COM_RCL_EXCEPT
                   NavState.OFFBOARD: 4}


@dataclass(frozen=True)
class Sticks:
    """One MANUAL_CONTROL as PX4's manual_control_setpoint reads it: ``pitch`` forward +, ``roll``
    right +, ``yaw`` right + (each -1..1), ``throttle`` 0..1 (0.5: hold the altitude), ``buttons``."""
    pitch: float
    roll: float
    throttle: float
    yaw: float
    buttons: int = 0


def deadzone(v: float, dz: float) -> float:
    """PX4 math::deadzone: 0 inside +-dz, then linear to +-1."""
    if abs(v) <= dz or dz >= 1.0:
        return 0.0
    return math.copysign((abs(v) - dz) / (1.0 - dz), v)


def expo_deadzone(v: float, expo: float, dz: float) -> float:
    """PX4 math::expo_deadzone: (1 - e) x + e x^3 of the deadzoned stick, within -1..1."""
    x = max(-1.0, min(1.0, deadzone(max(-1.0, min(1.0, v)), dz)))
    e = max(0.0, min(1.0, expo))
    return (1.0 - e) * x + e * x * x * x


def stick_setpoint(s: Sticks, yaw_rad: float, params):
    """The velocity (NED) [m/s] and yaw rate [rad/s] the sticks ask for in POSCTL (PX4
    FlightTaskManualPosition / ManualAltitude: horizontal sticks in the heading frame)."""
    p = params.get
    dz = p("MPC_HOLD_DZ")
    fwd = expo_deadzone(s.pitch, p("MPC_XY_MAN_EXPO"), dz)
    right = expo_deadzone(s.roll, p("MPC_XY_MAN_EXPO"), dz)
    norm = math.hypot(fwd, right)
    if norm > 1.0:                          # PX4 constrains the stick vector to the unit circle
        fwd, right = fwd / norm, right / norm
    vmax = min(p("MPC_VEL_MANUAL"), p("MPC_XY_VEL_MAX"))
    c, sn = math.cos(yaw_rad), math.sin(yaw_rad)
    vn, ve = (fwd * c - right * sn) * vmax, (fwd * sn + right * c) * vmax
    up = expo_deadzone(2.0 * s.throttle - 1.0, p("MPC_Z_MAN_EXPO"), dz)
    vd = -up * (p("MPC_Z_VEL_MAX_UP") if up > 0.0 else p("MPC_Z_VEL_MAX_DN"))
    rate = expo_deadzone(s.yaw, p("MPC_YAW_EXPO"), dz) * math.radians(p("MC_YAWRATE_MAX"))
    return (vn, ve, vd), rate


def tilt_setpoint(s: Sticks, params) -> tuple[float, float]:
    """(roll, pitch) [rad] the sticks ask for in ALTCTL: pitch stick forward = nose down."""
    p = params.get
    tilt = min(math.radians(p("MPC_MAN_TILT_MAX")), MAX_HOLD_TILT_RAD)
    dz = p("MPC_HOLD_DZ")
    roll = expo_deadzone(s.roll, p("MPC_XY_MAN_EXPO"), dz)
    pitch = expo_deadzone(s.pitch, p("MPC_XY_MAN_EXPO"), dz)
    norm = math.hypot(roll, pitch)
    if norm > 1.0:
        roll, pitch = roll / norm, pitch / norm
    return roll * tilt, -pitch * tilt


def stick_target(vel, pre_pos, lim: PathLimits, dt: float, floor_d: float | None):
    """Where the tracker must aim to run at ``vel`` (NED) [m/s]: its stopping distance at
    MPC_ACC_HOR ahead along ``vel``, at the speed it can fly there (``lim``), plus one navigator
    period and LEAD_MARGIN_M (the target moves at the navigator rate): it then flies at the stick's
    speed, and centred sticks leave a target it brakes to at once. ``floor_d``: never below this
    down coordinate (home)."""
    v = math.sqrt(sum(x * x for x in vel))
    u = tuple(x / v for x in vel)
    v = min(v, direction_speed_limit(u, lim))
    lead = v * v / (2.0 * max(lim.acc_m_s2, 1e-3)) + v * dt + LEAD_MARGIN_M
    n, e, d = (p + x * lead for p, x in zip(pre_pos, u))
    return (n, e, d if floor_d is None else min(d, floor_d))


class ManualControl:
    """The sticks of the commander: their last value and time, the gesture timer, the loss state."""

    def __init__(self) -> None:
        self.sticks: Sticks | None = None
        self.last_us: int | None = None          # firmware time of the last MANUAL_CONTROL
        self.lost = False                        # seen once, then silent for COM_RC_LOSS_T
        self._lost_at_us = 0
        self._gesture = 0                        # +1 arm, -1 disarm gesture held, 0 none
        self._gesture_since_us = 0
        self._gesture_done = False               # acted on: the sticks must leave the gesture first
        self._posctl_forced = False              # PX4: the first joystick input selects POSCTL once

    # ------------------------------------------------------------------ input (the GCS handler)
    def input(self, c, sticks: Sticks, now_us: int) -> None:
        """A valid MANUAL_CONTROL for this vehicle (firmware clock)."""
        if self.lost:
            self.lost = False
            if c.failsafes.reason == RC_LOST:
                c.failsafes.reason = None
            c.notify(6, f"Manual control regained after {(now_us - self._lost_at_us) * 1e-6:.1f}s")
        if self.sticks is None and not self._posctl_forced and not c.armed and c.ground_mode is NavState.LOITER:
            # PX4 commander: joystick input and no mode change yet -> position mode on the ground
            self._posctl_forced = True
            c.ground_mode = NavState.POSCTL
        self.sticks, self.last_us = sticks, now_us

    def fresh(self, now_us: int, params) -> bool:
        return self.last_us is not None and not self.lost and \
            now_us - self.last_us <= params.get("COM_RC_LOSS_T") * 1_000_000

    # ------------------------------------------------------------------ at the navigator rate
    def step(self, c, est: StateEstimate, dt: float) -> None:
        now = est.time_us
        self._check_loss(c, now)
        if not self.fresh(now, c.params):
            self._gesture = 0
            return
        self._gestures(c, now)
        if not c.flying or dt <= 0.0:
            return
        if c.nav is NavState.POSCTL:
            self._posctl(c, est, dt)
        elif c.nav is NavState.ALTCTL:
            self._altctl(c, est, dt)

    def _check_loss(self, c, now: int) -> None:
        if self.last_us is None or self.lost or \
                now - self.last_us <= c.params.get("COM_RC_LOSS_T") * 1_000_000:
            return
        self.lost, self._lost_at_us = True, now
        self.sticks = None
        if not c.flying:
            c.notify(4, "Manual control lost")
            return
        bit = RCL_EXCEPT_BITS.get(c.nav, 0)
        if bit and int(c.params.get("COM_RCL_EXCEPT")) & bit:
            c.notify(4, f"Manual control lost (ignored in {c.nav.name}: COM_RCL_EXCEPT)")
            return
        for failsafe in c.failsafes.decide(RC_LOST, RCL_ACTIONS.get(int(c.params.get("NAV_RCL_ACT")))):
            c._act(failsafe)
        if c.failsafes.reason != RC_LOST:
            c.notify(4, "Manual control lost (NAV_RCL_ACT 0: no action)")

    def _gestures(self, c, now: int) -> None:
        """PX4's stick arming: throttle low with yaw right (arm) or left (disarm, on the ground)
        held COM_RC_ARM_HYST; once acted on, the sticks must leave the corner before the next."""
        s = self.sticks
        low = s.throttle < THROTTLE_LOW
        gesture = 1 if low and s.yaw > YAW_GESTURE else -1 if low and s.yaw < -YAW_GESTURE else 0
        if gesture != self._gesture:
            self._gesture, self._gesture_since_us, self._gesture_done = gesture, now, False
        if gesture == 0 or self._gesture_done or \
                now - self._gesture_since_us < c.params.get("COM_RC_ARM_HYST") * 1000:
            return
        self._gesture_done = True
        if gesture > 0 and not c.armed:
            if c.mode not in MANUAL_MODES:
                c.notify(2, "Not arming! Switch to a manual mode first")
            else:
                c.arm()                      # the arm command's prearm checks, and its texts
        elif gesture < 0 and c.armed and (c.landed or c.nav is NavState.IDLE):
            c.disarm()

    def _posctl(self, c, est: StateEstimate, dt: float) -> None:
        vel, rate = stick_setpoint(self.sticks, est.euler_rad[2], c.params)
        ref = c.ref
        if vel != (0.0, 0.0, 0.0):
            ref.fly_to(stick_target(vel, ref.tracker.pre_pos, ref.limits(False).path, dt, self._floor(c)))
        if rate != 0.0:
            yt = ref.yaw
            lead = rate * rate / (2.0 * YAW_ACC_RAD_S2) + abs(rate) * dt + YAW_LEAD_MARGIN_RAD
            ref.face(wrap_pi(yt.pre + math.copysign(lead, rate)))

    @staticmethod
    def _floor(c) -> float | None:
        """A stick held down never drives below home."""
        return None if c.home_ned is None else c.home_ned[2]

    def _altctl(self, c, est: StateEstimate, dt: float) -> None:
        vel, rate = stick_setpoint(self.sticks, est.euler_rad[2], c.params)
        roll, pitch = tilt_setpoint(self.sticks, c.params)
        ref = c.ref
        if vel[2] != 0.0:
            pre = ref.tracker.pre_pos
            _, _, d = stick_target((0.0, 0.0, vel[2]), pre, ref.limits(False).path, dt, self._floor(c))
            ref.fly_to((ref.target_ned[0], ref.target_ned[1], d))
        yaw = est.euler_rad[2]
        ahead = max(-ALTCTL_YAW_LEAD_RAD, min(ALTCTL_YAW_LEAD_RAD, wrap_pi(ref.attitude_sp[2] + rate * dt - yaw)))
        ref.attitude_sp = (roll, pitch, wrap_pi(yaw + ahead))

    # ------------------------------------------------------------------ DO_SET_MODE ALTCTL
    def enter_altctl(self, c, now_us: int) -> CommandResult:
        """ALTCTL by stick: refused with the reason where the law cannot hold an attitude or no
        joystick is sending (PX4: the mode requires manual control); entered level, heading kept."""
        why = None if c.attitude_capable() else \
            "the controller cannot hold an attitude"
        if why is None and not self.fresh(now_us, c.params):
            why = "no manual control input (MANUAL_CONTROL)"
        if why:
            c.notify(4, f"ALTCTL denied: {why}")
            return CommandResult(Outcome.DENIED, f"ALTCTL denied: {why}")
        if not c.flying:
            c.ground_mode = NavState.ALTCTL
            return CommandResult(Outcome.ACCEPTED, "on ground")
        yaw = c.est.euler_rad[2] if c.est is not None else c.ref.yaw_sp
        return c.attitude_hold(0.0, 0.0, yaw)
