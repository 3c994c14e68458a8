"""PX4's custom_mode encoding (px4_custom_mode.h): custom_mode = main << 16 | sub << 24."""
from __future__ import annotations

MAIN = {"MANUAL": 1, "ALTCTL": 2, "POSCTL": 3, "AUTO": 4, "ACRO": 5, "OFFBOARD": 6, "STABILIZED": 7}
AUTO_SUB = {"READY": 1, "TAKEOFF": 2, "LOITER": 3, "MISSION": 4, "RTL": 5, "LAND": 6}


def custom_mode(main: str, sub: str | None = None) -> int:
    return (MAIN[main] << 16) | ((AUTO_SUB[sub] if sub else 0) << 24)


def decode(custom: int) -> tuple[int, int]:
    """custom_mode -> (main, sub) numbers."""
    return (custom >> 16) & 0xFF, (custom >> 24) & 0xFF
