"""Return to launch, PX4's RTL block: climb to the return altitude, fly home at it, then land.

Owns the return's phase and altitude; like a PX4 mission block it writes the target it flies
(``ref.fly_to``). ``step`` returns, at home, that the landing (land.py) should begin: the
commander starts it and says so. This room never changes a mode or the mission.
"""
from __future__ import annotations

import math

from ..messages import StateEstimate
from .mission import ALT_ACC_RAD_M
from .reference import ReferenceGenerator

RTL_BELOW_FENCE_M = 1.0     # RTL altitude stays this far under GF_MAX_VER_DIST
ARRIVED_PRE_M = 0.05        # a phase ends once the pre-reference is this close to its target


class ReturnToLaunch:
    """The phases "climb", "return" and "land" ("" before the first return)."""

    def __init__(self) -> None:
        self.phase = ""
        self.alt_d = 0.0                  # the return altitude, NED down [m]

    def start(self, est: StateEstimate | None, ref: ReferenceGenerator, home_ned, params) -> None:
        """Climb (never descend) to RTL_RETURN_ALT, under a vertical geofence (GF_MAX_VER_DIST)."""
        hd = home_ned[2]
        height = hd - (est.pos_ned_m[2] if est is not None else ref.tracker.pre_pos[2])
        alt, fence_ver_m = params.get("RTL_RETURN_ALT"), params.get("GF_MAX_VER_DIST")
        if fence_ver_m > 0.0:
            alt = min(alt, fence_ver_m - RTL_BELOW_FENCE_M)
        self.alt_d = hd - max(height, alt)
        self.phase = "climb"
        n, e, _ = ref.stop_point()
        ref.fly_to((n, e, self.alt_d))

    def step(self, est: StateEstimate, ref: ReferenceGenerator, home_ned, acc_rad_m: float) -> bool:
        """The next phase once the current one is flown; True: land now (at home)."""
        hn, he, _ = home_ned
        tracker = ref.tracker
        if self.phase == "climb":
            if tracker.pre_distance(ref.target_ned) < ARRIVED_PRE_M and \
                    abs(est.pos_ned_m[2] - self.alt_d) < ALT_ACC_RAD_M:
                self.phase = "return"
                ref.fly_to((hn, he, self.alt_d))
        elif self.phase == "return":
            ref.fly_to((hn, he, self.alt_d))
            if tracker.pre_distance(ref.target_ned) < ARRIVED_PRE_M and \
                    math.hypot(est.pos_ned_m[0] - hn, est.pos_ned_m[1] - he) < acc_rad_m:
                self.phase = "land"
                return True
        return False
