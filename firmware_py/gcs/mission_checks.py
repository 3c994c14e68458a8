"""The upload validator: whether one mission item can be flown here, and the MAV_MISSION_RESULT
that says why not (PX4's MissionFeasibilityChecker answers some of these after upload; an item
refused here never reaches navigation).

The commands come from the navigator's table (``navigation.mission_commands.COMMANDS``): one list
of what the firmware flies. The frames and the plausibility limits are the protocol's side. Pure
functions of one item; the mission service (missions.py) calls them as items arrive and on the
mission read from the store at boot.
"""
from __future__ import annotations

import math

from quadsitl_common import mission_items as mi
from quadsitl_common.mavlink_udp import mavlink as M

from ..navigation.mission_commands import COMMANDS, POSITION_COMMANDS
from ..storage.mission_store import MissionItem, wire_scale

# what the navigator flies: its table (navigation/mission_commands.py), one list for both
SUPPORTED_COMMANDS = frozenset(COMMANDS)
LOCATED_COMMANDS = POSITION_COMMANDS | {mi.CMD_DO_SET_ROI_LOCATION}
ROI_MODES = {mi.ROI_NONE, mi.ROI_LOCATION}      # DO_SET_ROI param1 (WPNEXT, WPINDEX, TARGET: not here)
SUPPORTED_FRAMES = mi.MISSION_FRAMES
# plausibility limits [m]; beyond them an altitude or offset is a unit or sign error, not a plan
ALT_RELATIVE_M = (-1000.0, 10_000.0)
ALT_AMSL_M = (-500.0, 10_000.0)       # the Dead Sea shore is at -430 m
LOCAL_XY_MAX_M = 100_000.0
LOCAL_DOWN_M = (-10_000.0, 1000.0)    # z is down: 10 km up to 1 km below home


def check_item(frame: int, command: int, params, x: float, y: float, z: float,
               count: int) -> tuple[int, str]:
    """(MAV_MISSION_RESULT, reason) for one item; x, y in degrees (global) or metres (local)."""
    if frame not in SUPPORTED_FRAMES:
        return M.MAV_MISSION_UNSUPPORTED_FRAME, f"frame {frame} not supported"
    if command not in SUPPORTED_COMMANDS:
        return M.MAV_MISSION_UNSUPPORTED, f"command {command} not supported"
    if command == M.MAV_CMD_DO_JUMP:
        target = params[0]
        if not (math.isfinite(target) and target == int(target) and 0 <= target < count):
            return M.MAV_MISSION_INVALID_PARAM1, f"jump target {target} not in 0..{count - 1}"
    if command == M.MAV_CMD_NAV_DELAY and not (math.isfinite(params[0]) and params[0] >= 0):
        return M.MAV_MISSION_INVALID_PARAM1, f"delay {params[0]:g} s: a time of day is not supported"
    if command == M.MAV_CMD_DO_SET_ROI and params[0] not in ROI_MODES:
        return M.MAV_MISSION_INVALID_PARAM1, f"ROI mode {params[0]:g} not supported (0 none, 3 location)"
    if command == M.MAV_CMD_IMAGE_START_CAPTURE and not all(math.isfinite(v) and v >= 0 for v in params[1:3]):
        return M.MAV_MISSION_INVALID_PARAM2, f"capture interval {params[1]:g} s, count {params[2]:g}"
    located = command in LOCATED_COMMANDS or (command == M.MAV_CMD_DO_SET_ROI and params[0] == M.MAV_ROI_LOCATION)
    if not located:
        return M.MAV_MISSION_ACCEPTED, ""
    if frame == M.MAV_FRAME_MISSION:
        return M.MAV_MISSION_UNSUPPORTED_FRAME, f"command {command} needs a position frame"
    if frame == M.MAV_FRAME_LOCAL_NED:
        x_ok = y_ok = LOCAL_XY_MAX_M
        z_lim = LOCAL_DOWN_M
        names = ("north", "east", "down")
    else:
        x_ok, y_ok = 90.0, 180.0
        z_lim = ALT_RELATIVE_M if frame in mi.RELATIVE_ALT_FRAMES else ALT_AMSL_M
        names = ("latitude", "longitude", "altitude")
    if not (math.isfinite(x) and abs(x) <= x_ok):
        return M.MAV_MISSION_INVALID_PARAM5_X, f"{names[0]} {x:g} outside +-{x_ok:g}"
    if not (math.isfinite(y) and abs(y) <= y_ok):
        return M.MAV_MISSION_INVALID_PARAM6_Y, f"{names[1]} {y:g} outside +-{y_ok:g}"
    if not (math.isfinite(z) and z_lim[0] <= z <= z_lim[1]):
        return M.MAV_MISSION_INVALID_PARAM7, f"{names[2]} {z:g} m outside {z_lim[0]:g}..{z_lim[1]:g}"
    return M.MAV_MISSION_ACCEPTED, ""


def item_from_message(msg, count: int) -> tuple[MissionItem | None, int, str]:
    """A MISSION_ITEM_INT (or legacy float MISSION_ITEM) as a checked MissionItem."""
    is_int = msg.get_type() == "MISSION_ITEM_INT"
    scale = wire_scale(msg.frame)
    x, y = (msg.x * scale, msg.y * scale) if is_int else (float(msg.x), float(msg.y))
    params = (msg.param1, msg.param2, msg.param3, msg.param4)
    code, reason = check_item(msg.frame, msg.command, params, x, y, msg.z, count)
    if code != M.MAV_MISSION_ACCEPTED:
        return None, code, reason
    if is_int:
        xw, yw = msg.x, msg.y
    else:                  # unused coordinates of a non-position command may be NaN: store 0
        xw, yw = (round(v / scale) if math.isfinite(v) else 0 for v in (x, y))
    return MissionItem(msg.seq, msg.frame, msg.command, params, xw, yw, msg.z, bool(msg.autocontinue)), \
        code, ""
