"""DO_ORBIT, DO_CHANGE_ALTITUDE, CONDITION_YAW, DO_SET_HOME, SET_CAMERA_MODE, DO_DIGICAM_CONTROL
as PX4 reads them (frames, NaN, refusals), with the fake commander; SYS_STATUS' geofence bits."""
import math

import pytest

from quadsitl_common.mavlink_udp import mavlink as M
from tests.firmware_py.gcs.fakes import ORIGIN, Bench, ack, of_type

NAN = math.nan
LAT, LON = -15.79, -47.88


@pytest.fixture
def b():
    return Bench()


def result(b, out, command):
    return ack(out, command).result


def test_orbit_command_int_as_mavsdk_sends_it_altitude_amsl_whatever_the_frame(b):
    out = b.command_int(M.MAV_CMD_DO_ORBIT, M.MAV_FRAME_GLOBAL_RELATIVE_ALT, 5.0, 2.0, 0.0, NAN,
                        round(LAT * 1e7), round(LON * 1e7), ORIGIN[2] + 4.0)
    assert result(b, out, M.MAV_CMD_DO_ORBIT) == M.MAV_RESULT_ACCEPTED
    (name, *args), = b.commander.calls
    assert name == "orbit" and args[:3] == [5.0, 2.0, 0.0]
    assert args[3:5] == pytest.approx([LAT, LON]) and args[5] == pytest.approx(ORIGIN[2] + 4.0)


def test_orbit_command_long_nan_centre_and_zero_centre_are_not_set(b):
    b.command(M.MAV_CMD_DO_ORBIT, -3.0, NAN, NAN, NAN, 0.0, 0.0, NAN)
    (_, radius, v, yb, lat, lon, alt), = b.commander.calls
    assert radius == -3.0 and all(math.isnan(x) for x in (v, yb, lat, lon, alt))


@pytest.mark.parametrize("frame", [M.MAV_FRAME_LOCAL_NED, M.MAV_FRAME_BODY_FRD])
def test_orbit_in_a_local_frame_is_denied_and_said(b, frame):
    out = b.command_int(M.MAV_CMD_DO_ORBIT, frame, 5.0, 1.0, 0.0, NAN, 10, 10, 5.0)
    assert result(b, out, M.MAV_CMD_DO_ORBIT) == M.MAV_RESULT_DENIED
    assert "frame" in of_type(out, "STATUSTEXT")[0].text and b.commander.calls == []


@pytest.mark.parametrize("lat, lon, alt", [(95.0, 0.0, 1000.0), (0.0, 200.0, 1000.0), (1.0, 1.0, math.inf)])
def test_orbit_centre_not_a_position_is_denied(b, lat, lon, alt):
    out = b.command(M.MAV_CMD_DO_ORBIT, 5.0, 1.0, 0.0, NAN, lat, lon, alt)
    assert result(b, out, M.MAV_CMD_DO_ORBIT) == M.MAV_RESULT_DENIED and b.commander.calls == []


def test_change_altitude_frames(b):
    b.command(M.MAV_CMD_DO_CHANGE_ALTITUDE, ORIGIN[2] + 7.0)                 # param2 NaN: AMSL
    b.tick(1_000_000)
    b.command(M.MAV_CMD_DO_CHANGE_ALTITUDE, 7.0, M.MAV_FRAME_GLOBAL_RELATIVE_ALT)
    assert b.commander.calls == [("change_altitude", pytest.approx(ORIGIN[2] + 7.0))] * 2
    out = b.command(M.MAV_CMD_DO_CHANGE_ALTITUDE, 7.0, M.MAV_FRAME_LOCAL_NED)
    assert result(b, out, M.MAV_CMD_DO_CHANGE_ALTITUDE) == M.MAV_RESULT_DENIED
    for bad in ((NAN,), (math.inf,), (5.0, 2.5)):
        b.tick(1_000_000)
        out = b.command(M.MAV_CMD_DO_CHANGE_ALTITUDE, *bad)
        assert result(b, out, M.MAV_CMD_DO_CHANGE_ALTITUDE) == M.MAV_RESULT_DENIED
    assert len(b.commander.calls) == 2


