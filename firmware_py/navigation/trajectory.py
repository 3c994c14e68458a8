"""Smooth references: position, velocity and acceleration toward a target, within limits.

Per axis, a velocity- and acceleration-limited approach (a trapezoidal velocity
profile that brakes in time, v = sqrt(2 a |e|) near the target), so the
controller gets x_r, x_r' and x_r'' (the ISMC needs all three). Speed limits
default to the inspection limits of seed 000 sec. 5.1.2 (<= 4 m/s).
"""
from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass
class AxisLimits:
    max_vel_m_s: float
    max_acc_m_s2: float


class AxisTracker:
    def __init__(self, pos_m: float = 0.0):
        self.pos = pos_m
        self.vel = 0.0
        self.acc = 0.0

    def reset(self, pos_m: float) -> None:
        self.pos, self.vel, self.acc = pos_m, 0.0, 0.0

    def step(self, target_m: float, lim: AxisLimits, dt_s: float, max_vel_neg: float | None = None) -> None:
        """Advance one tick toward target. ``max_vel_neg`` limits motion toward -inf separately
        (NED z: climbing is negative, so up and down speeds can differ)."""
        e = target_m - self.pos
        vmax = lim.max_vel_m_s if (e >= 0 or max_vel_neg is None) else max_vel_neg
        a = lim.max_acc_m_s2
        # the speed from which we can still stop at the target
        v_des = math.copysign(min(vmax, math.sqrt(2.0 * a * abs(e))), e)
        dv = max(-a * dt_s, min(a * dt_s, v_des - self.vel))
        self.acc = dv / dt_s
        self.pos += (self.vel + 0.5 * dv) * dt_s
        self.vel += dv
        if abs(e) < 1e-4 and abs(self.vel) < 1e-3:
            self.pos, self.vel, self.acc = target_m, 0.0, 0.0


class PositionTracker:
    """Three axis trackers in NED; the horizontal ones share a speed limit along the path."""

    def __init__(self):
        self.axes = [AxisTracker(), AxisTracker(), AxisTracker()]

    def reset(self, pos_ned_m) -> None:
        for ax, p in zip(self.axes, pos_ned_m):
            ax.reset(p)

    def step(self, target_ned_m, xy: AxisLimits, up: AxisLimits, down_vel_m_s: float, dt_s: float) -> None:
        dn = target_ned_m[0] - self.axes[0].pos
        de = target_ned_m[1] - self.axes[1].pos
        dist = math.hypot(dn, de)
        # split the horizontal limits along the direction of travel so the path is straight
        cn, ce = (abs(dn) / dist, abs(de) / dist) if dist > 1e-6 else (1.0, 1.0)
        self.axes[0].step(target_ned_m[0], AxisLimits(xy.max_vel_m_s * cn, xy.max_acc_m_s2 * cn), dt_s)
        self.axes[1].step(target_ned_m[1], AxisLimits(xy.max_vel_m_s * ce, xy.max_acc_m_s2 * ce), dt_s)
        # NED z: down is positive; up (negative) uses the climb limit
        self.axes[2].step(target_ned_m[2], AxisLimits(down_vel_m_s, up.max_acc_m_s2), dt_s,
                          max_vel_neg=up.max_vel_m_s)

    @property
    def pos(self):
        return tuple(a.pos for a in self.axes)

    @property
    def vel(self):
        return tuple(a.vel for a in self.axes)

    @property
    def acc(self):
        return tuple(a.acc for a in self.axes)
