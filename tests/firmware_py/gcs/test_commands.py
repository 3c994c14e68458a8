"""COMMAND_LONG / COMMAND_INT as PX4 answers them, with a fake commander (the spec of each MAV_CMD)."""
import math

import pytest

from firmware_py.navigation.commander import CommandResult, NavState, Outcome
from quadsitl_common.mavlink_udp import mavlink as M
from tests.firmware_py.gcs.fakes import ORIGIN, Bench, ack, of_type

NAN = math.nan


@pytest.fixture
def b():
    return Bench()


def test_arm_with_nan_param2_is_a_normal_arm(b):
    out = b.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1.0)          # MAVSDK: p2 = NaN
    assert ack(out, M.MAV_CMD_COMPONENT_ARM_DISARM).result == M.MAV_RESULT_ACCEPTED
    assert b.commander.calls == [("arm", False)]


def test_ack_is_addressed_to_the_sender(b):
    a = ack(b.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1.0), M.MAV_CMD_COMPONENT_ARM_DISARM)
    assert (a.target_system, a.target_component) == (255, 190)


def test_refused_arm_says_why_in_a_statustext(b):
    b.commander.results["arm"] = CommandResult(Outcome.DENIED, "Preflight Fail: no GPS fix, home not set")
    out = b.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1.0)
    assert ack(out, M.MAV_CMD_COMPONENT_ARM_DISARM).result == M.MAV_RESULT_DENIED
    assert [t.text for t in of_type(out, "STATUSTEXT")] == ["Preflight Fail: no GPS fix, home not set"]


def test_a_reason_the_commander_already_announced_is_not_repeated(b):
    why = "Disarming denied: not landed"
    b.commander.results["disarm"] = CommandResult(Outcome.DENIED, why)
    b.gcs.statustext(4, why)                                        # the commander's notify
    out = b.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 0.0)
    assert [t.text for t in of_type(out, "STATUSTEXT")] == [why]


def test_force_disarm_with_21196(b):
    b.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 0.0, 21196.0)
    assert b.commander.calls == [("disarm", True)]


def test_arm_param1_not_0_or_1_is_denied(b):
    assert ack(b.command(M.MAV_CMD_COMPONENT_ARM_DISARM, NAN), 400).result == M.MAV_RESULT_DENIED
    assert b.commander.calls == []


def test_takeoff_with_nan_altitude_uses_mis_takeoff_alt(b):
    out = b.command(M.MAV_CMD_NAV_TAKEOFF)                         # MAVSDK: all params NaN
    assert ack(out, M.MAV_CMD_NAV_TAKEOFF).result == M.MAV_RESULT_ACCEPTED
    assert b.commander.calls == [("takeoff", None)]


def test_takeoff_altitude_is_amsl_in_command_long(b):
    b.command(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, NAN, NAN, NAN, ORIGIN[2] + 5.0)
    assert b.commander.calls == [("takeoff", pytest.approx(5.0))]


def test_takeoff_in_a_relative_frame_of_command_int(b):
    b.command_int(M.MAV_CMD_NAV_TAKEOFF, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 0, 0, 0, NAN, 0, 0, 4.0)
    assert b.commander.calls == [("takeoff", 4.0)]


@pytest.mark.parametrize("command, call", [(M.MAV_CMD_NAV_LAND, "land"),
                                           (M.MAV_CMD_NAV_RETURN_TO_LAUNCH, "rtl")])
def test_land_and_return_to_launch(b, command, call):
    assert ack(b.command(command), command).result == M.MAV_RESULT_ACCEPTED
    assert b.commander.calls == [(call,)]


def test_unknown_command_is_unsupported(b):
    assert ack(b.command(31999), 31999).result == M.MAV_RESULT_UNSUPPORTED


def test_a_duplicate_within_one_second_is_re_acked_without_re_executing(b):
    b.command(M.MAV_CMD_NAV_TAKEOFF)
    again = b.command(M.MAV_CMD_NAV_TAKEOFF)                        # same command, same confirmation
    assert ack(again, M.MAV_CMD_NAV_TAKEOFF).result == M.MAV_RESULT_ACCEPTED
    assert b.commander.calls == [("takeoff", None)]
    b.tick(1_000_000)
    b.command(M.MAV_CMD_NAV_TAKEOFF)                               # a second later: a new command
    assert b.commander.calls == [("takeoff", None)] * 2


def test_a_retransmission_with_confirmation_plus_one_is_re_acked_but_other_params_run_again(b):
    b.command(M.MAV_CMD_NAV_TAKEOFF)
    again = b.command(M.MAV_CMD_NAV_TAKEOFF, confirmation=1)          # our ack was lost: MAVSDK resends
    assert ack(again, M.MAV_CMD_NAV_TAKEOFF).result == M.MAV_RESULT_ACCEPTED
    assert len(b.commander.calls) == 1
    b.command(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, NAN, NAN, NAN, ORIGIN[2] + 5.0)
    assert len(b.commander.calls) == 2


