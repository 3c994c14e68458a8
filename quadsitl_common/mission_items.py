"""The MAVLink numbers a mission item is made of (common.xml), written once for the firmware's
navigator, its mission service and the ground tools' file formats.

Plain ints, so the firmware's navigation logic reads them without importing pymavlink;
``tests/quadsitl_common/test_mission_items.py`` holds every one against pymavlink's enums.
"""
from __future__ import annotations

# MAV_FRAME
FRAME_GLOBAL = 0                  # lat/lon deg, alt m AMSL (float MISSION_ITEM, files)
FRAME_LOCAL_NED = 1               # x north, y east, z down [m] from home
FRAME_MISSION = 2                 # no position: x/y are raw param5/6
FRAME_GLOBAL_RELATIVE_ALT = 3     # alt m above home
FRAME_GLOBAL_INT = 5              # as GLOBAL, lat/lon in degE7 (MISSION_ITEM_INT)
FRAME_GLOBAL_RELATIVE_ALT_INT = 6

AMSL_FRAMES = frozenset({FRAME_GLOBAL, FRAME_GLOBAL_INT})
RELATIVE_ALT_FRAMES = frozenset({FRAME_GLOBAL_RELATIVE_ALT, FRAME_GLOBAL_RELATIVE_ALT_INT})
GLOBAL_FRAMES = AMSL_FRAMES | RELATIVE_ALT_FRAMES
INT_GLOBAL_FRAMES = frozenset({FRAME_GLOBAL_INT, FRAME_GLOBAL_RELATIVE_ALT_INT})
MISSION_FRAMES = GLOBAL_FRAMES | {FRAME_LOCAL_NED, FRAME_MISSION}
# float frames as files and MISSION_ITEM write them <-> the _INT frames of MISSION_ITEM_INT
TO_INT_FRAME = {FRAME_GLOBAL: FRAME_GLOBAL_INT, FRAME_GLOBAL_RELATIVE_ALT: FRAME_GLOBAL_RELATIVE_ALT_INT}
TO_FLOAT_FRAME = {v: k for k, v in TO_INT_FRAME.items()}

# MAV_CMD: the items the firmware's mission executor flies
CMD_NAV_WAYPOINT = 16
CMD_NAV_LOITER_UNLIM = 17
CMD_NAV_LOITER_TURNS = 18
CMD_NAV_LOITER_TIME = 19
CMD_NAV_RETURN_TO_LAUNCH = 20
CMD_NAV_LAND = 21
CMD_NAV_TAKEOFF = 22
CMD_NAV_LOITER_TO_ALT = 31
CMD_NAV_DELAY = 93
CMD_CONDITION_YAW = 115           # param1 angle deg, param2 rate, param3 direction, param4 relative
CMD_DO_JUMP = 177
CMD_DO_CHANGE_SPEED = 178
CMD_DO_SET_SERVO = 183
CMD_DO_LAND_START = 189
CMD_DO_SET_ROI_LOCATION = 195
CMD_DO_SET_ROI_NONE = 197
CMD_DO_SET_ROI = 201              # deprecated; param1 a MAV_ROI
CMD_DO_SET_CAM_TRIGG_DIST = 206
CMD_IMAGE_START_CAPTURE = 2000
CMD_IMAGE_STOP_CAPTURE = 2001

# MAV_ROI (DO_SET_ROI's param1)
ROI_NONE, ROI_LOCATION = 0, 3


def xy_counts(frame: int) -> float:
    """MISSION_ITEM_INT x/y counts per unit: 1e7 per degree (global), 1e4 per metre
    (LOCAL_NED, as PX4 sends it), 1 (MAV_FRAME_MISSION: raw param5/6)."""
    if frame == FRAME_LOCAL_NED:
        return 1e4
    if frame == FRAME_MISSION:
        return 1.0
    return 1e7
