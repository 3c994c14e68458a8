"""The mission model's checks: what validate_mission refuses before anything is written or sent."""
import math

import pytest

from gcs_tools.mission_model import M, Mission, MissionFileError, make_item, validate_mission


def test_validate_mission_catches_planner_mistakes():
    items = [make_item(0, M.MAV_CMD_NAV_WAYPOINT, 10, 10, 5), make_item(2, M.MAV_CMD_NAV_WAYPOINT, 10, 10, 5)]
    with pytest.raises(MissionFileError, match="item 1: seq: 2, expected 1"):
        validate_mission(Mission(items))
    jump = [make_item(0, M.MAV_CMD_DO_JUMP, 0, 0, 0, (3, 1, 0, 0), frame=M.MAV_FRAME_MISSION)]
    with pytest.raises(MissionFileError, match=r"item 0: param1 \(DO_JUMP target\): 3 is not an item"):
        validate_mission(Mission(jump))
    jump[0].param1 = math.nan
    with pytest.raises(MissionFileError, match=r"item 0: param1 \(DO_JUMP target\): nan is not an item"):
        validate_mission(Mission(jump))
