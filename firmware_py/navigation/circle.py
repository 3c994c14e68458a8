"""The test trajectory of seed 000 as a flight mode (ORBIT, PX4's POSCTL sub-mode Orbit).

Seed 000 sec. 5.1.4 and 5.2.2 fly every controller on "a circular trajectory of radius 3 m, 1 m
above the starting position". From the point C where the reference holds when the command arrives,
heading held, t from the first tick of the mode, w = 2 pi / period:

    x_r = C_N + R cos(w t),  y_r = C_E + R sin(w t),  z_r = C_D - rise      (NED: up is -D)

with the velocity and acceleration analytic. At t = 0 the reference steps R north and ``rise`` up,
as in the seed's figures (its Table 5.7 settling time and overshoot in z are of that step); the
controllers clamp the error they act on, so the step is flown as a bounded cruise. The mode runs
until another command; on leaving it the straight-line tracker continues from the circle's
reference (``hand_over``), so the next mode starts without a jump.
"""
from __future__ import annotations

import math

from ..messages import Reference
from .modes import NavState
from .reference import ReferenceGenerator
from .trajectory import PathTracker, finite

DEFAULT_RADIUS_M = 3.0        # seed 000 sec. 5.1.4
DEFAULT_PERIOD_S = 18.85      # 2 pi / (1/3 rad/s): 1 m/s along a 3 m circle
DEFAULT_RISE_M = 1.0          # seed 000: 1 m above the starting position
MAX_RADIUS_M = 100.0
MIN_PERIOD_S = 2.0            # faster asks more tilt than the reference limits allow
MAX_RISE_M = 20.0


NOT_FROM = (NavState.TAKEOFF, NavState.LAND, NavState.RTL)   # finish these first


def circle_refusal(flying: bool, nav: NavState, radius_m: float, period_s: float, rise_m: float) -> str | None:
    """Why this circle cannot be flown now (names the state or the argument), or None."""
    if not flying:
        return "take off first"
    if nav in NOT_FROM:
        return f"not in {nav.name}"
    if not (finite(radius_m) and 0.0 < radius_m <= MAX_RADIUS_M):
        return f"radius {radius_m:g} m outside (0, {MAX_RADIUS_M:g}]"
    if not (finite(period_s) and period_s >= MIN_PERIOD_S):
        return f"period {period_s:g} s below {MIN_PERIOD_S:g} s"
    if not (finite(rise_m) and abs(rise_m) <= MAX_RISE_M):
        return f"rise {rise_m:g} m beyond +-{MAX_RISE_M:g} m"
    return None


class Circle:
    """The circle's reference, from the centre ``centre_ned`` (where the reference held)."""

    def __init__(self, centre_ned, radius_m: float, period_s: float, rise_m: float, yaw_rad: float):
        self.centre_ned = tuple(float(x) for x in centre_ned)
        self.radius_m = float(radius_m)
        self.period_s = float(period_s)
        self.rise_m = float(rise_m)
        self.yaw_rad = float(yaw_rad)
        self.w_rad_s = 2.0 * math.pi / self.period_s
        self.start_us: int | None = None    # the first tick of the mode: t = 0

    @classmethod
    def around(cls, ref: ReferenceGenerator, radius_m: float, period_s: float, rise_m: float) -> "Circle":
        """The circle around where ``ref`` is now, its heading held from here on."""
        yaw = ref.yaw.yaw
        ref.yaw.reset(yaw)              # held: a mode that takes over starts from it
        ref.face(yaw)
        return cls(ref.tracker.pos, radius_m, period_s, rise_m, yaw)

    def step(self, ref: ReferenceGenerator, est, dt_s: float) -> Reference:
        """This tick's reference; the straight-line reference is kept on it for any exit."""
        out = self.reference(est.time_us)
        hand_over(ref.tracker, out)
        ref.fly_to(out.pos_ned_m)
        return out

    def reference(self, now_us: int) -> Reference:
        """The reference at firmware time ``now_us`` (every tick: plain floats)."""
        if self.start_us is None:
            self.start_us = now_us
        t = (now_us - self.start_us) * 1e-6
        cn, ce, cd = self.centre_ned
        return on_circle(cn, ce, cd - self.rise_m, self.radius_m, self.w_rad_s * t, self.w_rad_s, 0.0,
                         self.yaw_rad, 0.0)


def on_circle(cn: float, ce: float, down: float, r: float, theta: float, w: float, alpha: float,
              yaw: float, yaw_rate: float) -> Reference:
    """The reference at angle ``theta`` [rad from north, toward east] on the horizontal circle of
    radius ``r`` about (cn, ce) at ``down``, turning at ``w`` [rad/s] with angular acceleration
    ``alpha``: p = C + r (cos, sin), v = r w (-sin, cos), a = r alpha (-sin, cos) - r w^2 (cos, sin).
    Shared by the seed's circle (alpha 0) and DO_ORBIT (orbit.py); plain floats, every tick."""
    c, s = math.cos(theta), math.sin(theta)
    rw, rw2, ra = r * w, r * w * w, r * alpha
    return Reference((cn + r * c, ce + r * s, down), (-rw * s, rw * c, 0.0),
                     (-ra * s - rw2 * c, ra * c - rw2 * s, 0.0), yaw, yaw_rate)


def hand_over(tracker: PathTracker, ref: Reference) -> None:
    """Put the straight-line tracker on ``ref`` (position and velocity), so a mode that takes over
    (hold, land, RTL, a mission) starts from the circle without a jump. The tracker's pre-reference
    leads its smoothed output by 2 v / w in steady motion; placing it there keeps the output's
    acceleration near zero at the hand-over instead of a hard brake."""
    pos, vel = ref.pos_ned_m, ref.vel_ned_m_s
    tracker.reset(pos)                           # vertical: at rest at the circle's altitude
    tracker.follow_horizontal(pos[:2], vel[:2])
    lead_s = 2.0 / tracker.w
    tracker.pre_pos[0] += vel[0] * lead_s
    tracker.pre_pos[1] += vel[1] * lead_s
