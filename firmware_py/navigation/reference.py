"""The target and the smooth reference toward it: what the controller tracks each tick.

Owns the target the vehicle flies to (position, heading, or in ALTCTL a programmed attitude),
the two trackers that step toward it within the speed limits (trajectory.py), the cruise speed
of DO_CHANGE_SPEED and the limits refreshed from the parameters at the navigator rate. ``step``
runs every tick and reads no parameter. The flight modes decide where to fly (the commander,
the mission, RTL, landing); this room only flies there and never changes a mode.
"""
from __future__ import annotations

import math
from typing import NamedTuple

from quadsitl_common.geodesy import geodetic_to_ned

from ..messages import Reference, StateEstimate
from .trajectory import PathLimits, PathTracker, YawTracker, finite

YAW_ACC_DEG_S2 = 60.0       # yaw acceleration of the reference
YAW_ACC_RAD_S2 = math.radians(YAW_ACC_DEG_S2)
MAX_HOLD_TILT_RAD = math.radians(30.0)   # a programmed attitude tilts at most this much
SPEED_MARGIN = 0.9          # the reference flies at most 0.9 MPC_XY_VEL_MAX: tracking overshoot
                            # (a few %) keeps the vehicle itself under the limit (seed 000: 4 m/s)


def attitude_refusal(roll_rad: float, pitch_rad: float, yaw_rad: float) -> str | None:
    """Why a programmed attitude (ALTCTL) cannot be held, or None."""
    if not all(finite(v) for v in (roll_rad, pitch_rad, yaw_rad)):
        return "angles must be finite"
    if max(abs(roll_rad), abs(pitch_rad)) > MAX_HOLD_TILT_RAD:
        return "tilt above 30 deg"
    return None


class Limits(NamedTuple):
    """What the reference flies within, refreshed by ``refresh_limits`` (``step`` reads no parameter)."""
    path: PathLimits
    yaw_rate_rad_s: float


class ReferenceGenerator:
    """Target, trackers and limits. ``params``: MPC_*, MC_YAWRATE_MAX."""

    def __init__(self, params) -> None:
        self.params = params
        self.target_ned = (0.0, 0.0, 0.0)
        self.yaw_sp = 0.0
        self.attitude_sp: tuple[float, float, float] = (0.0, 0.0, 0.0)   # ALTCTL (roll, pitch, yaw)
        self.tracker = PathTracker()
        self.yaw = YawTracker()
        self._cruise_m_s: float | None = None       # DO_CHANGE_SPEED; None: MPC_XY_VEL_MAX
        self._lim = self.limits(landing_slow=False)

    # ------------------------------------------------------------------ where to fly
    def fly_to(self, target_ned, yaw_rad: float | None = None) -> None:
        """A new target (and heading; None keeps it), flown from the next tick."""
        if yaw_rad is not None:
            self.yaw_sp = yaw_rad
        self.target_ned = target_ned

    def face(self, yaw_rad: float) -> None:
        self.yaw_sp = yaw_rad

    def reset(self, pos_ned, yaw_rad: float) -> None:
        """At rest at ``pos_ned`` facing ``yaw_rad`` (arming), the cruise speed back to the maximum."""
        self.target_ned = pos_ned
        self.yaw_sp = yaw_rad
        self.tracker.reset(pos_ned)
        self.yaw.reset(yaw_rad)
        self._cruise_m_s = None

    def lift_off(self, start_ned, yaw_rad: float) -> None:
        """From the ground: the reference starts at ``start_ned`` with the heading ``yaw_rad``."""
        self.tracker.reset(start_ned)
        self.yaw.reset(yaw_rad)
        self.yaw_sp = self.yaw.yaw

    def point_at(self, lat_deg: float, lon_deg: float, alt_amsl_m: float, origin):
        """A geodetic point in NED (``origin``: the estimate's); NaN fields keep the stop point's."""
        n, e, d = self.stop_point()
        if finite(lat_deg) and finite(lon_deg):
            n, e, _ = geodetic_to_ned(lat_deg, lon_deg, 0.0, origin)
        if finite(alt_amsl_m):
            d = origin[2] - alt_amsl_m
        return (n, e, d)

    def stop_point(self):
        """Where the reference can stop at MPC_ACC_HOR (a hold target)."""
        return self.tracker.stopping_point(self.params.get("MPC_ACC_HOR"))

    def change_speed(self, speed_m_s: float) -> None:
        """Cruise speed [m/s], at most MPC_XY_VEL_MAX; <= 0 or NaN: back to MPC_XY_VEL_MAX."""
        if not finite(speed_m_s) or speed_m_s <= 0.0:
            self._cruise_m_s = None
        else:
            self._cruise_m_s = min(speed_m_s, self.params.get("MPC_XY_VEL_MAX"))

    # ------------------------------------------------------------------ limits, at the navigator rate
    def limits(self, landing_slow: bool) -> Limits:
        p = self.params.get
        vmax = p("MPC_XY_VEL_MAX") * SPEED_MARGIN
        cruise = vmax if self._cruise_m_s is None else min(self._cruise_m_s, vmax)
        down = p("MPC_LAND_SPEED") if landing_slow else p("MPC_Z_VEL_MAX_DN")
        return Limits(PathLimits(cruise, p("MPC_Z_VEL_MAX_UP"), down, p("MPC_ACC_HOR"), vmax),
                      math.radians(p("MC_YAWRATE_MAX")))

    def refresh_limits(self, landing_slow: bool) -> None:
        """A parameter change, DO_CHANGE_SPEED or a landing's slower descent, flown from the next tick."""
        self._lim = self.limits(landing_slow)

    # ------------------------------------------------------------------ every tick
    def step(self, est: StateEstimate, dt: float, hold_attitude: bool) -> Reference:
        """One tick toward the target. ``hold_attitude`` (ALTCTL): the horizontal position is not
        held, the reference follows the vehicle (and the yaw reference its heading), so any exit
        (hold, land, a failsafe) brakes from where the vehicle is."""
        tracker, lim = self.tracker, self._lim
        tracker.step(self.target_ned, lim.path, dt)
        self.yaw.step(self.yaw_sp, lim.yaw_rate_rad_s, YAW_ACC_RAD_S2, dt)
        if hold_attitude:
            tracker.follow_horizontal(est.pos_ned_m, est.vel_ned_m_s)
            self.target_ned = (est.pos_ned_m[0], est.pos_ned_m[1], self.target_ned[2])
            self.yaw.reset(est.euler_rad[2])
            self.yaw_sp = est.euler_rad[2]
            return Reference(tracker.pos, tracker.vel, tracker.acc, self.attitude_sp[2],
                             0.0, attitude_rad=self.attitude_sp)
        return Reference(tracker.pos, tracker.vel, tracker.acc, self.yaw.yaw, self.yaw.rate)
