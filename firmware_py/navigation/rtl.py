"""Return to launch, PX4's RTL block: climb to the return altitude, fly home at it, then land.

With rally points uploaded (MAV_MISSION_TYPE_RALLY, geofence.py) the destination is PX4's
RTL_TYPE 0 choice (navigator/rtl.cpp findRtlDestination, findClosestSafePoint): home, unless a
rally point more than RALLY_NEAR_HOME_M from home is nearer to the vehicle than home by
RALLY_MIN_GAIN_M; then the vehicle returns at the same altitude to that point and lands there.
``rally`` is set by the GCS mission service; ``destination`` says which was chosen.

Owns the return's phase and altitude; like a PX4 mission block it writes the target it flies
(``ref.fly_to``). ``step`` returns, at home, that the landing (land.py) should begin: the
commander starts it and says so. This room never changes a mode or the mission.
"""
from __future__ import annotations

import math

from quadsitl_common.geodesy import geodetic_to_ned

from ..messages import StateEstimate
from .mission import ALT_ACC_RAD_M
from .reference import ReferenceGenerator

RALLY_NEAR_HOME_M = 10.0   # PX4 kLandApproachAssociationDistanceM: a rally point this near home is home
RALLY_MIN_GAIN_M = 2.0     # PX4 MIN_DIST_THRESHOLD: a rally point must be this much nearer than home
RTL_BELOW_FENCE_M = 1.0     # RTL altitude stays this far under GF_MAX_VER_DIST
ARRIVED_PRE_M = 0.05        # a phase ends once the pre-reference is this close to its target


class ReturnToLaunch:
    """The phases "climb", "return" and "land" ("" before the first return)."""

    def __init__(self) -> None:
        self.phase = ""
        self.alt_d = 0.0                  # the return altitude, NED down [m]
        self.rally: tuple = ()            # geofence.RallyPoint, from the mission service
        self.dest_ne: tuple[float, float] | None = None    # where the return goes (None: home)
        self.destination = "home"         # or "rally point <seq>"

    def choose_destination(self, est: StateEstimate | None, home_ned) -> None:
        """Home or the nearest rally point (PX4 RTL_TYPE 0), from where the vehicle is now."""
        self.dest_ne, self.destination = None, "home"
        if not self.rally or est is None or est.origin is None:
            return
        n, e = est.pos_ned_m[0], est.pos_ned_m[1]
        hn, he = home_ned[0], home_ned[1]
        best = math.hypot(n - hn, e - he)
        for rp in self.rally:
            rn, re, _ = geodetic_to_ned(rp.lat_deg, rp.lon_deg, 0.0, est.origin)
            if math.hypot(rn - hn, re - he) <= RALLY_NEAR_HOME_M:
                continue
            dist = math.hypot(rn - n, re - e)
            if dist + RALLY_MIN_GAIN_M < best:
                best, self.dest_ne, self.destination = dist, (rn, re), f"rally point {rp.seq}"

    def start(self, est: StateEstimate | None, ref: ReferenceGenerator, home_ned, params) -> None:
        """Climb (never descend) to RTL_RETURN_ALT, under a vertical geofence (GF_MAX_VER_DIST)."""
        hd = home_ned[2]
        height = hd - (est.pos_ned_m[2] if est is not None else ref.tracker.pre_pos[2])
        alt, fence_ver_m = params.get("RTL_RETURN_ALT"), params.get("GF_MAX_VER_DIST")
        if fence_ver_m > 0.0:
            alt = min(alt, fence_ver_m - RTL_BELOW_FENCE_M)
        self.alt_d = hd - max(height, alt)
        self.choose_destination(est, home_ned)
        self.phase = "climb"
        n, e, _ = ref.stop_point()
        ref.fly_to((n, e, self.alt_d))

    def step(self, est: StateEstimate, ref: ReferenceGenerator, home_ned, acc_rad_m: float) -> bool:
        """The next phase once the current one is flown; True: land now (at home)."""
        hn, he = self.dest_ne if self.dest_ne is not None else home_ned[:2]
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
