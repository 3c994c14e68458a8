"""Follow a moving target: PX4's AUTO.FOLLOW_TARGET (FlightTaskAutoFollowTarget, PX4 1.13+).

The target is what a GCS sends in FOLLOW_TARGET (a phone's GPS: lat, lon, alt AMSL, velocity
NED; gcs/follow_target.py decodes it). The vehicle flies FLW_TGT_DST from the target at the
angle FLW_TGT_FA from the target's course (0 in front, clockwise, 180 behind: PX4's default),
FLW_TGT_HT above home (FLW_TGT_ALT_M 0, PX4's default "2D tracking") or above the target
(FLW_TGT_ALT_M 2, "3D tracking"; 1, PX4's terrain mode, flies as 0: there is no range finder),
and faces the target. PX4 1.12 named these NAV_FT_DST, NAV_MIN_FT_HT and NAV_FT_FS.

As PX4's target estimator does, the target is predicted forward from its last fix with its
velocity (given, or from the last two fixes when the message carries none), and a fix corrects
the prediction by 1 - FLW_TGT_RS of the difference; the course only changes while the target
moves faster than 0.1 m/s, so a target standing still is watched from where the vehicle already
is. The vehicle's bearing from the target turns toward course + FLW_TGT_FA at most at
FLW_TGT_MAX_VEL along the circle (PX4): a target turning back swings the vehicle round it. The straight-line reference would trail a moving point, so the
point flown to is led by the reference's own lag (pre-reference v^2 / 2a, smoothing filter
2 v / w) and the vehicle holds its place beside the target rather than behind where it was.

No fix for TARGET_STALE_S (PX4's GNSS_MESSAGE_STALE_TIMEOUT_MS, 3 s): hold where the reference
can stop, still in FOLLOW_TARGET, said once; fixes again: follow again, said. A fix farther than
FOLLOW_MAX_DIST_M from the vehicle is ignored with a reason (a wrong fix, not a target).
Like the other rooms it writes the target it flies (``ref.fly_to``) and never changes a mode.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from quadsitl_common.geodesy import geodetic_to_ned
from quadsitl_common.rotations import wrap_pi

from ..messages import StateEstimate
from .modes import CommandResult, NavState, Outcome
from .trajectory import SMOOTH_W_RAD_S, finite

TARGET_STALE_S = 3.0                 # PX4 TargetEstimator GNSS_MESSAGE_STALE_TIMEOUT_MS
MIN_SPEED_FOR_COURSE_M_S = 0.1       # PX4 MINIMUM_SPEED_FOR_HEADING_CHANGE
MIN_YAW_DISTANCE_M = 1.0             # PX4 MINIMUM_DISTANCE_TO_TARGET_FOR_YAW_CONTROL
FOLLOW_MAX_DIST_M = 1000.0           # ours: a fix this far from the vehicle is a wrong fix
ALT_MODE_TRACK_TARGET = 2            # FLW_TGT_ALT_M: 3D tracking


@dataclass(frozen=True)
class TargetFix:
    """One FOLLOW_TARGET: position (alt NaN: unknown) and velocity NED (None: not given)."""
    lat_deg: float
    lon_deg: float
    alt_amsl_m: float
    vel_ned_m_s: tuple[float, float, float] | None


def reference_lead_s(speed_m_s: float, acc_m_s2: float, w_rad_s: float = SMOOTH_W_RAD_S) -> float:
    """How far behind a point moving at ``speed_m_s`` the reference settles, in seconds of its
    motion: the pre-reference brakes to reach its target (v / 2a) and the critically damped
    filter after it trails a ramp by 2 / w."""
    return speed_m_s / (2.0 * max(acc_m_s2, 1e-3)) + 2.0 / w_rad_s


class Follow:
    """The target's estimate (NED, from the fixes), its course, the offset's bearing, and whether
    the vehicle follows or holds."""

    def __init__(self) -> None:
        self.fix_us: int | None = None            # firmware clock of the last fix
        self.pos_ne = (0.0, 0.0)                  # the target's estimated position [m] at fix_us
        self.down_m: float | None = None          # the target's NED down [m]; None: unknown altitude
        self.vel_ne = (0.0, 0.0)                  # the target's horizontal velocity [m/s]
        self.course_rad: float | None = None      # None: the target has not moved yet
        self.bearing_rad: float | None = None     # from the target to where the vehicle is put
        self.holding = True                       # no (fresh) target: holding
        self._meas: tuple[float, float, int] | None = None   # the last fix as measured (n, e, time_us)
        self._step_us: int | None = None

    # ------------------------------------------------------------------ input (GCS)
    def input(self, fix: TargetFix, now_us: int, est: StateEstimate | None, params) -> str | None:
        """A FOLLOW_TARGET fix; returns why it is ignored, or None when taken. As PX4's target
        estimator, a fix corrects the prediction by 1 - FLW_TGT_RS of the difference (0: the fix
        as it is; higher: less noise, more lag)."""
        if est is None or est.origin is None:
            return "no global position yet"
        mn, me, d = geodetic_to_ned(fix.lat_deg, fix.lon_deg,
                                    fix.alt_amsl_m if finite(fix.alt_amsl_m) else est.origin[2], est.origin)
        dist = math.hypot(mn - est.pos_ned_m[0], me - est.pos_ned_m[1])
        if dist > FOLLOW_MAX_DIST_M:
            return f"target {dist / 1000:.1f} km away (> {FOLLOW_MAX_DIST_M / 1000:g} km)"
        vel = fix.vel_ned_m_s[:2] if fix.vel_ned_m_s is not None else None
        if vel is None and self._meas is not None and now_us - self._meas[2] > 50_000:
            dt = (now_us - self._meas[2]) * 1e-6      # no velocity sent: from the last two fixes
            vel = ((mn - self._meas[0]) / dt, (me - self._meas[1]) / dt)
        n, e = mn, me
        if self.fresh(now_us):                       # correct the prediction (PX4's target estimator)
            k = 1.0 - params.get("FLW_TGT_RS")
            pn, pe = self.predicted_ne(now_us)
            n, e = pn + k * (mn - pn), pe + k * (me - pe)
            if vel is not None:
                vel = (self.vel_ne[0] + k * (vel[0] - self.vel_ne[0]), self.vel_ne[1] + k * (vel[1] - self.vel_ne[1]))
        if vel is not None:
            self.vel_ne = vel
        if math.hypot(*self.vel_ne) > MIN_SPEED_FOR_COURSE_M_S:
            self.course_rad = math.atan2(self.vel_ne[1], self.vel_ne[0])
        self._meas = (mn, me, now_us)
        self.pos_ne, self.down_m, self.fix_us = (n, e), (d if finite(fix.alt_amsl_m) else None), now_us
        return None

    def predicted_ne(self, now_us: int) -> tuple[float, float]:
        """The target's position now, from its estimate and velocity."""
        age_s = (now_us - self.fix_us) * 1e-6
        return self.pos_ne[0] + self.vel_ne[0] * age_s, self.pos_ne[1] + self.vel_ne[1] * age_s

    # ------------------------------------------------------------------ the mode (commander)
    def enter(self, c) -> CommandResult:
        """Into AUTO.FOLLOW_TARGET (``c``: the commander): flying only; without a target yet, hold."""
        if not c.flying:
            return CommandResult(Outcome.DENIED, "Follow target denied: take off first")
        if c.est is None or c.est.origin is None:
            return CommandResult(Outcome.TEMPORARILY_REJECTED, "Follow target denied: no global position")
        c._switch(NavState.FOLLOW, c.ref.stop_point())
        self.holding, self.bearing_rad, self._step_us = True, None, None
        self.step(c, c.est)
        return CommandResult(Outcome.ACCEPTED)

    def fresh(self, now_us: int) -> bool:
        return self.fix_us is not None and now_us - self.fix_us <= TARGET_STALE_S * 1_000_000

    def step(self, c, est: StateEstimate) -> None:
        """At the navigator rate in FOLLOW: the point beside the target, or a hold when it is lost."""
        dt = 0.0 if self._step_us is None else max(0.0, (est.time_us - self._step_us) * 1e-6)
        self._step_us = est.time_us
        if not self.fresh(est.time_us) or est.origin is None:
            if not self.holding:
                self.holding, self.bearing_rad = True, None
                c.ref.fly_to(c.ref.stop_point())
                c.notify(4, f"Follow target lost ({TARGET_STALE_S:g} s without FOLLOW_TARGET): holding")
            return
        if self.holding:
            self.holding = False
            c.notify(6, "Following target")
        target, goal = self.setpoint(est, c.home_ned, c.params, dt)
        c.ref.fly_to(goal, self.facing(est, target, c.ref.yaw_sp))

    def setpoint(self, est: StateEstimate, home_ned, params, dt_s: float):
        """(target NED now, the point to fly to NED). The offset's bearing turns toward the target's
        course + FLW_TGT_FA at most at FLW_TGT_MAX_VEL along the circle of FLW_TGT_DST (PX4), so a
        target that turns, or a new angle, swings the vehicle round it instead of through it."""
        p = params.get
        n, e = self.predicted_ne(est.time_us)
        if self.bearing_rad is None:          # from where the vehicle is now
            self.bearing_rad = math.atan2(est.pos_ned_m[1] - e, est.pos_ned_m[0] - n)
        dist = p("FLW_TGT_DST")
        if self.course_rad is not None:       # a still target is watched from where the vehicle is
            want = wrap_pi(self.course_rad + math.radians(p("FLW_TGT_FA")) - self.bearing_rad)
            turn = p("FLW_TGT_MAX_VEL") / dist * dt_s
            self.bearing_rad = wrap_pi(self.bearing_rad + max(-turn, min(turn, want)))
        on, oe = dist * math.cos(self.bearing_rad), dist * math.sin(self.bearing_rad)
        vn, ve = self.vel_ne
        lead = reference_lead_s(math.hypot(vn, ve), p("MPC_ACC_HOR"))
        track_target = int(p("FLW_TGT_ALT_M")) == ALT_MODE_TRACK_TARGET and self.down_m is not None
        d = self.down_m if self.down_m is not None else home_ned[2]
        down = (d if track_target else home_ned[2]) - p("FLW_TGT_HT")
        return (n, e, d), (n + on + vn * lead, e + oe + ve * lead, down)

    @staticmethod
    def facing(est: StateEstimate, target_ned, yaw_rad: float) -> float:
        """The heading to the target from the vehicle; near it (PX4: 1 m) the heading is kept."""
        dn, de = target_ned[0] - est.pos_ned_m[0], target_ned[1] - est.pos_ned_m[1]
        if math.hypot(dn, de) < MIN_YAW_DISTANCE_M:
            return yaw_rad
        return math.atan2(de, dn)
