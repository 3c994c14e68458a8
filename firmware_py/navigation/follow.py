"""Follow a moving target: PX4's AUTO.FOLLOW_TARGET (FlightTaskAutoFollowTarget, PX4 1.13+).

The target is what a GCS sends in FOLLOW_TARGET (a phone's GPS: lat, lon, alt AMSL, velocity
NED; gcs/follow_target.py decodes it). The vehicle flies FLW_TGT_DST from the target at the
angle FLW_TGT_FA from the target's course (0 in front, clockwise, 180 behind: PX4's default),
FLW_TGT_HT above home (FLW_TGT_ALT_M 0, PX4's default "2D tracking") or above the target
(FLW_TGT_ALT_M 2, "3D tracking"; 1, PX4's terrain mode, flies as 0: there is no range finder),
and faces the target. PX4 1.12 named these NAV_FT_DST, NAV_MIN_FT_HT and NAV_FT_FS.

As PX4's target estimator does, the target is predicted forward from its last fix with its
velocity (given, or from the last two fixes when the message carries none); the course only
changes while the target moves faster than 0.1 m/s, so a target standing still is watched from
where the vehicle already is. The straight-line reference would trail a moving point, so the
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


def follow_offset_ne(course_rad: float, angle_deg: float, dist_m: float) -> tuple[float, float]:
    """Where the vehicle stands from the target: ``dist_m`` at ``angle_deg`` clockwise from the
    target's course (PX4 FLW_TGT_FA: 0 in front, 90 right, 180 behind)."""
    a = course_rad + math.radians(angle_deg)
    return dist_m * math.cos(a), dist_m * math.sin(a)


def reference_lead_s(speed_m_s: float, acc_m_s2: float, w_rad_s: float = SMOOTH_W_RAD_S) -> float:
    """How far behind a point moving at ``speed_m_s`` the reference settles, in seconds of its
    motion: the pre-reference brakes to reach its target (v / 2a) and the critically damped
    filter after it trails a ramp by 2 / w."""
    return speed_m_s / (2.0 * max(acc_m_s2, 1e-3)) + 2.0 / w_rad_s


class Follow:
    """The target (last fix), its course, and whether the vehicle follows or holds."""

    def __init__(self) -> None:
        self.fix: TargetFix | None = None
        self.fix_us: int | None = None            # firmware clock of the last fix
        self.vel_ne = (0.0, 0.0)                  # the target's horizontal velocity [m/s]
        self.course_rad: float | None = None      # None: the target has not moved yet
        self.holding = True                       # no (fresh) target: holding
        self._prev: tuple[float, float, int] | None = None   # (n, e, time_us) of the last fix
        self.ignored = ""                         # why the last fix was ignored

    # ------------------------------------------------------------------ input (GCS)
    def input(self, fix: TargetFix, now_us: int, est: StateEstimate | None) -> str | None:
        """A FOLLOW_TARGET fix; returns why it is ignored, or None when taken."""
        if est is None or est.origin is None:
            return "no global position yet"
        n, e, _ = geodetic_to_ned(fix.lat_deg, fix.lon_deg, 0.0, est.origin)
        dist = math.hypot(n - est.pos_ned_m[0], e - est.pos_ned_m[1])
        if dist > FOLLOW_MAX_DIST_M:
            return f"target {dist / 1000:.1f} km away (> {FOLLOW_MAX_DIST_M / 1000:g} km)"
        if fix.vel_ned_m_s is not None:
            self.vel_ne = fix.vel_ned_m_s[:2]
        elif self._prev is not None and now_us - self._prev[2] > 50_000:
            dt = (now_us - self._prev[2]) * 1e-6      # no velocity sent: from the last two fixes
            self.vel_ne = ((n - self._prev[0]) / dt, (e - self._prev[1]) / dt)
        if math.hypot(*self.vel_ne) > MIN_SPEED_FOR_COURSE_M_S:
            self.course_rad = math.atan2(self.vel_ne[1], self.vel_ne[0])
        self._prev = (n, e, now_us)
        self.fix, self.fix_us = fix, now_us
        return None

    # ------------------------------------------------------------------ the mode (commander)
    def enter(self, c) -> CommandResult:
        """Into AUTO.FOLLOW_TARGET (``c``: the commander): flying only; without a target yet, hold."""
        if not c.flying:
            return CommandResult(Outcome.DENIED, "Follow target denied: take off first")
        if c.est is None or c.est.origin is None:
            return CommandResult(Outcome.TEMPORARILY_REJECTED, "Follow target denied: no global position")
        c._switch(NavState.FOLLOW, c.ref.stop_point())
        self.holding = True
        self.step(c, c.est)
        return CommandResult(Outcome.ACCEPTED)

    def fresh(self, now_us: int) -> bool:
        return self.fix_us is not None and now_us - self.fix_us <= TARGET_STALE_S * 1_000_000

    def step(self, c, est: StateEstimate) -> None:
        """At the navigator rate in FOLLOW: the point beside the target, or a hold when it is lost."""
        if not self.fresh(est.time_us) or est.origin is None:
            if not self.holding:
                self.holding = True
                c.ref.fly_to(c.ref.stop_point())
                c.notify(4, f"Follow target lost ({TARGET_STALE_S:g} s without FOLLOW_TARGET): holding")
            return
        if self.holding:
            self.holding = False
            c.notify(6, "Following target")
        target, goal = self.setpoint(est, c.home_ned, c.params)
        c.ref.fly_to(goal, self.facing(est, target, c.ref.yaw_sp))

    def setpoint(self, est: StateEstimate, home_ned, params):
        """(target NED now, the point to fly to NED) from the last fix and the parameters."""
        fix, p = self.fix, params.get
        age_s = (est.time_us - self.fix_us) * 1e-6
        n, e, d = geodetic_to_ned(fix.lat_deg, fix.lon_deg,
                                  fix.alt_amsl_m if finite(fix.alt_amsl_m) else est.origin[2], est.origin)
        vn, ve = self.vel_ne
        n, e = n + vn * age_s, e + ve * age_s
        if self.course_rad is None:           # still target: stay on the vehicle's side of it
            self.course_rad = math.atan2(est.pos_ned_m[1] - e, est.pos_ned_m[0] - n) - \
                math.radians(p("FLW_TGT_FA"))
        on, oe = follow_offset_ne(self.course_rad, p("FLW_TGT_FA"), p("FLW_TGT_DST"))
        lead = reference_lead_s(math.hypot(vn, ve), p("MPC_ACC_HOR"))
        track_target = int(p("FLW_TGT_ALT_M")) == ALT_MODE_TRACK_TARGET and finite(fix.alt_amsl_m)
        down = (d if track_target else home_ned[2]) - p("FLW_TGT_HT")
        return (n, e, d), (n + on + vn * lead, e + oe + ve * lead, down)

    @staticmethod
    def facing(est: StateEstimate, target_ned, yaw_rad: float) -> float:
        """The heading to the target from the vehicle; near it (PX4: 1 m) the heading is kept."""
        dn, de = target_ned[0] - est.pos_ned_m[0], target_ned[1] - est.pos_ned_m[1]
        if math.hypot(dn, de) < MIN_YAW_DISTANCE_M:
            return yaw_rad
        return math.atan2(de, dn)