def test_arm_disarm_arm_within_a_second_is_three_commands(b):
    """Only a repeat of the sender's very last command is a duplicate; a query in between
    (MAVSDK polls) does not make a retransmission new."""
    for p in (1.0, 0.0, 1.0):
        assert ack(b.command(M.MAV_CMD_COMPONENT_ARM_DISARM, p), 400).result == M.MAV_RESULT_ACCEPTED
    assert b.commander.calls == [("arm", False), ("disarm", False), ("arm", False)]
    b.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
    b.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1.0, confirmation=1)      # the last arm's retransmission
    assert len(b.commander.calls) == 3


def test_a_refused_command_is_evaluated_again_when_repeated(b):
    b.commander.results["arm"] = CommandResult(Outcome.DENIED, "Preflight Fail: estimator not ready")
    b.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1.0)
    del b.commander.results["arm"]
    assert ack(b.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1.0), 400).result == M.MAV_RESULT_ACCEPTED


@pytest.mark.parametrize("main, sub, nav", [(4, 3, NavState.LOITER), (4, 4, NavState.MISSION),
                                            (4, 5, NavState.RTL), (4, 6, NavState.LAND),
                                            (4, 2, NavState.TAKEOFF), (3, 0, NavState.POSCTL)])
def test_do_set_mode_px4_main_and_sub(b, main, sub, nav):
    out = b.command(M.MAV_CMD_DO_SET_MODE, 1 | 128, main, sub)      # MAVSDK adds the armed bit
    assert ack(out, M.MAV_CMD_DO_SET_MODE).result == M.MAV_RESULT_ACCEPTED
    assert b.commander.calls == [("set_mode", nav)]


def test_do_set_mode_from_mavproxy_base_flags_29(b):
    b.command(M.MAV_CMD_DO_SET_MODE, 29, 4, 3)
    assert b.commander.calls == [("set_mode", NavState.LOITER)]


@pytest.mark.parametrize("p", [(1, 5, 0), (1, 3, 1), (0, 4, 3), (NAN, NAN, NAN)])
def test_do_set_mode_of_a_mode_not_flown_here_is_unsupported(b, p):
    """ACRO, POSCTL.ORBIT, a base mode that names no mode, nothing at all."""
    assert ack(b.command(M.MAV_CMD_DO_SET_MODE, *p), M.MAV_CMD_DO_SET_MODE).result == M.MAV_RESULT_UNSUPPORTED
    assert b.commander.calls == []


def test_do_set_mode_as_px4s_commander_reads_it(b):
    b.command(M.MAV_CMD_DO_SET_MODE, 1, 4, 0)                       # AUTO without a sub mode: MISSION
    b.command(M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_AUTO_ENABLED, NAN, NAN)     # base mode only
    b.tick(1_000_000)
    b.command(M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED | M.MAV_MODE_FLAG_GUIDED_ENABLED)
    b.command(M.MAV_CMD_DO_SET_MODE, 1, 3, 2)                       # POSCTL.SLOW holds position
    assert b.commander.calls == [("set_mode", NavState.MISSION)] * 2 + [("set_mode", NavState.POSCTL)] * 2
    out = b.command(M.MAV_CMD_DO_SET_MODE, 1, 4, 9)                 # AUTO.PRECLAND
    assert ack(out, M.MAV_CMD_DO_SET_MODE).result == M.MAV_RESULT_TEMPORARILY_REJECTED
    assert "Unsupported auto mode" in [m.text for m in of_type(out, "STATUSTEXT")]


def test_the_legacy_set_mode_message_is_run_as_do_set_mode(b):
    b.send(b.client.set_mode_encode(1, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 4 << 16 | 5 << 24))
    out = b.tick()
    assert b.commander.calls == [("set_mode", NavState.RTL)]
    assert ack(out, M.MAV_CMD_DO_SET_MODE).result == M.MAV_RESULT_ACCEPTED
    b.send(b.client.set_mode_encode(7, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 4 << 16 | 6 << 24))   # another vehicle
    b.tick()
    assert b.commander.calls == [("set_mode", NavState.RTL)]


def test_do_set_mode_refused_by_the_commander_is_denied(b):
    b.commander.results["set_mode"] = CommandResult(Outcome.DENIED, "Mission denied: no mission")
    assert ack(b.command(M.MAV_CMD_DO_SET_MODE, 1, 4, 4), 176).result == M.MAV_RESULT_DENIED


def test_mission_start_from_the_first_item_or_a_given_one(b):
    b.command(M.MAV_CMD_MISSION_START, 0, 0)
    b.command(M.MAV_CMD_MISSION_START, 3, 0)
    assert b.commander.calls == [("mission_start", None), ("mission_start", 3)]


