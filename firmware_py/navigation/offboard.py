"""OFFBOARD (PX4 main mode 6): the setpoints a companion computer streams, PX4's entry and exit
rules, and the Reference flown from the last setpoint.

The GCS room (gcs/offboard.py) decodes SET_POSITION_TARGET_* / SET_ATTITUDE_TARGET, turns every
frame into local NED (None on an axis it does not set) and hands a ``Setpoint`` to ``receive``.

Rules (PX4 commander, OffboardChecks and the offboard-loss failsafe):
- entry (DO_SET_MODE main 6): armed, and a valid setpoint received within COM_OF_LOSS_T (PX4's
  ``offboard_control_signal_lost``; in practice a stream of > 2 Hz with the default 1 s). From the
  ground (armed, as MAVSDK's examples start) the reference lifts off where the vehicle stands.
- exit: no setpoint for COM_OF_LOSS_T -> COM_OBL_RC_ACT (0 position: hold in POSCTL, 1 altitude:
  a level attitude hold where the law can hold one, else POSCTL, 2 manual: POSCTL (no sticks
  here), 3 return, 4 land, 5 hold), said in a STATUSTEXT. Any other mode command leaves it too.

How the laws take a setpoint: every law (state feedback, ISMC, the seed's linear cascade) tracks
one Reference (pos, vel, acc, yaw, yaw rate), so a setpoint becomes a consistent reference:
- position on all three axes: the target of the straight-line reference (trajectory.py) within
  MPC_XY_VEL_MAX, MPC_Z_VEL_MAX_*, MPC_ACC_HOR, as PX4 smooths an offboard position; a velocity or
  acceleration sent with it is echoed but not added (the path's own velocity is fed forward);
- otherwise per axis: a velocity setpoint is what the reference velocity slews to (at most
  MPC_ACC_HOR, clipped to the speed limits) and the reference position is integrated from it,
  starting where the reference stood (at the vehicle when it entered), so pos and vel agree;
  a position on that axis (altitude with horizontal velocity) is approached on a braking curve;
  an acceleration alone changes the reference velocity by it (speed limits kept); an axis with
  nothing holds. The same critically damped filter as the path smooths it, so the acceleration
  (and the attitude it asks for) has no step, and leaving OFFBOARD brakes from where it is;
- yaw: a heading turns within MC_YAWRATE_MAX; a yaw rate alone moves the heading target at that
  rate (clipped); neither keeps the heading;
- an attitude (SET_ATTITUDE_TARGET quaternion) is held as ALTCTL holds one. Its thrust field
  (normalised 0..1, as PX4's mavlink_receiver reads it) is the collective, thrust_n = thrust /
  MPC_THR_HOVER * VEH_MASS g (PX4 SITL hovers near MPC_THR_HOVER), flown open loop; the thrust
  ignored (bit 64 or NaN): the altitude is held by the collective as in ALTCTL;
- body rates (attitude ignored, rate bits not all ignored): the inner loop tracks the FRD rates
  (no attitude error) with that thrust, as PX4's rate controller; the reference attitude follows
  the vehicle's, so leaving OFFBOARD levels from where it is.
With an open-loop thrust the vertical reference follows the vehicle too (an exit brakes there).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Callable

from quadsitl_common.rotations import wrap_pi

from ..messages import Reference, StateEstimate
from ..model import GRAVITY_M_S2
from .modes import CommandResult, NavState, Outcome
from .reference import YAW_ACC_RAD_S2, ReferenceGenerator

Vec = tuple  # (n, e, d) with None on an axis the setpoint does not set
NONE3: Vec = (None, None, None)
OBL_ACTIONS = {0: "position", 1: "altitude", 2: "manual", 3: "return", 4: "land", 5: "hold"}


@dataclass(frozen=True)
class Setpoint:
    """One offboard setpoint in local NED [m, m/s, m/s^2, rad], as the GCS room decoded it."""
    time_us: int
    pos_ned_m: Vec = NONE3
    vel_ned_m_s: Vec = NONE3
    acc_ned_m_s2: Vec = NONE3
    yaw_rad: float | None = None
    yaw_rate_rad_s: float | None = None
    type_mask: int = 0                  # as received (POSITION_TARGET_* echo it)
    frame: int = 1                      # MAV_FRAME as received
    global_target: tuple | None = None  # (lat_int, lon_int, alt_m, frame) of a global setpoint
    attitude_rad: tuple | None = None   # (roll, pitch, yaw) of SET_ATTITUDE_TARGET
    thrust: float | None = None         # its normalised thrust 0..1; None: hold the altitude
    rates_frd_rad_s: tuple | None = None    # its body rates (attitude ignored)

    @property
    def full_position(self) -> bool:
        return None not in self.pos_ned_m


class Offboard:
    """The last setpoint and the OFFBOARD reference. ``attitude_capable()``: the law can hold an attitude."""

    def __init__(self, attitude_capable: Callable[[], bool] = lambda: False):
        self.attitude_capable = attitude_capable
        self.last: Setpoint | None = None
        self._lim = None                # ReferenceGenerator.Limits, refreshed at the navigator rate
        self._n_per_thrust = 0.0        # VEH_MASS g / MPC_THR_HOVER [N], refreshed with _lim

    def receive(self, sp: Setpoint) -> None:
        self.last = sp

    def streaming(self, now_us: int | None, loss_t_s: float) -> bool:
        """A setpoint within COM_OF_LOSS_T (PX4: offboard signal present)."""
        last = self.last
        return last is not None and now_us is not None and now_us - last.time_us <= loss_t_s * 1e6

    # ------------------------------------------------------------------ the mode (commander entry points)
    def enter(self, c) -> CommandResult:
        """DO_SET_MODE OFFBOARD on the commander ``c``: PX4's entry rule, then the reference from here."""
        loss_t = c.params.get("COM_OF_LOSS_T")
        why = None
        if not c.armed:
            why = "Offboard denied: disarmed, arm first"
        elif not self.streaming(c._last_us, loss_t):
            why = f"Offboard denied: no setpoints within COM_OF_LOSS_T {loss_t:g} s"
        elif self.last.attitude_rad is not None and not self.attitude_capable():
            why = "Offboard denied: attitude setpoint, the controller cannot hold an attitude"
        if why:
            c.notify(4, why)
            return CommandResult(Outcome.DENIED, why)
        if c.nav is not NavState.OFFBOARD:
            if c.nav is NavState.IDLE:
                c._lift_off()
            c._leave_mission()
            c._land.stop()
            self._refresh(c)
            c.nav = NavState.OFFBOARD
        return CommandResult(Outcome.ACCEPTED)

    def watch(self, c) -> None:
        """At the navigator rate in OFFBOARD: the limits, and the setpoint-loss failsafe (COM_OBL_RC_ACT)."""
        self._refresh(c)
        loss_t = c.params.get("COM_OF_LOSS_T")
        if self.streaming(c._last_us, loss_t):
            return
        act = int(c.params.get("COM_OBL_RC_ACT"))
        c.notify(4, f"Offboard lost ({loss_t:g} s without setpoints): {OBL_ACTIONS.get(act, 'hold')}")
        if act == 3:
            c.rtl()
        elif act == 4:
            c.land()
        elif act == 1 and self.attitude_capable():
            c.attitude_hold(0.0, 0.0, c.ref.yaw.yaw)
        else:
            c.hold(NavState.LOITER if act == 5 else NavState.POSCTL)

    def _refresh(self, c) -> None:
        self._lim = c.ref.limits(landing_slow=False)
        p = c.params.get
        self._n_per_thrust = p("VEH_MASS") * GRAVITY_M_S2 / p("MPC_THR_HOVER")

    # ------------------------------------------------------------------ every tick
    def step(self, ref: ReferenceGenerator, est: StateEstimate, dt: float) -> Reference:
        """This tick's Reference from the last setpoint (see the module docstring)."""
        sp, lim = self.last, self._lim or ref.limits(landing_slow=False)
        if sp.attitude_rad is not None:
            rates = sp.rates_frd_rad_s
            ref.attitude_sp = est.euler_rad if rates is not None else sp.attitude_rad
            out = ref.step(est, dt, hold_attitude=True)
            if sp.thrust is None:
                return out if rates is None else replace(out, rates_frd_rad_s=rates)
            _follow_vertical(ref, est)
            return replace(out, pos_ned_m=(out.pos_ned_m[0], out.pos_ned_m[1], est.pos_ned_m[2]),
                           vel_ned_m_s=(out.vel_ned_m_s[0], out.vel_ned_m_s[1], est.vel_ned_m_s[2]),
                           thrust_n=sp.thrust * self._n_per_thrust, rates_frd_rad_s=rates)
        if sp.yaw_rad is not None:
            ref.face(wrap_pi(sp.yaw_rad))
        elif sp.yaw_rate_rad_s is not None:
            rate = max(-lim.yaw_rate_rad_s, min(lim.yaw_rate_rad_s, sp.yaw_rate_rad_s))
            ref.face(wrap_pi(ref.yaw_sp + rate * dt))
        if sp.full_position:
            ref.fly_to(sp.pos_ned_m)
            return ref.step(est, dt, hold_attitude=False)
        tr = ref.tracker
        _per_axis_step(tr, sp, lim.path, dt)
        ref.target_ned = tuple(tr.pre_pos)
        ref.yaw.step(ref.yaw_sp, lim.yaw_rate_rad_s, YAW_ACC_RAD_S2, dt)
        return Reference(tr.pos, tr.vel, tr.acc, ref.yaw.yaw, ref.yaw.rate)


