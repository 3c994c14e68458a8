"""Landing, PX4's Land block: move over the spot at the present height, descend, detect touchdown.

Used by LAND, by RTL's last phase, by a mission's NAV_LAND and by the critical-battery failsafe.
Owns the landing's own state (whether one runs, the spot, how long the vehicle has sat still);
like a PX4 mission block it writes the target it flies (``ref.fly_to``), and it returns whether
the vehicle has touched down: the commander then disarms and tells the mission. This room never
changes a mode or the mission.
"""
from __future__ import annotations

import math

from ..messages import StateEstimate
from .modes import LANDED_IN_AIR, LANDED_LANDING, LANDED_ON_GROUND, LANDED_TAKEOFF
from .reference import ReferenceGenerator

LANDED_ALT_M = 0.3          # below this height above home with no vertical speed...
LANDED_SPEED_M_S = 0.15
LANDED_TIME_S = 1.0         # ...for this long: touchdown
MAX_LAND_REF_BELOW_M = 0.5  # the land reference stops this far below home (no windup)
LAND_SLOW_ALT_M = 3.0       # above this the descent uses MPC_Z_VEL_MAX_DN, below MPC_LAND_SPEED
LAND_ALIGN_M = 0.5          # a landing descends once the reference is this close above the spot


def landed_state(flying: bool, descending: bool, taking_off: bool) -> int:
    """MAV_LANDED_STATE: on ground, landing (descending over the spot), taking off, in air."""
    if not flying:
        return LANDED_ON_GROUND
    if descending:
        return LANDED_LANDING           # moving over the spot still counts as in air
    return LANDED_TAKEOFF if taking_off else LANDED_IN_AIR


class Landing:
    """One landing at a time: ``start`` it over a spot, ``step`` it at the navigator rate."""

    def __init__(self) -> None:
        self.active = False               # in the descent of LAND, RTL or a mission NAV_LAND
        self.spot_ne = (0.0, 0.0)
        self._landed_for_s = 0.0

    def start(self, ne, ref: ReferenceGenerator, home_d: float) -> None:
        """Begin a landing at ``ne`` (north, east [m]): fly over it."""
        self.active = True
        self._landed_for_s = 0.0
        self.spot_ne = (ne[0], ne[1])
        ref.fly_to(self.target(ref.tracker.pre_pos, home_d)[0])

    def stop(self) -> None:
        self.active = False

    def target(self, pre_pos, home_d: float) -> tuple[tuple[float, float, float], bool]:
        """Over the landing spot at this height, then down; (target, over the spot)."""
        n, e = self.spot_ne
        over = math.hypot(n - pre_pos[0], e - pre_pos[1]) < LAND_ALIGN_M
        return (n, e, home_d + MAX_LAND_REF_BELOW_M if over else pre_pos[2]), over

    def step(self, est: StateEstimate, ref: ReferenceGenerator, home_d: float, dt: float) -> bool:
        """Fly the landing; True at touchdown: LANDED_TIME_S low, still and over the spot."""
        target, over = self.target(ref.tracker.pre_pos, home_d)
        ref.fly_to(target)
        height = home_d - est.pos_ned_m[2]
        if over and height < LANDED_ALT_M and abs(est.vel_ned_m_s[2]) < LANDED_SPEED_M_S:
            self._landed_for_s += dt
        else:
            self._landed_for_s = 0.0
        return self._landed_for_s >= LANDED_TIME_S

    def descending(self, pre_pos) -> bool:
        """Landing and over the spot (moving over it counts as in the air)."""
        return self.active and math.hypot(self.spot_ne[0] - pre_pos[0],
                                          self.spot_ne[1] - pre_pos[1]) < LAND_ALIGN_M

    def slow(self, home_ned, pre_pos) -> bool:
        """The last LAND_SLOW_ALT_M of a landing: descend at MPC_LAND_SPEED."""
        return self.active and home_ned is not None and home_ned[2] - pre_pos[2] < LAND_SLOW_ALT_M
