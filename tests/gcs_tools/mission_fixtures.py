"""Shared fixtures of the mission file tests: the data folder, the items compared field by
field, WPL text built from rows, and a mission whose values are hard to print exactly."""
import math
from pathlib import Path

import pytest

from gcs_tools.mission_files import read_mission
from gcs_tools.mission_model import M, Mission, MissionFileError, make_item

DATA = Path(__file__).parent / "data" / "missions"
HOME = (-15.7939, -47.8828, 1172.0)


def fields(item):
    """An item's mission content, NaN made comparable."""
    vals = (item.param1, item.param2, item.param3, item.param4, item.z)
    return (item.seq, item.frame, item.command, item.autocontinue, item.x, item.y,
            *("nan" if v != v else v for v in vals))


def write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return path


WPL_HEAD = "QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t-15.7939\t-47.8828\t1172\t1\n"


def wpl(*rows):
    return WPL_HEAD + "".join("\t".join(str(v) for v in row) + "\n" for row in rows)


def error_of(path, **kw) -> str:
    with pytest.raises(MissionFileError) as exc:
        read_mission(path, **kw)
    return str(exc.value)


def odd_mission():
    """Values that are hard to print exactly: float32 altitudes and params, NaN, a jump, all frames."""
    items = [make_item(0, M.MAV_CMD_NAV_TAKEOFF, -15.7939001, -47.8828009, 5.123456789, (0, 0, 0, math.nan)),
             make_item(1, M.MAV_CMD_NAV_WAYPOINT, 89.9999999, -179.9999999, 0.1, (0.3, 1.7, 0, 359.9),
                       frame=M.MAV_FRAME_GLOBAL_RELATIVE_ALT),
             make_item(2, M.MAV_CMD_NAV_WAYPOINT, -15.79, -47.88, 1180.25, frame=M.MAV_FRAME_GLOBAL_INT),
             make_item(3, M.MAV_CMD_NAV_WAYPOINT, 12.3456, -7.0001, -3.3, frame=M.MAV_FRAME_LOCAL_NED),
             make_item(4, M.MAV_CMD_DO_CHANGE_SPEED, 0, 0, 0, (1, 2.7, -1, 0), frame=M.MAV_FRAME_MISSION),
             make_item(5, M.MAV_CMD_DO_JUMP, 0, 0, 0, (1, 2, 0, 0), frame=M.MAV_FRAME_MISSION, autocontinue=0),
             make_item(6, M.MAV_CMD_NAV_RETURN_TO_LAUNCH, 0, 0, 0, frame=M.MAV_FRAME_MISSION)]
    return Mission(items, (-15.7939123, -47.8828456, 1172.078))


def short_mission(n=3):
    """Take-off and n - 1 waypoints north of the default home, no planned home."""
    items = [make_item(0, M.MAV_CMD_NAV_TAKEOFF, -15.7939, -47.8828, 5, (0, 0, 0, math.nan))]
    items += [make_item(k, M.MAV_CMD_NAV_WAYPOINT, -15.7939 + 1e-4 * k, -47.8828, 5) for k in range(1, n)]
    return Mission(items, None)