def _follow_vertical(ref: ReferenceGenerator, est: StateEstimate) -> None:
    """An open-loop thrust holds no altitude: the vertical reference is where the vehicle is."""
    tr = ref.tracker
    tr.pre_pos[2] = tr._pos[2] = est.pos_ned_m[2]
    tr.pre_vel[2] = tr._vel[2] = est.vel_ned_m_s[2]
    tr._acc[2] = 0.0
    n, e, _ = ref.target_ned
    ref.target_ned = (n, e, est.pos_ned_m[2])


def _per_axis_step(tr, sp: Setpoint, path, dt: float) -> None:
    """Velocity / acceleration / mixed setpoints on the straight-line tracker's two stages (its
    pre-reference and its smoothing filter, trajectory.py), so any later mode takes over from them."""
    if dt <= 0.0:
        return
    a = path.acc_m_s2
    pre_p, pre_v = tr.pre_pos, tr.pre_vel
    cmd = [0.0, 0.0, 0.0]
    for i in range(3):
        p, v, acc = sp.pos_ned_m[i], sp.vel_ned_m_s[i], sp.acc_ned_m_s2[i]
        if p is not None:           # braking curve onto the position (as the path's pre-reference)
            e = p - pre_p[i]
            cmd[i] = math.copysign(min(math.sqrt(2.0 * a * abs(e)), abs(e) / dt), e)
        elif v is not None:
            cmd[i] = v
        elif acc is not None:
            cmd[i] = pre_v[i] + max(-a, min(a, acc)) * dt
    h = math.hypot(cmd[0], cmd[1])
    if h > path.xy_vel_m_s:
        cmd[0], cmd[1] = cmd[0] * path.xy_vel_m_s / h, cmd[1] * path.xy_vel_m_s / h
    cmd[2] = max(-path.up_vel_m_s, min(path.down_vel_m_s, cmd[2]))
    dv = [cmd[i] - pre_v[i] for i in range(3)]
    n = math.sqrt(dv[0] * dv[0] + dv[1] * dv[1] + dv[2] * dv[2])
    if n > a * dt:                  # |dv/dt| <= MPC_ACC_HOR
        dv = [x * a * dt / n for x in dv]
    for i in range(3):
        v1 = pre_v[i] + dv[i]
        pre_p[i] += 0.5 * (pre_v[i] + v1) * dt
        pre_v[i] = v1
    # the path's critically damped filter (trajectory.PathTracker.step, second stage)
    w = tr.w
    pos, vel, acc_out = tr._pos, tr._vel, tr._acc
    for i in range(3):
        acc = w * w * (pre_p[i] - pos[i]) - 2.0 * w * vel[i]
        vel[i] += acc * dt
        pos[i] += vel[i] * dt
        acc_out[i] = acc
