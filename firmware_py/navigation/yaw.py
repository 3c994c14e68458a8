"""MAV_CMD_CONDITION_YAW: the heading a command or a mission item asks for, as ArduPilot copter
reads it (missions written for it use the item; PX4 takes the same parameters).

param1 the angle [deg, 0..360], param2 the rate [deg/s] (0/NaN: the default), param3 the
direction (-1 counter-clockwise, 1 clockwise, 0 the shorter way), param4 0 absolute (a heading,
0 = north) or 1 relative (an offset from the present heading target, signed by the direction).
The reference turns the shorter way within MC_YAWRATE_MAX (trajectory.YawTracker), so a relative
turn beyond 180 deg lands on the same heading the other way round, and a slower rate than the
reference's is not kept: both are said in the reply.
"""
from __future__ import annotations

import math

from quadsitl_common.rotations import wrap_pi

from .trajectory import finite


def yaw_target(yaw_sp_rad: float, angle_deg: float, direction: float, relative: float) -> tuple[float, str | None]:
    """(target heading [rad], None), or (nan, why it is refused)."""
    if not finite(angle_deg) or not 0.0 <= angle_deg <= 360.0:
        return math.nan, f"angle {angle_deg} deg outside 0..360"
    rel = 0.0 if not finite(relative) else relative
    if rel not in (0.0, 1.0):
        return math.nan, f"param4 {relative:g} is neither 0 (absolute) nor 1 (relative)"
    d = 0.0 if not finite(direction) else direction
    if d not in (-1.0, 0.0, 1.0):
        return math.nan, f"direction {direction:g} is not -1, 0 or 1"
    if rel == 1.0:
        return wrap_pi(yaw_sp_rad + (-1.0 if d < 0 else 1.0) * math.radians(angle_deg)), None
    return wrap_pi(math.radians(angle_deg)), None


def rate_refusal(rate_deg_s: float) -> str | None:
    """param2 must be NaN, 0 (the default rate) or a positive rate."""
    if rate_deg_s is not None and (math.isinf(rate_deg_s) or (finite(rate_deg_s) and rate_deg_s < 0.0)):
        return f"rate {rate_deg_s} deg/s"
    return None
