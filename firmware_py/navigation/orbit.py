"""MAV_CMD_DO_ORBIT as PX4's FlightTaskOrbit: a circle about a centre at a radius, a tangential
speed and a heading rule, flown until another command (PX4's POSCTL sub-mode Orbit).

PX4's rules (FlightTaskOrbit::applyCommandParameters, _sanitizeParams): param1 radius, its sign
the direction (positive clockwise seen from above, negative counter-clockwise), NaN keeps the
running orbit's radius (1 m at the start); param2 the tangential speed, NaN keeps it (1 m/s at the
start), a negative one reverses the direction; radius within [1, 100] m; speed at most 10 m/s and
MPC_XY_VEL_MAX, and the centripetal acceleration v^2 / r at most MPC_ACC_HOR ("small radius is more
important than high velocity": the speed is lowered to sqrt(a r), and said). param3
ORBIT_YAW_BEHAVIOUR: 0 front to the centre, 1 the heading at the command, 2 uncontrolled (held
here: there is no other heading source), 3 front along the tangent, 4 RC (held here: no sticks).

Entry as PX4: from where the reference can stop, a straight approach to the closest point of the
circle at the orbit altitude (the straight-line reference, within its limits), then around the
circle, the angular speed rising smoothly from 0 (w = w_t s(t/T), s = 3 tau^2 - 2 tau^3, so the
reference acceleration has no step). One difference: during the approach the vehicle already
turns to the heading it will have on the circle (PX4 faces the approach direction, then turns), so
no half-turn awaits it on arrival. On leaving, the straight-line tracker takes over from the
circle without a jump (circle.hand_over).
"""
from __future__ import annotations

import math

from quadsitl_common.rotations import wrap_pi

from ..messages import Reference
from .circle import hand_over, on_circle
from .reference import SPEED_MARGIN, ReferenceGenerator
from .trajectory import finite

RADIUS_MIN_M, RADIUS_MAX_M = 1.0, 100.0     # PX4 FlightTaskOrbit
VELOCITY_MAX_M_S = 10.0                     # PX4 FlightTaskOrbit
DEFAULT_RADIUS_M, DEFAULT_VELOCITY_M_S = 1.0, 1.0   # PX4's orbit before any parameter is given
YAW_FRONT_TO_CENTRE, YAW_HOLD_INITIAL, YAW_UNCONTROLLED, YAW_FRONT_TANGENT, YAW_RC = range(5)
YAW_NAMES = ("front to centre", "initial heading", "uncontrolled (held)", "front tangent", "RC (held)")
RAMP_ACC_SHARE = 0.5            # the speed-up uses at most this share of MPC_ACC_HOR along the path
ARRIVED_M, ARRIVED_M_S = 0.002, 0.005     # the approach is over: on the entry point, at rest (no step after)


def orbit_refusal(radius_m: float, velocity_m_s: float, yaw_behaviour: float, centre_ne, down_m: float,
                  here_ned, home_ned, max_dist_m: float) -> str | None:
    """Why this orbit must not be flown (names the value), or None. NaN means "not set"."""
    for name, v in (("radius", radius_m), ("velocity", velocity_m_s), ("yaw behaviour", yaw_behaviour)):
        if v is not None and math.isinf(v):
            return f"{name} {v}"
    if finite(radius_m) and not RADIUS_MIN_M <= abs(radius_m) <= RADIUS_MAX_M:
        return f"radius {abs(radius_m):g} m outside {RADIUS_MIN_M:g}..{RADIUS_MAX_M:g} m"
    if finite(yaw_behaviour) and yaw_behaviour not in range(5):
        return f"yaw behaviour {yaw_behaviour:g} not 0..4 (ORBIT_YAW_BEHAVIOUR)"
    if math.hypot(centre_ne[0] - here_ned[0], centre_ne[1] - here_ned[1]) > max_dist_m:
        return f"centre more than {max_dist_m / 1000:g} km away"
    if not finite(down_m):
        return "altitude not a number"
    above_home = home_ned[2] - down_m
    if above_home < 0.0:
        return f"altitude {above_home:.1f} m, below home"
    if above_home > 1000.0:
        return f"altitude {above_home:.0f} m above home"
    return None


