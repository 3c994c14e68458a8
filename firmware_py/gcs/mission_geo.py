"""The fence and rally sides of the mission protocol (missions.py): their item checks, the whole
fence's check, and the hand-over to navigation (PX4's MavlinkMissionManager with
MAV_MISSION_TYPE_FENCE and MAV_MISSION_TYPE_RALLY).

    fence   MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION/EXCLUSION (param1 the vertex count, one
            item per vertex, consecutive), MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION/EXCLUSION (param1
            the radius [m]); global frames; finite latitude, longitude.
    rally   MAV_CMD_NAV_RALLY_POINT in a global frame (altitude relative or AMSL).

An accepted fence becomes ``navigator.failsafes.fence`` (navigation/geofence.py, the breach
failsafe) and the rally points the RTL room's ``rally``. Each check returns the
MAV_MISSION_RESULT that says what is wrong and the reason for the STATUSTEXT.
"""
from __future__ import annotations

import math

from quadsitl_common import mission_items as mi
from quadsitl_common.mavlink_udp import mavlink as M

from ..navigation import geofence as gf
from ..storage.mission_store import MissionItem, wire_scale

FENCE, RALLY = M.MAV_MISSION_TYPE_FENCE, M.MAV_MISSION_TYPE_RALLY
LABELS = {M.MAV_MISSION_TYPE_MISSION: "Mission", FENCE: "Fence", RALLY: "Rally points"}
NAMES = {M.MAV_MISSION_TYPE_MISSION: "items", FENCE: "fence items", RALLY: "rally points"}
ALT_M = (-1000.0, 10_000.0)           # a rally altitude beyond this is a unit or sign error


def geo_item_from_message(msg, mission_type: int) -> tuple[MissionItem | None, int, str]:
    """A fence or rally MISSION_ITEM_INT (or legacy MISSION_ITEM) as a checked MissionItem."""
    allowed = gf.FENCE_COMMANDS if mission_type == FENCE else {gf.CMD_RALLY_POINT}
    if msg.frame not in mi.GLOBAL_FRAMES:
        return None, M.MAV_MISSION_UNSUPPORTED_FRAME, f"frame {msg.frame} not supported (a global frame)"
    if msg.command not in allowed:
        return None, M.MAV_MISSION_UNSUPPORTED, f"command {msg.command} is not a " \
                                                f"{'fence item' if mission_type == FENCE else 'rally point'}"
    is_int = msg.get_type() == "MISSION_ITEM_INT"
    scale = wire_scale(msg.frame)
    x, y = (msg.x * scale, msg.y * scale) if is_int else (float(msg.x), float(msg.y))
    if not (math.isfinite(x) and abs(x) <= 90.0):
        return None, M.MAV_MISSION_INVALID_PARAM5_X, f"latitude {x:g} outside +-90"
    if not (math.isfinite(y) and abs(y) <= 180.0):
        return None, M.MAV_MISSION_INVALID_PARAM6_Y, f"longitude {y:g} outside +-180"
    p1 = msg.param1
    if msg.command in gf.POLYGON_COMMANDS and not (math.isfinite(p1) and p1 == int(p1) and p1 >= 3):
        return None, M.MAV_MISSION_INVALID_PARAM1, f"polygon of {p1:g} vertices (3 or more needed)"
    if msg.command in (gf.CMD_FENCE_CIRCLE_INCLUSION, gf.CMD_FENCE_CIRCLE_EXCLUSION) and \
            not (math.isfinite(p1) and p1 > 0.0):
        return None, M.MAV_MISSION_INVALID_PARAM1, f"circle radius {p1:g} m (must be > 0)"
    z = msg.z                         # a fence is horizontal: its altitude kept as sent, unused
    if mission_type == RALLY and not (math.isfinite(z) and ALT_M[0] <= z <= ALT_M[1]):
        return None, M.MAV_MISSION_INVALID_PARAM7, f"altitude {z:g} m outside {ALT_M[0]:g}..{ALT_M[1]:g}"
    params = (msg.param1, msg.param2, msg.param3, msg.param4)     # as sent: a download is identical
    xw, yw = (msg.x, msg.y) if is_int else (round(x / scale), round(y / scale))
    return MissionItem(msg.seq, msg.frame, msg.command, params, xw, yw, z, bool(msg.autocontinue)), \
        M.MAV_MISSION_ACCEPTED, ""


def check_geo_plan(items, mission_type: int) -> tuple[int, str]:
    """(MAV_MISSION_RESULT, reason) of a whole fence (vertex counts consistent); rally: accepted."""
    if mission_type != FENCE:
        return M.MAV_MISSION_ACCEPTED, ""
    try:
        gf.zones_from_items(items)
    except gf.FenceError as exc:
        return M.MAV_MISSION_INVALID_PARAM1, str(exc)
    return M.MAV_MISSION_ACCEPTED, ""


def hand_over(navigator, mission_type: int, items) -> None:
    """Give navigation the fence or rally points now in force (a fake navigator without the
    rooms is left alone)."""
    if mission_type == FENCE:
        failsafes = getattr(navigator, "failsafes", None)
        if failsafes is not None:
            failsafes.fence = gf.Geofence.from_items(items)
    elif mission_type == RALLY:
        # PX4 RTL reads the rally points; the commander's RTL room
        rtl = getattr(navigator, "rtl_room", None)
        if rtl is not None:
            rtl.rally = gf.rally_from_items(items)


def fence_status(navigator) -> tuple[bool, bool]:
    """(a fence with zones is loaded, the vehicle is outside it now), for SYS_STATUS's
    MAV_SYS_STATUS_GEOFENCE bits; the breach is the last in-flight test (False on the ground)."""
    failsafes = getattr(navigator, "failsafes", None)
    if failsafes is None:
        return False, False
    return failsafes.fence.loaded, failsafes.fence_breach is not None
