"""Smooth references for the controller: position, velocity and acceleration toward a target.

The ISMC needs x_r, x_r' and x_r''; the state-feedback law uses the acceleration as feed-forward.
`PathTracker` flies a straight line in 3-D within speed, climb, descent and acceleration limits
(defaults: the inspection limits of seed 000 sec. 5.1.2, <= 4 m/s) with a continuous
acceleration; `YawTracker` turns the heading within MC_YAWRATE_MAX.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from quadsitl_common.rotations import wrap_pi


# ---------------------------------------------------------------------------------------------
# 3-D straight-line references (missions, RTL, hold) and the yaw reference.
#
# Two stages, so the output is smooth and never beyond the limits:
#  1. a "pre-reference" p*(t): a point that moves toward the target along the straight line at
#     speed min(v_lim(direction), sqrt(2 a L), L/dt) (L: distance left), its velocity changing by
#     at most a*dt per tick (vector norm), so |v*| <= v_lim and |dv*/dt| <= a. A moving point
#     whose target changes turns with |a| <= a (no kink in the path velocity).
#  2. a critically damped second-order filter  p'' = w^2 (p* - p) - 2 w p'.  Its impulse response
#     w^2 t e^(-w t) is positive with unit area, so the output velocity and acceleration are
#     weighted averages of p*'s: |v| <= v_lim and |a| <= a still hold, and the acceleration
#     becomes continuous (jerk <= w a / e), which keeps the attitude reference (tilt ~ a / g)
#     free of steps and the body rates low (seed 000 sec. 5.1.2: <= 75 deg/s).
# The filter lags by 2 / w; "arrived" means the output is at the target and at rest.
# ---------------------------------------------------------------------------------------------

def finite(x) -> bool:
    """A number that is neither None, NaN nor infinite (MAVLink sends NaN for "not set")."""
    return x is not None and math.isfinite(x)


MAX_DT_S = 0.1              # a paused or jumping clock counts as this much time at most


def clamped_dt_s(last_us: int | None, now_us: int) -> float:
    """Seconds since ``last_us`` (0 at the first call), within [0, MAX_DT_S]: a paused or
    jumping clock never yanks the reference."""
    return 0.0 if last_us is None else min(max((now_us - last_us) * 1e-6, 0.0), MAX_DT_S)


SMOOTH_W_RAD_S = 4.0        # filter bandwidth: lag 0.5 s, jerk <= 1.5 a
SNAP_DIST_M = 1e-3          # the pre-reference snaps onto its target within this...
SNAP_SPEED_M_S = 0.1        # ...and below this speed


@dataclass
class PathLimits:
    """Speed and acceleration limits of the 3-D reference [m/s, m/s^2] (PX4 MPC_* names)."""
    xy_vel_m_s: float        # horizontal speed (MPC_XY_VEL_MAX, or the DO_CHANGE_SPEED cruise speed)
    up_vel_m_s: float        # climb rate (MPC_Z_VEL_MAX_UP)
    down_vel_m_s: float      # descent rate (MPC_Z_VEL_MAX_DN, MPC_LAND_SPEED when landing)
    acc_m_s2: float          # acceleration, any direction (MPC_ACC_HOR)
    max_speed_m_s: float = math.inf   # 3-D speed (seed 000 inspection limit: MPC_XY_VEL_MAX)


def _norm(v) -> float:
    return math.sqrt(sum(x * x for x in v))


def direction_speed_limit(u, lim: PathLimits) -> float:
    """The largest speed along unit vector ``u`` (NED) that respects every limit."""
    s = lim.max_speed_m_s
    h = math.hypot(u[0], u[1])
    if h > 1e-9:
        s = min(s, lim.xy_vel_m_s / h)
    if u[2] < -1e-9:
        s = min(s, lim.up_vel_m_s / -u[2])
    elif u[2] > 1e-9:
        s = min(s, lim.down_vel_m_s / u[2])
    return max(s, 0.0)


class PathTracker:
    """Smooth straight-line reference toward a 3-D target (NED): pos, vel, acc for the controller."""

    def __init__(self, pos_ned_m=(0.0, 0.0, 0.0), w_rad_s: float = SMOOTH_W_RAD_S):
        self.w = w_rad_s
        self.reset(pos_ned_m)

    def reset(self, pos_ned_m) -> None:
        """Start at rest at ``pos_ned_m`` (both stages)."""
        self.pre_pos = [float(x) for x in pos_ned_m]
        self.pre_vel = [0.0, 0.0, 0.0]
        self._pos = list(self.pre_pos)
        self._vel = [0.0, 0.0, 0.0]
        self._acc = [0.0, 0.0, 0.0]

    def follow_horizontal(self, pos_ne_m, vel_ne_m_s) -> None:
        """Put the horizontal reference where the vehicle is and moves (a mode that does not hold
        position, ALTCTL): leaving it then brakes from there instead of flying back."""
        for i in range(2):
            self.pre_pos[i] = self._pos[i] = float(pos_ne_m[i])
            self.pre_vel[i] = self._vel[i] = float(vel_ne_m_s[i])
            self._acc[i] = 0.0

    def step(self, target_ned_m, lim: PathLimits, dt_s: float) -> None:
        # every tick: written out per axis in plain floats (no lists or generators per step)
        if dt_s <= 0.0:
            return
        tn, te, td = target_ned_m
        pn, pe, pd = self.pre_pos
        vn, ve, vd = self.pre_vel
        en, ee, ed = tn - pn, te - pe, td - pd
        dist = math.sqrt(en * en + ee * ee + ed * ed)
        a = lim.acc_m_s2
        if dist > 1e-9:
            u = (en / dist, ee / dist, ed / dist)
            speed = min(direction_speed_limit(u, lim), math.sqrt(2.0 * a * dist), dist / dt_s)
            dvn, dve, dvd = u[0] * speed - vn, u[1] * speed - ve, u[2] * speed - vd
        else:
            dvn, dve, dvd = 0.0 - vn, 0.0 - ve, 0.0 - vd
        n = math.sqrt(dvn * dvn + dve * dve + dvd * dvd)
        if n > a * dt_s:                      # |dv| <= a dt
            dvn, dve, dvd = dvn * a * dt_s / n, dve * a * dt_s / n, dvd * a * dt_s / n
        v1n, v1e, v1d = vn + dvn, ve + dve, vd + dvd
        p1n, p1e, p1d = pn + 0.5 * (vn + v1n) * dt_s, pe + 0.5 * (ve + v1e) * dt_s, pd + 0.5 * (vd + v1d) * dt_s
        en, ee, ed = tn - p1n, te - p1e, td - p1d
        if math.sqrt(en * en + ee * ee + ed * ed) < SNAP_DIST_M and \
                math.sqrt(v1n * v1n + v1e * v1e + v1d * v1d) < SNAP_SPEED_M_S:
            self.pre_pos, self.pre_vel = [float(tn), float(te), float(td)], [0.0, 0.0, 0.0]
        else:
            self.pre_pos, self.pre_vel = [p1n, p1e, p1d], [v1n, v1e, v1d]
        # critically damped smoothing filter (semi-implicit Euler)
        w = self.w
        w2, w_2 = w * w, 2.0 * w
        pos, vel, acc_out = self._pos, self._vel, self._acc
        for i, target in enumerate(self.pre_pos):
            acc = w2 * (target - pos[i]) - w_2 * vel[i]
            vel[i] += acc * dt_s
            pos[i] += vel[i] * dt_s
            acc_out[i] = acc

    def pre_distance(self, target_ned_m) -> float:
        """How far the pre-reference still is from ``target_ned_m`` [m]."""
        return _norm([t - x for t, x in zip(target_ned_m, self.pre_pos)])

    def arrived(self, target_ned_m, tol_m: float = 0.02, tol_vel_m_s: float = 0.05) -> bool:
        """The output reference is at ``target_ned_m`` and (nearly) at rest."""
        return _norm([t - x for t, x in zip(target_ned_m, self._pos)]) < tol_m and _norm(self._vel) < tol_vel_m_s

    def stopping_point(self, acc_m_s2: float):
        """Where the pre-reference comes to rest if it brakes now at ``acc_m_s2`` (a hold target)."""
        s = _norm(self.pre_vel)
        if s < 1e-9:
            return tuple(self.pre_pos)
        k = s / (2.0 * acc_m_s2)
        return tuple(x + v * k for x, v in zip(self.pre_pos, self.pre_vel))

    @property
    def pos(self):
        return tuple(self._pos)

    @property
    def vel(self):
        return tuple(self._vel)

    @property
    def acc(self):
        return tuple(self._acc)


class YawTracker:
    """Yaw reference toward a heading: rate <= max_rate (MC_YAWRATE_MAX), acceleration <= max_acc,
    the shorter way round, then the same smoothing filter (rate and acceleration stay bounded)."""

    def __init__(self, yaw_rad: float = 0.0, w_rad_s: float = SMOOTH_W_RAD_S):
        self.w = w_rad_s
        self.reset(yaw_rad)

    def reset(self, yaw_rad: float) -> None:
        self.pre, self.pre_rate = yaw_rad, 0.0
        self._yaw, self._rate = yaw_rad, 0.0

    def step(self, target_rad: float, max_rate_rad_s: float, max_acc_rad_s2: float, dt_s: float) -> None:
        if dt_s <= 0.0:
            return
        e = wrap_pi(target_rad - self.pre)
        a = max_acc_rad_s2
        rate_des = math.copysign(min(max_rate_rad_s, math.sqrt(2.0 * a * abs(e)), abs(e) / dt_s), e)
        dr = max(-a * dt_s, min(a * dt_s, rate_des - self.pre_rate))
        r_new = self.pre_rate + dr
        self.pre += 0.5 * (self.pre_rate + r_new) * dt_s
        self.pre_rate = r_new
        if abs(wrap_pi(target_rad - self.pre)) < 1e-4 and abs(r_new) < 0.02:
            self.pre, self.pre_rate = self.pre + wrap_pi(target_rad - self.pre), 0.0
        w = self.w
        acc = w * w * (self.pre - self._yaw) - 2.0 * w * self._rate
        self._rate += acc * dt_s
        self._yaw += self._rate * dt_s

    def arrived(self, target_rad: float, tol_rad: float = math.radians(2.0)) -> bool:
        return abs(wrap_pi(target_rad - self._yaw)) < tol_rad

    @property
    def yaw(self) -> float:
        return wrap_pi(self._yaw)

    @property
    def rate(self) -> float:
        return self._rate
