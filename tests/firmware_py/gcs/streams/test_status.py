"""Identity and health: HEARTBEAT (PX4 modes), SYS_STATUS, EXTENDED_SYS_STATE, BATTERY_STATUS,
AUTOPILOT_VERSION."""
import pytest

from firmware_py.gcs import px4_modes
from firmware_py.gcs.streams.status import CAPABILITIES, FIRMWARE_VERSION
from firmware_py.navigation.commander import NavState
from quadsitl_common.mavlink_udp import mavlink as M
from tests.firmware_py.gcs.fakes import Bench, ack, of_type


@pytest.fixture
def b():
    return Bench()


def heartbeat(b):
    b.gcs.links[0].set_interval("HEARTBEAT", 1_000_000, now=True)
    (hb,) = of_type(b.tick(), "HEARTBEAT")
    return hb


def test_heartbeat_is_a_px4_quadrotor():
    b = Bench()
    hb = heartbeat(b)
    assert (hb.type, hb.autopilot) == (M.MAV_TYPE_QUADROTOR, M.MAV_AUTOPILOT_PX4)
    assert hb.base_mode & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert not hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
    assert hb.system_status == M.MAV_STATE_STANDBY


@pytest.mark.parametrize("nav, mode", [(NavState.IDLE, ("AUTO", "LOITER")), (NavState.LOITER, ("AUTO", "LOITER")),
                                       (NavState.MISSION, ("AUTO", "MISSION")), (NavState.RTL, ("AUTO", "RTL")),
                                       (NavState.LAND, ("AUTO", "LAND")), (NavState.TAKEOFF, ("AUTO", "TAKEOFF")),
                                       (NavState.POSCTL, ("POSCTL", None))])
def test_heartbeat_custom_mode_of_each_navigation_state(b, nav, mode):
    b.commander.nav = nav
    hb = heartbeat(b)
    assert hb.custom_mode == px4_modes.custom_mode(*mode)
    auto = bool(hb.base_mode & M.MAV_MODE_FLAG_AUTO_ENABLED)
    assert auto == (mode[0] == "AUTO")


def test_heartbeat_armed_active_and_critical_in_failsafe(b):
    b.commander.armed = True
    hb = heartbeat(b)
    assert hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED and hb.system_status == M.MAV_STATE_ACTIVE
    b.commander.failsafe = "GCS link lost"
    assert heartbeat(b).system_status == M.MAV_STATE_CRITICAL


def test_custom_mode_numbers_match_px4():
    assert px4_modes.custom_mode("AUTO", "LOITER") == 50593792
    assert px4_modes.custom_mode("AUTO", "MISSION") == 67371008
    assert px4_modes.custom_mode("POSCTL") == 196608


def test_battery_status_one_per_pack(b):
    out = b.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_BATTERY_STATUS)
    packs = of_type(out, "BATTERY_STATUS")
    assert [p.id for p in packs] == [0, 1]
    assert packs[0].battery_remaining == 80 and packs[0].current_battery == 300
    assert packs[0].voltages[:3] == [4000, 4000, 4000] and packs[0].voltages[3] == 65535   # 3 cells


def test_extended_sys_state_says_the_landed_state(b):
    out = b.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE)
    assert of_type(out, "EXTENDED_SYS_STATE")[0].landed_state == M.MAV_LANDED_STATE_ON_GROUND
    b.commander.armed, b.commander.landed = True, False
    out = b.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE, 1)
    assert of_type(out, "EXTENDED_SYS_STATE")[0].landed_state == M.MAV_LANDED_STATE_IN_AIR


def test_request_autopilot_version_says_what_it_really_supports(b):
    out = b.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION)   # MAVSDK, p2.. NaN
    assert ack(out, M.MAV_CMD_REQUEST_MESSAGE).result == M.MAV_RESULT_ACCEPTED
    (v,) = of_type(out, "AUTOPILOT_VERSION")
    assert v.capabilities == CAPABILITIES
    for cap in ("MISSION_INT", "COMMAND_INT", "PARAM_ENCODE_BYTEWISE", "MAVLINK2"):
        assert v.capabilities & getattr(M, f"MAV_PROTOCOL_CAPABILITY_{cap}")
    assert not v.capabilities & M.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
    assert not v.capabilities & M.MAV_PROTOCOL_CAPABILITY_FTP
    assert v.uid != 0
    # QGroundControl warns on a PX4 older than 1.4.1: the PX4 release emulated, our own version apart
    assert (v.flight_sw_version >> 24, (v.flight_sw_version >> 16) & 0xFF) >= (1, 4)
    assert v.middleware_sw_version >> 16 == 0x0004 and bytes(v.flight_custom_version) == b"quadsitl"
    assert [m.get_type() for m in out].index("COMMAND_ACK") < [m.get_type() for m in out].index("AUTOPILOT_VERSION")


def test_sys_status_health_has_the_prearm_bit_when_arming_would_pass(b):
    b.gcs.links[0].intervals_us = {"SYS_STATUS": 1_000_000}
    (s,) = of_type(b.tick(), "SYS_STATUS")
    prearm = M.MAV_SYS_STATUS_PREARM_CHECK
    assert s.onboard_control_sensors_present & prearm and s.onboard_control_sensors_health & prearm
    b.commander.prearm = "Preflight Fail: no GPS fix"
    (s,) = of_type(b.tick(1_000_000), "SYS_STATUS")
    assert not s.onboard_control_sensors_health & prearm


def test_sys_status_carries_task_overruns_and_real_time_tick_lateness(b):
    b.gcs.links[0].intervals_us = {"SYS_STATUS": 1_000_000}
    b.view.timing = (3, 17, 812.4)
    (s,) = of_type(b.tick(), "SYS_STATUS")
    assert (s.errors_count2, s.errors_count3, s.errors_count4) == (3, 17, 812)
    b.view.timing = (70_000, 0, 1e9)                     # clamped to the uint16 fields
    (s,) = of_type(b.tick(1_000_000), "SYS_STATUS")
    assert (s.errors_count2, s.errors_count4) == (65535, 65535)


def test_the_firmware_version_is_the_package_version():
    """AUTOPILOT_VERSION.middleware_sw_version and pyproject.toml say the same release."""
    import tomllib
    from pathlib import Path
    project = tomllib.loads((Path(__file__).parents[4] / "pyproject.toml").read_text())["project"]
    assert ".".join(map(str, FIRMWARE_VERSION)) == project["version"]