def test_do_set_mission_current(b):
    assert ack(b.command(M.MAV_CMD_DO_SET_MISSION_CURRENT, 2), 224).result == M.MAV_RESULT_ACCEPTED
    assert b.commander.calls == [("set_mission_current", 2, False)]
    b.command(M.MAV_CMD_DO_SET_MISSION_CURRENT, 1, 1)              # param2 1: reset the mission too
    assert b.commander.calls[-1] == ("set_mission_current", 1, True)


def test_do_change_speed(b):
    b.command(M.MAV_CMD_DO_CHANGE_SPEED, 1, 2.5, -1, 0)            # MAVSDK set_current_speed
    b.command(M.MAV_CMD_DO_CHANGE_SPEED, 1, -2, -1, 0)             # back to the default
    assert b.commander.calls == [("change_speed", 2.5), ("change_speed", 4.0)]
    assert ack(b.command(M.MAV_CMD_DO_CHANGE_SPEED, 1, -1), 178).result == M.MAV_RESULT_ACCEPTED
    assert ack(b.command(M.MAV_CMD_DO_CHANGE_SPEED, 1, NAN), 178).result == M.MAV_RESULT_DENIED
    assert len(b.commander.calls) == 2


def test_do_reposition_command_int_global_amsl(b):
    out = b.command_int(M.MAV_CMD_DO_REPOSITION, M.MAV_FRAME_GLOBAL_INT, -1, 1, 0, 0.5,
                        -157938000, -478827000, 1180.0)
    assert ack(out, M.MAV_CMD_DO_REPOSITION).result == M.MAV_RESULT_ACCEPTED
    (name, lat, lon, alt, yaw), = b.commander.calls
    assert (name, lat, lon, alt, yaw) == ("reposition", pytest.approx(-15.7938), pytest.approx(-47.8827),
                                          1180.0, 0.5)


def test_do_reposition_relative_altitude_and_unset_fields_keep_current(b):
    b.command_int(M.MAV_CMD_DO_REPOSITION, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, -1, 1, 0, NAN,
                  2**31 - 1, 2**31 - 1, 10.0)
    (_, lat, lon, alt, yaw), = b.commander.calls
    assert (lat, lon) == b.view.geodetic()[:2]
    assert alt == pytest.approx(ORIGIN[2] + 10.0) and math.isnan(yaw)


def test_reboot_is_acked_then_requested_from_the_main_loop(b):
    assert ack(b.command(M.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 1), 246).result == M.MAV_RESULT_ACCEPTED
    assert b.gcs.reboot_requested


def test_reboot_refused_while_armed_and_shutdown_unsupported(b):
    b.commander.armed = True
    assert ack(b.command(M.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 1), 246).result == M.MAV_RESULT_DENIED
    assert ack(b.command(M.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 2), 246).result == M.MAV_RESULT_UNSUPPORTED
    assert not b.gcs.reboot_requested


def test_command_int_and_command_long_reach_the_same_command(b):
    b.command_int(M.MAV_CMD_NAV_LAND, M.MAV_FRAME_GLOBAL_INT, 0, 0, 0, NAN, 0, 0, NAN)
    b.tick(1_000_000)                               # past the duplicate window
    b.command(M.MAV_CMD_NAV_LAND, confirmation=5)
    assert b.commander.calls == [("land",), ("land",)]


def test_land_start_and_trigger_distance_reach_the_commander(b):
    assert ack(b.command(M.MAV_CMD_DO_LAND_START), 189).result == M.MAV_RESULT_ACCEPTED
    assert ack(b.command(M.MAV_CMD_DO_SET_CAM_TRIGG_DIST, -1), 206).result == M.MAV_RESULT_DENIED
    assert ack(b.command(M.MAV_CMD_DO_SET_CAM_TRIGG_DIST, 5.0), 206).result == M.MAV_RESULT_ACCEPTED
    assert b.commander.calls == [("land_start",), ("set_trigger_distance", 5.0)]


def test_image_capture_commands_reach_the_navigator(b):
    assert ack(b.command(M.MAV_CMD_IMAGE_START_CAPTURE, 0, 2.0, 10), 2000).result == M.MAV_RESULT_ACCEPTED
    assert ack(b.command(M.MAV_CMD_IMAGE_STOP_CAPTURE), 2001).result == M.MAV_RESULT_ACCEPTED
    assert b.commander.calls == [("start_capture", 2.0, 10), ("stop_capture",)]


def test_autopilot_capabilities_are_answered_also_when_asked_of_another_component(b):
    out = b.command(M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 1, target=(1, 7))
    assert ack(out, M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES).result == M.MAV_RESULT_ACCEPTED
    assert of_type(out, "AUTOPILOT_VERSION")
