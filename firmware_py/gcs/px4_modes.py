"""PX4's custom_mode encoding (px4_custom_mode.h): custom_mode = main << 16 | sub << 24.

Also the mapping between the commander's navigation states and PX4 modes, both ways
(HEARTBEAT out, DO_SET_MODE in).
"""
from __future__ import annotations

from ..navigation.commander import NavState

MAIN = {"MANUAL": 1, "ALTCTL": 2, "POSCTL": 3, "AUTO": 4, "ACRO": 5, "OFFBOARD": 6, "STABILIZED": 7}
AUTO_SUB = {"READY": 1, "TAKEOFF": 2, "LOITER": 3, "MISSION": 4, "RTL": 5, "LAND": 6, "FOLLOW_TARGET": 8}
POSCTL_SUB = {"POSCTL": 0, "ORBIT": 1, "SLOW": 2}
SUB = {"AUTO": AUTO_SUB, "POSCTL": POSCTL_SUB}      # the sub-mode names of each main mode

# NavState -> (PX4 main, sub or None). IDLE on the ground reports AUTO.LOITER (Hold), as PX4
# does after boot; the circle (ORBIT) reports POSCTL.ORBIT, PX4's orbit mode.
NAV_TO_PX4: dict[NavState, tuple[str, str | None]] = {
    NavState.IDLE: ("AUTO", "LOITER"), NavState.LOITER: ("AUTO", "LOITER"),
    NavState.MISSION: ("AUTO", "MISSION"), NavState.RTL: ("AUTO", "RTL"), NavState.LAND: ("AUTO", "LAND"),
    NavState.TAKEOFF: ("AUTO", "TAKEOFF"), NavState.POSCTL: ("POSCTL", None), NavState.ALTCTL: ("ALTCTL", None),
    NavState.ORBIT: ("POSCTL", "ORBIT"), NavState.OFFBOARD: ("OFFBOARD", None),
    NavState.FOLLOW: ("AUTO", "FOLLOW_TARGET")}

# (main number, sub number) -> the NavState that flies it. POSCTL sub modes 0 (POSCTL) and
# 2 (SLOW) hold position; 1 (ORBIT) is not entered by DO_SET_MODE (PX4 starts an orbit with
# MAV_CMD_DO_ORBIT, its centre and radius; here the circle is the `circle` command). ALTCTL is
# flown by joystick (MANUAL_CONTROL) where the law can hold an attitude (navigation/manual.py).
PX4_TO_NAV: dict[tuple[int, int | None], NavState] = {
    (MAIN["AUTO"], AUTO_SUB["LOITER"]): NavState.LOITER,
    (MAIN["AUTO"], AUTO_SUB["MISSION"]): NavState.MISSION,
    (MAIN["AUTO"], AUTO_SUB["RTL"]): NavState.RTL,
    (MAIN["AUTO"], AUTO_SUB["LAND"]): NavState.LAND,
    (MAIN["AUTO"], AUTO_SUB["TAKEOFF"]): NavState.TAKEOFF,
    (MAIN["AUTO"], AUTO_SUB["FOLLOW_TARGET"]): NavState.FOLLOW,
    (MAIN["POSCTL"], None): NavState.POSCTL,
    (MAIN["ALTCTL"], 0): NavState.ALTCTL,
    (MAIN["OFFBOARD"], 0): NavState.OFFBOARD,
}


def custom_mode(main: str, sub: str | None = None) -> int:
    return (MAIN[main] << 16) | ((SUB[main][sub] if sub else 0) << 24)


def decode(custom: int) -> tuple[int, int]:
    """custom_mode -> (main, sub) numbers."""
    return (custom >> 16) & 0xFF, (custom >> 24) & 0xFF


def of_nav(nav: NavState) -> tuple[str, str | None]:
    """PX4 (main, sub) names of a navigation state."""
    return NAV_TO_PX4[nav]


def nav_state(main: int, sub: int) -> NavState | None:
    """The NavState that flies PX4 mode (main, sub) numbers; None if none does."""
    if main == MAIN["POSCTL"]:
        return PX4_TO_NAV[(main, None)] if sub in (POSCTL_SUB["POSCTL"], POSCTL_SUB["SLOW"]) else None
    return PX4_TO_NAV.get((main, sub))