class Orbit:
    """One orbit: its circle, speed, heading rule and phase ("approach", then "orbit")."""

    def __init__(self, centre_ne, down_m: float, radius_m: float, speed_m_s: float, clockwise: bool,
                 yaw_behaviour: int, initial_yaw_rad: float, theta0_rad: float, acc_m_s2: float,
                 limited_text: str = ""):
        self.centre_ne = (float(centre_ne[0]), float(centre_ne[1]))
        self.down_m = float(down_m)
        self.radius_m = float(radius_m)
        self.speed_m_s = float(speed_m_s)
        self.clockwise = clockwise
        self.yaw_behaviour = yaw_behaviour
        self.initial_yaw_rad = initial_yaw_rad
        self.theta0_rad = theta0_rad            # the entry point's angle from north about the centre
        self.w_rad_s = (1.0 if clockwise else -1.0) * speed_m_s / radius_m
        # the speed-up: T such that the peak tangential acceleration (1.5 v / T) is a share of a
        self.ramp_s = max(1.5 * speed_m_s / (RAMP_ACC_SHARE * acc_m_s2), 1e-3)
        self.limited_text = limited_text        # what the limits changed, said once
        self.phase = "approach"
        self.start_us: int | None = None        # the first tick on the circle

    @classmethod
    def command(cls, prev: "Orbit | None", centre_ne, down_m: float, radius_m: float, velocity_m_s: float,
                yaw_behaviour: float, ref: ReferenceGenerator, params) -> "Orbit":
        """The orbit a DO_ORBIT asks for (checked by ``orbit_refusal``), its approach set on ``ref``.
        ``prev``: the orbit flying now, whose values NaN parameters keep."""
        radius = abs(radius_m) if finite(radius_m) else prev.radius_m if prev else DEFAULT_RADIUS_M
        clockwise = radius_m > 0 if finite(radius_m) else prev.clockwise if prev else True
        speed = prev.speed_m_s if prev and not finite(velocity_m_s) else \
            abs(velocity_m_s) if finite(velocity_m_s) else DEFAULT_VELOCITY_M_S
        if finite(velocity_m_s) and velocity_m_s < 0:
            clockwise = not clockwise               # PX4: v * (clockwise ? 1 : -1)
        yb = int(yaw_behaviour) if finite(yaw_behaviour) else prev.yaw_behaviour if prev else YAW_FRONT_TO_CENTRE
        acc = params.get("MPC_ACC_HOR")
        limits = [(min(VELOCITY_MAX_M_S, params.get("MPC_XY_VEL_MAX") * SPEED_MARGIN), "the speed limit"),
                  (math.sqrt(acc * radius), f"v^2/r <= MPC_ACC_HOR {acc:g} m/s^2")]
        if yb in (YAW_FRONT_TO_CENTRE, YAW_FRONT_TANGENT):     # the heading turns with the vehicle
            limits.append((math.radians(params.get("MC_YAWRATE_MAX")) * radius, "MC_YAWRATE_MAX"))
        vmax, why = min(limits)
        text = ""
        if speed > vmax:
            text = f"Orbit velocity limited to {vmax:.2f} m/s ({why})"
            speed = vmax
        here = ref.stop_point()
        dn, de = here[0] - centre_ne[0], here[1] - centre_ne[1]
        theta0 = math.atan2(de, dn) if math.hypot(dn, de) > 1e-3 else 0.0   # at the centre: go north
        o = cls(centre_ne, down_m, radius, speed, clockwise, yb, ref.yaw.yaw, theta0, acc, text)
        entry = (centre_ne[0] + radius * math.cos(theta0), centre_ne[1] + radius * math.sin(theta0), down_m)
        ref.fly_to(entry, o.yaw_at(theta0))
        return o

    def yaw_at(self, theta: float) -> float:
        """The heading the rule asks for at angle ``theta`` on the circle."""
        if self.yaw_behaviour == YAW_FRONT_TO_CENTRE:
            return wrap_pi(theta + math.pi)
        if self.yaw_behaviour == YAW_FRONT_TANGENT:
            return wrap_pi(theta + (0.5 if self.clockwise else -0.5) * math.pi)
        return self.initial_yaw_rad

    def describe(self) -> str:
        return (f"Orbit: radius {self.radius_m:.1f} m, {self.speed_m_s:.2f} m/s "
                f"{'clockwise' if self.clockwise else 'counter-clockwise'}, yaw {YAW_NAMES[self.yaw_behaviour]}")

    @property
    def entry_ned(self):
        t = self.theta0_rad
        return (self.centre_ne[0] + self.radius_m * math.cos(t), self.centre_ne[1] + self.radius_m * math.sin(t),
                self.down_m)

    def step(self, ref: ReferenceGenerator, est, dt_s: float) -> Reference:
        """This tick's reference (every tick: plain floats)."""
        if self.phase == "approach":
            out = ref.step(est, dt_s, hold_attitude=False)
            if ref.tracker.arrived(self.entry_ned, ARRIVED_M, ARRIVED_M_S) and ref.yaw.arrived(ref.yaw_sp):
                self.phase = "orbit"
            return out
        if self.start_us is None:
            self.start_us = est.time_us
        t = (est.time_us - self.start_us) * 1e-6
        wt, big_t = self.w_rad_s, self.ramp_s
        if t < big_t:                       # w = wt s(tau), theta = theta0 + wt T (tau^3 - tau^4 / 2)
            tau = t / big_t
            w = wt * tau * tau * (3.0 - 2.0 * tau)
            alpha = wt * 6.0 * tau * (1.0 - tau) / big_t
            theta = self.theta0_rad + wt * big_t * tau * tau * tau * (1.0 - 0.5 * tau)
        else:
            w, alpha = wt, 0.0
            theta = self.theta0_rad + wt * (0.5 * big_t + (t - big_t))
        turning = self.yaw_behaviour in (YAW_FRONT_TO_CENTRE, YAW_FRONT_TANGENT)
        yaw = self.yaw_at(theta)
        out = on_circle(self.centre_ne[0], self.centre_ne[1], self.down_m, self.radius_m, theta, w, alpha,
                        yaw, w if turning else 0.0)
        hand_over(ref.tracker, out)         # any exit starts from the circle without a jump
        ref.fly_to(out.pos_ned_m, yaw)
        ref.yaw.reset(yaw)
        return out

    def laps(self, now_us: int) -> float:
        """Laps flown on the circle so far (0 during the approach)."""
        if self.start_us is None:
            return 0.0
        t = (now_us - self.start_us) * 1e-6
        angle = abs(self.w_rad_s) * (0.5 * self.ramp_s + max(t - self.ramp_s, 0.0)) if t >= self.ramp_s else \
            abs(self.w_rad_s) * self.ramp_s * (t / self.ramp_s) ** 3 * (1.0 - 0.5 * t / self.ramp_s)
        return angle / (2.0 * math.pi)
