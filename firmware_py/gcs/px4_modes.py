"""PX4's custom_mode encoding (px4_custom_mode.h): custom_mode = main << 16 | sub << 24.

Also the mapping between the commander's navigation states and PX4 modes, both ways
(HEARTBEAT out, DO_SET_MODE in). States are matched by name, so a commander that has
not (yet) got a state simply never reports or accepts that mode.
"""
from __future__ import annotations

MAIN = {"MANUAL": 1, "ALTCTL": 2, "POSCTL": 3, "AUTO": 4, "ACRO": 5, "OFFBOARD": 6, "STABILIZED": 7}
AUTO_SUB = {"READY": 1, "TAKEOFF": 2, "LOITER": 3, "MISSION": 4, "RTL": 5, "LAND": 6}

# NavState name -> (PX4 main, AUTO sub or None). IDLE on the ground reports AUTO.LOITER (Hold), as
# PX4 does after boot; HOLD is the commander's older name for LOITER.
NAV_TO_PX4: dict[str, tuple[str, str | None]] = {
    "IDLE": ("AUTO", "LOITER"), "LOITER": ("AUTO", "LOITER"), "HOLD": ("AUTO", "LOITER"),
    "MISSION": ("AUTO", "MISSION"), "RTL": ("AUTO", "RTL"), "LAND": ("AUTO", "LAND"),
    "TAKEOFF": ("AUTO", "TAKEOFF"), "POSCTL": ("POSCTL", None), "ALTCTL": ("ALTCTL", None)}

# (main number, sub number) -> NavState names to try, first found wins. POSCTL sub modes 0
# (POSCTL) and 2 (SLOW) hold position; 1 (ORBIT) is not flown here.
PX4_TO_NAV: dict[tuple[int, int | None], tuple[str, ...]] = {
    (MAIN["AUTO"], AUTO_SUB["LOITER"]): ("LOITER", "HOLD"),
    (MAIN["AUTO"], AUTO_SUB["MISSION"]): ("MISSION",),
    (MAIN["AUTO"], AUTO_SUB["RTL"]): ("RTL",),
    (MAIN["AUTO"], AUTO_SUB["LAND"]): ("LAND",),
    (MAIN["AUTO"], AUTO_SUB["TAKEOFF"]): ("TAKEOFF",),
    (MAIN["POSCTL"], None): ("POSCTL",),
}


def custom_mode(main: str, sub: str | None = None) -> int:
    return (MAIN[main] << 16) | ((AUTO_SUB[sub] if sub else 0) << 24)


def decode(custom: int) -> tuple[int, int]:
    """custom_mode -> (main, sub) numbers."""
    return (custom >> 16) & 0xFF, (custom >> 24) & 0xFF


def of_nav(nav_name: str) -> tuple[str, str | None]:
    """PX4 (main, sub) names of a navigation state name (unknown states report AUTO.LOITER)."""
    return NAV_TO_PX4.get(nav_name, ("AUTO", "LOITER"))


def nav_names(main: int, sub: int) -> tuple[str, ...]:
    """NavState names that implement PX4 mode (main, sub) numbers; () if none does."""
    if main == MAIN["POSCTL"]:
        return PX4_TO_NAV[(main, None)] if sub in (0, 2) else ()
    return PX4_TO_NAV.get((main, sub), ())
