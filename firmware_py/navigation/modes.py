"""The words of navigation that the GCS services share: the navigation states (PX4's nav_state,
mapped to PX4 modes in gcs/px4_modes.py), the outcome of a command (MAV_RESULT-like, with a
reason), and MAV_LANDED_STATE. Values only: no room's state lives here.
"""
from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

# MAV_LANDED_STATE
LANDED_ON_GROUND, LANDED_IN_AIR, LANDED_TAKEOFF, LANDED_LANDING = 1, 2, 3, 4


class NavState(Enum):
    IDLE = "idle"               # on the ground (armed or not)
    TAKEOFF = "takeoff"         # AUTO.TAKEOFF
    LOITER = "loiter"           # AUTO.LOITER (PX4 "Hold")
    MISSION = "mission"         # AUTO.MISSION
    RTL = "rtl"                 # AUTO.RTL
    LAND = "land"               # AUTO.LAND
    POSCTL = "posctl"           # POSCTL: without sticks it holds position, like LOITER
    ORBIT = "orbit"             # POSCTL sub-mode Orbit: seed 000's test circle (navigation/circle.py)
    ALTCTL = "altctl"           # ALTCTL: a programmed attitude held, altitude held (seed 001 sec. 6.2)
    OFFBOARD = "offboard"       # OFFBOARD: a companion computer's setpoints (navigation/offboard.py)
    FOLLOW = "follow"           # AUTO.FOLLOW_TARGET: beside a moving target (navigation/follow.py)


class Outcome(Enum):
    ACCEPTED = 0
    TEMPORARILY_REJECTED = 1
    DENIED = 2
    FAILED = 4
    IN_PROGRESS = 5


@dataclass
class CommandResult:
    outcome: Outcome
    reason: str = ""
