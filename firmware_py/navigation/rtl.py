"""Return to launch, PX4's RTL block: climb to the return altitude, fly home at it, then land.

Owns the return's phase and altitude. ``start`` and ``step`` return the target to fly and, at
home, that the landing (land.py) should begin; the commander flies it, starts the landing and
says so. This room never changes a mode, the reference or the mission.
"""
from __future__ import annotations

import math

from ..messages import StateEstimate
from .mission import ALT_ACC_RAD_M
from .trajectory import PathTracker

RTL_BELOW_FENCE_M = 1.0     # RTL altitude stays this far under GF_MAX_VER_DIST
ARRIVED_PRE_M = 0.05        # a phase ends once the pre-reference is this close to its target


class ReturnToLaunch:
    """The phases "climb", "return" and "land" ("" before the first return)."""

    def __init__(self) -> None:
        self.phase = ""
        self.alt_d = 0.0                  # the return altitude, NED down [m]

    def start(self, height_m: float, home_d: float, return_alt_m: float, fence_ver_m: float,
              stop_point) -> tuple[float, float, float]:
        """Climb (never descend) to RTL_RETURN_ALT, under a vertical geofence; the first target."""
        alt = return_alt_m
        if fence_ver_m > 0.0:
            alt = min(alt, fence_ver_m - RTL_BELOW_FENCE_M)
        self.alt_d = home_d - max(height_m, alt)
        self.phase = "climb"
        n, e, _ = stop_point
        return (n, e, self.alt_d)

    def step(self, est: StateEstimate, tracker: PathTracker, target_ned, home_ned,
             acc_rad_m: float) -> tuple[tuple[float, float, float], bool]:
        """(target, land now): the next phase once the current one is flown."""
        hn, he, _ = home_ned
        if self.phase == "climb":
            if tracker.pre_distance(target_ned) < ARRIVED_PRE_M and \
                    abs(est.pos_ned_m[2] - self.alt_d) < ALT_ACC_RAD_M:
                self.phase = "return"
                return (hn, he, self.alt_d), False
        elif self.phase == "return":
            target_ned = (hn, he, self.alt_d)
            if tracker.pre_distance(target_ned) < ARRIVED_PRE_M and \
                    math.hypot(est.pos_ned_m[0] - hn, est.pos_ned_m[1] - he) < acc_rad_m:
                self.phase = "land"
                return target_ned, True
        return target_ned, False
