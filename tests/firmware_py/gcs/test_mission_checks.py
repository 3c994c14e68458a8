"""The upload validator on its own (gcs/mission_checks.py): one item in, a MAV_MISSION_RESULT and a reason out."""
import math

from firmware_py.gcs.mission_checks import check_item
from quadsitl_common import mission_items as mi
from quadsitl_common.mavlink_udp import mavlink as M

NAN4 = (0.0, 0.0, 0.0, math.nan)


def test_a_waypoint_above_home_is_accepted_and_one_with_swapped_lat_lon_out_of_range_is_not():
    ok = check_item(mi.FRAME_GLOBAL_RELATIVE_ALT_INT, mi.CMD_NAV_WAYPOINT, NAN4, -15.79, -47.88, 10.0, 1)
    assert ok == (M.MAV_MISSION_ACCEPTED, "")
    code, reason = check_item(mi.FRAME_GLOBAL_RELATIVE_ALT_INT, mi.CMD_NAV_WAYPOINT, NAN4, -147.88, -15.79, 10.0, 1)
    assert code == M.MAV_MISSION_INVALID_PARAM5_X and reason == "latitude -147.88 outside +-90"


def test_a_command_the_navigator_does_not_fly_is_unsupported_naming_it():
    assert check_item(mi.FRAME_MISSION, 31337, NAN4, 0.0, 0.0, 0.0, 1) == \
        (M.MAV_MISSION_UNSUPPORTED, "command 31337 not supported")


def test_a_do_item_needs_no_position_but_a_jump_needs_a_target_in_the_mission():
    assert check_item(mi.FRAME_MISSION, mi.CMD_DO_CHANGE_SPEED, (1, 3.0, -1, 0), math.nan, math.nan, 0.0, 2)[0] == \
        M.MAV_MISSION_ACCEPTED
    assert check_item(mi.FRAME_MISSION, mi.CMD_DO_JUMP, (5, 1, 0, 0), 0.0, 0.0, 0.0, 2)[0] == \
        M.MAV_MISSION_INVALID_PARAM1
