"""The mission model: what validate_mission refuses before anything is written or sent, and what
diff_missions counts as a difference."""
import math

import pytest

from gcs_tools.mission_model import M, Mission, MissionFileError, diff_missions, make_item, validate_mission
from tests.gcs_tools.mission_fixtures import short_mission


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


def test_diff_missions_sees_what_matters_and_only_that():
    a = short_mission(3)
    same = Mission([make_item(k, it.command, it.x / 1e7, it.y / 1e7, it.z,
                              (it.param1, it.param2, it.param3, it.param4), M.MAV_FRAME_GLOBAL_RELATIVE_ALT)
                    for k, it in enumerate(a.items)], home=(1.0, 2.0, 3.0))
    same.items[0].current = 1
    assert diff_missions(a, same) == []           # float/_INT frame, current, home: not differences
    other = short_mission(3)
    other.items[1].z = 6.0
    other.items[2].x += 1
    diffs = diff_missions(a, other)
    assert len(diffs) == 2 and "item 1 (NAV_WAYPOINT): z 5 != 6" in diffs[0]
    lat = a.items[2].x / 1e7
    assert f"lat {lat:.7f} != {lat + 1e-7:.7f}" in diffs[1]          # degrees, as the file has them
    other = short_mission(3)
    other.items[1].frame = M.MAV_FRAME_GLOBAL_INT
    assert "frame GLOBAL_RELATIVE_ALT_INT != GLOBAL_INT" in diff_missions(a, other)[0]
    assert diff_missions(a, short_mission(2))[0] == "count: file has 3 items, vehicle has 2"