def test_condition_yaw_passes_the_four_parameters(b):
    out = b.command(M.MAV_CMD_CONDITION_YAW, 90.0, 20.0, 1.0, 0.0)
    assert result(b, out, M.MAV_CMD_CONDITION_YAW) == M.MAV_RESULT_ACCEPTED
    assert b.commander.calls == [("condition_yaw", 90.0, 20.0, 1.0, 0.0)]


def test_set_home_current_or_a_point(b):
    b.command(M.MAV_CMD_DO_SET_HOME, 1.0)
    b.tick(1_000_000)
    b.command(M.MAV_CMD_DO_SET_HOME, 0.0, NAN, NAN, NAN, LAT, LON, 1180.0)
    assert b.commander.calls[0][:2] == ("set_home", True)
    assert b.commander.calls[1] == ("set_home", False, pytest.approx(LAT), pytest.approx(LON), 1180.0)
    out = b.command(M.MAV_CMD_DO_SET_HOME, 2.0)
    assert result(b, out, M.MAV_CMD_DO_SET_HOME) == M.MAV_RESULT_DENIED and len(b.commander.calls) == 2


def test_camera_mode_accepted_for_the_three_modes_refused_otherwise(b):
    for mode in (0.0, 1.0, 2.0):
        b.tick(1_000_000)
        assert result(b, b.command(M.MAV_CMD_SET_CAMERA_MODE, 0.0, mode), M.MAV_CMD_SET_CAMERA_MODE) == \
            M.MAV_RESULT_ACCEPTED
    b.tick(1_000_000)
    assert result(b, b.command(M.MAV_CMD_SET_CAMERA_MODE, 0.0, 7.0), M.MAV_CMD_SET_CAMERA_MODE) == M.MAV_RESULT_DENIED


def test_digicam_shoot_takes_one_photo_other_fields_are_accepted(b):
    out = b.command(M.MAV_CMD_DO_DIGICAM_CONTROL, NAN, NAN, NAN, NAN, 1.0)
    assert result(b, out, M.MAV_CMD_DO_DIGICAM_CONTROL) == M.MAV_RESULT_ACCEPTED
    assert b.commander.calls == [("start_capture", 0.0, 1.0)]
    b.tick(1_000_000)
    assert result(b, b.command(M.MAV_CMD_DO_DIGICAM_CONTROL, 1.0), M.MAV_CMD_DO_DIGICAM_CONTROL) == \
        M.MAV_RESULT_ACCEPTED
    assert len(b.commander.calls) == 1


# ---------------------------------------------------------------------- SYS_STATUS geofence bits
def sys_status(b):
    b.gcs.links[0].intervals_us = {"SYS_STATUS": 1_000_000}
    (s,) = of_type(b.tick(1_000_000), "SYS_STATUS")
    return s


GF = M.MAV_SYS_STATUS_GEOFENCE


def test_no_fence_not_present_but_healthy_so_mavproxy_sees_no_breach(b):
    s = sys_status(b)
    assert not s.onboard_control_sensors_present & GF and s.onboard_control_sensors_health & GF


def test_a_fence_with_an_action_is_present_enabled_healthy_until_breached(b):
    b.params.set("GF_MAX_HOR_DIST", 2.0)
    s = sys_status(b)
    assert s.onboard_control_sensors_present & GF and s.onboard_control_sensors_enabled & GF
    assert s.onboard_control_sensors_health & GF
    b.commander.armed, b.commander.home_ned = True, (0.0, 0.0, 0.0)       # the fake estimate is 2.2 m out
    assert not sys_status(b).onboard_control_sensors_health & GF
    b.params.set("GF_ACTION", 0)                                           # no action: no fence
    assert not sys_status(b).onboard_control_sensors_present & GF


def test_an_uploaded_fence_is_present_and_its_breach_clears_the_health_bit(b):
    class Fence:
        loaded = True

    class Failsafes:
        fence, fence_breach = Fence(), None

    b.commander.failsafes = Failsafes()
    s = sys_status(b)
    assert s.onboard_control_sensors_present & GF and s.onboard_control_sensors_health & GF
    b.commander.failsafes.fence_breach = "inside the exclusion circle of fence item 0"
    assert not sys_status(b).onboard_control_sensors_health & GF
