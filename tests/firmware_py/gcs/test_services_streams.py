"""Identity, telemetry streams, REQUEST_MESSAGE / SET_MESSAGE_INTERVAL, PING, TIMESYNC and MAVFTP."""
import math

import pytest

from firmware_py.gcs import px4_modes
from firmware_py.gcs.services import CAPABILITIES, DEFAULT_STREAMS, FTP_HEADER
from firmware_py.navigation.commander import NavState
from quadsitl_common.mavlink_udp import mavlink as M, parse_datagram
from tests.firmware_py.gcs.test_services_fakes import ORIGIN, Bench, ack, of_type



@pytest.fixture
def b():
    return Bench()


def heartbeat(b):
    b.gcs.links[0].intervals_us = {"HEARTBEAT": 1_000_000}
    b.gcs.links[0].next_due_us = {}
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


def test_default_streams_on_every_link_at_their_rates():
    b = Bench(streams=True)
    counts = {}
    for _ in range(400):                               # one second
        for m in b.tick():
            counts[m.get_type()] = counts.get(m.get_type(), 0) + 1
    for name, hz in DEFAULT_STREAMS.items():
        per_msg = 2 if name == "BATTERY_STATUS" else 1            # one per pack
        assert counts.get(name, 0) == pytest.approx(max(hz, 1.0) * per_msg, abs=1), name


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


def test_gps_raw_int_from_the_last_fix(b):
    (g,) = of_type(b.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_GPS_RAW_INT), "GPS_RAW_INT")
    assert (g.fix_type, g.lat, g.lon, g.alt, g.satellites_visible) == (3, -157939100, -478828100, 1175000, 12)
    assert (g.eph, g.epv, g.vel, g.cog) == (80, 120, 100, 9000)


def test_gps_raw_int_is_skipped_without_a_fix(b):
    b.view.last_gps = None
    out = b.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_GPS_RAW_INT)
    assert ack(out, 512).result == M.MAV_RESULT_DENIED and not of_type(out, "GPS_RAW_INT")


def test_attitude_quaternion_matches_the_euler_angles(b):
    (q,) = of_type(b.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION),
                   "ATTITUDE_QUATERNION")
    w, x, y, z = q.q1, q.q2, q.q3, q.q4
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(2 * (w * y - z * x))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    assert (roll, pitch, yaw) == pytest.approx((0.1, -0.05, 0.5), abs=1e-6)


def test_vfr_hud_and_estimator_status(b):
    (h,) = of_type(b.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_VFR_HUD), "VFR_HUD")
    assert (h.groundspeed, h.throttle, h.climb) == (pytest.approx(0.5), 50, pytest.approx(0.2))
    assert h.alt == pytest.approx(ORIGIN[2] + 3.0)
    (e,) = of_type(b.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_ESTIMATOR_STATUS), "ESTIMATOR_STATUS")
    assert e.flags & M.ESTIMATOR_ATTITUDE and e.flags & M.ESTIMATOR_POS_HORIZ_ABS
    assert (e.vel_ratio, e.pos_horiz_ratio) == pytest.approx((0.25, 0.5))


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


def test_request_autopilot_capabilities_520(b):
    out = b.command(M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 1)
    assert ack(out, 520).result == M.MAV_RESULT_ACCEPTED and of_type(out, "AUTOPILOT_VERSION")


def test_home_position_on_request_once_home_is_known(b):
    b.view.estimate = None
    out = b.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_HOME_POSITION)
    assert ack(out, 512).result == M.MAV_RESULT_DENIED and not of_type(out, "HOME_POSITION")
    b.commander.home_geodetic = (-15.79, -47.88, 1172.5)
    b.commander.home_ned = (0.0, 0.0, -0.5)
    out = b.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_HOME_POSITION)
    h = of_type(out, "HOME_POSITION")[-1]          # the answer (home also changed: broadcast too)
    assert (h.latitude, h.longitude, h.altitude, h.z) == (-157900000, -478800000, 1172500, -0.5)


def test_home_before_arming_is_the_estimator_origin(b):
    out = b.command(M.MAV_CMD_GET_HOME_POSITION)              # MAVProxy's 410
    (h,) = of_type(out, "HOME_POSITION")
    assert (h.latitude, h.longitude, h.altitude) == (-157939000, -478828000, 1172000)


def test_home_position_broadcast_when_it_changes_and_every_two_seconds(b):
    b.gcs._next_home_us = 0
    assert len(of_type(b.tick(), "HOME_POSITION")) == 1
    assert of_type(b.tick(100_000), "HOME_POSITION") == []
    b.commander.home_geodetic, b.commander.home_ned = (-15.79, -47.88, 1173.0), (0.0, 0.0, -1.0)
    assert len(of_type(b.tick(100_000), "HOME_POSITION")) == 1          # changed: within 0.1 s
    assert len(of_type(b.tick(2_000_000), "HOME_POSITION")) == 1        # and at a low rate


def test_request_of_a_message_we_cannot_build_is_denied_as_px4_does(b):
    out = b.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_CAMERA_INFORMATION)
    assert ack(out, 512).result == M.MAV_RESULT_DENIED
    assert ack(b.command(M.MAV_CMD_REQUEST_MESSAGE, 1e20), 512).result == M.MAV_RESULT_DENIED


def test_autopilot_capabilities_are_answered_also_when_asked_of_another_component(b):
    out = b.command(M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 1, target=(1, 7))
    assert ack(out, M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES).result == M.MAV_RESULT_ACCEPTED
    assert of_type(out, "AUTOPILOT_VERSION")


def test_request_message_interval_answers_for_the_message_in_param2(b):
    b.gcs.links[0].intervals_us = dict(b.gcs.default_intervals())
    out = b.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE)
    assert ack(out, 512).result == M.MAV_RESULT_ACCEPTED
    m = of_type(out, "MESSAGE_INTERVAL")[0]
    assert (m.message_id, m.interval_us) == (M.MAVLINK_MSG_ID_ATTITUDE, 50_000)


def test_set_message_interval_changes_the_rate_on_that_link_only(b):
    b.gcs.links[0].intervals_us = dict(b.gcs.default_intervals())
    b.gcs.links[1].intervals_us = dict(b.gcs.default_intervals())
    out = b.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE, 100_000)
    assert ack(out, 511).result == M.MAV_RESULT_ACCEPTED
    n = {0: 0, 1: 0}
    for _ in range(400):
        b.tick()
        for i in (0, 1):
            n[i] += len(of_type([m for d in b.links[i].sent for m in parse_datagram(b.rx, d)[0]],
                                "EXTENDED_SYS_STATE"))
    assert n[0] == pytest.approx(10, abs=1) and n[1] == pytest.approx(1, abs=1)


def test_set_message_interval_minus_one_disables_and_zero_restores(b):
    ls = b.gcs.links[0]
    ls.intervals_us = dict(b.gcs.default_intervals())
    b.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, -1)
    assert all(not of_type(b.tick(), "ATTITUDE") for _ in range(100))
    b.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, 0)
    assert ls.intervals_us["ATTITUDE"] == 50_000


def test_set_message_interval_can_stream_home_position(b):
    b.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_HOME_POSITION, 500_000)
    seen = sum(len(of_type(b.tick(), "HOME_POSITION")) for _ in range(400))
    assert seen == pytest.approx(2, abs=1)


def test_set_message_interval_of_an_unknown_message_fails_as_px4_does(b):
    out = b.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_CAMERA_INFORMATION, 1e6)
    assert ack(out, 511).result == M.MAV_RESULT_FAILED


def test_the_heartbeat_cannot_be_switched_off(b):
    """PX4 refuses (set_message_interval returns an error for HEARTBEAT): a script that turned it
    off would make every ground station think the vehicle gone."""
    b.gcs.links[0].intervals_us = dict(b.gcs.default_intervals())
    out = b.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_HEARTBEAT, -1)
    assert ack(out, 511).result == M.MAV_RESULT_FAILED
    assert sum(len(of_type(b.tick(), "HEARTBEAT")) for _ in range(800)) == 2       # 2 s at 400 Hz


def test_a_huge_interval_is_kept_within_what_message_interval_can_report(b):
    b.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, 1e12)
    out = b.command(M.MAV_CMD_GET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE)
    assert of_type(out, "MESSAGE_INTERVAL")[0].interval_us == 2**31 - 1


def test_any_negative_interval_is_off(b):
    ls = b.gcs.links[0]
    ls.intervals_us = dict(b.gcs.default_intervals())
    assert ack(b.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, -2), 511).result \
        == M.MAV_RESULT_ACCEPTED
    assert ls.intervals_us["ATTITUDE"] == -1


def test_get_message_interval_of_home_position_is_its_broadcast_period(b):
    out = b.command(M.MAV_CMD_GET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_HOME_POSITION)
    assert of_type(out, "MESSAGE_INTERVAL")[0].interval_us == 2_000_000
    assert ack(b.command(M.MAV_CMD_GET_MESSAGE_INTERVAL, 1e20), 510).result == M.MAV_RESULT_DENIED


def test_get_message_interval(b):
    b.gcs.links[0].intervals_us = dict(b.gcs.default_intervals())
    out = b.command(M.MAV_CMD_GET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE)
    assert ack(out, 510).result == M.MAV_RESULT_ACCEPTED
    assert of_type(out, "MESSAGE_INTERVAL")[0].interval_us == 50_000
    out = b.command(M.MAV_CMD_GET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_HIL_STATE_QUATERNION)
    assert of_type(out, "MESSAGE_INTERVAL")[0].interval_us == -1            # not streamed
    out = b.command(M.MAV_CMD_GET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_CAMERA_INFORMATION)
    assert of_type(out, "MESSAGE_INTERVAL")[0].interval_us == 0             # not available


def test_ping_request_is_answered_to_the_sender(b):
    b.send(b.client.ping_encode(123456, 7, 0, 0))
    (p,) = of_type(b.tick(), "PING")
    assert (p.time_usec, p.seq, p.target_system, p.target_component) == (123456, 7, 255, 190)


def test_timesync_request_answered_with_sim_time_in_ns(b):
    b.send(b.client.timesync_encode(0, 42))
    (t,) = of_type(b.tick(), "TIMESYNC")
    assert (t.tc1, t.ts1) == (b.clock.t_us * 1000, 42)
    b.send(b.client.timesync_encode(5, 42))                 # an answer to someone: not answered
    assert of_type(b.tick(), "TIMESYNC") == []


def ftp_request(opcode, seq=3, session=0, data=b""):
    payload = FTP_HEADER.pack(seq, session, opcode, len(data), 0, 0, 0, 0) + data
    return list(payload + bytes(251 - len(payload)))


@pytest.mark.parametrize("opcode", [4, 3])     # OpenFileRO (MAVProxy's @PARAM/param.pck), ListDirectory
def test_mavftp_is_nakked_file_not_found_so_clients_fall_back(b, opcode):
    b.send(b.client.file_transfer_protocol_encode(0, 1, 1, ftp_request(opcode, data=b"@PARAM/param.pck")))
    (r,) = of_type(b.tick(), "FILE_TRANSFER_PROTOCOL")
    assert (r.target_system, r.target_component) == (255, 190)
    seq, session, op, size, req_op, burst, _, offset = FTP_HEADER.unpack_from(bytes(r.payload))
    assert (seq, session, op, size, req_op, bytes(r.payload)[12]) == (4, 0, 129, 1, opcode, 10)


def test_gcs_heartbeat_reaches_the_commander(b):
    b.send(b.client.heartbeat_encode(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0))
    b.tick()
    assert b.commander.heartbeats == [b.clock.t_us]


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


def test_home_that_only_jitters_is_not_broadcast_again_before_the_period(b):
    b.gcs._next_home_us = 0
    b.tick()
    b.commander.home_geodetic, b.commander.home_ned = (-15.7939001, -47.8828001, 1172.1), (0.0, 0.0, -0.1)
    assert of_type(b.tick(100_000), "HOME_POSITION") == []            # 1 cm: estimator noise


def test_position_target_is_the_reference_the_controller_tracks(b):
    out = b.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED)
    (t,) = of_type(out, "POSITION_TARGET_LOCAL_NED")
    assert (t.x, t.y, t.z, t.vx, t.vz, t.afy) == pytest.approx((1.0, 2.0, -3.5, 0.5, -0.1, 0.1))
    assert (t.yaw, t.yaw_rate) == pytest.approx((0.3, 0.05)) and t.coordinate_frame == M.MAV_FRAME_LOCAL_NED
    b.view.reference = None                       # disarmed on the ground: no target to report
    out = b.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED, 1)
    assert not of_type(out, "POSITION_TARGET_LOCAL_NED")


def test_truth_is_relayed_only_when_a_gcs_asks_for_it(b):
    b.gcs.links[0].intervals_us = dict(b.gcs.default_intervals())
    b.view.truth_msg = b.client.hil_state_quaternion_encode(
        5_000_000, [1.0, 0.0, 0.0, 0.0], 0.1, 0.2, 0.3, -157939000, -478828000, 1172000, 10, 20, -30,
        0, 0, 0, 0, 1000)
    assert all(not of_type(b.tick(), "HIL_STATE_QUATERNION") for _ in range(400))
    b.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_HIL_STATE_QUATERNION, 20_000)
    got = [m for _ in range(400) for m in of_type(b.tick(), "HIL_STATE_QUATERNION")]
    assert len(got) == pytest.approx(50, abs=1)
    assert (got[0].lat, got[0].vz, got[0].zacc, got[0].rollspeed) == (-157939000, -30, 1000, pytest.approx(0.1))


def test_a_long_statustext_goes_out_in_mavlink2_chunks_that_rebuild_the_text(b):
    text = "Preflight Fail: estimator not ready (no attitude or position yet)"
    b.gcs.statustext(M.MAV_SEVERITY_ERROR, text)
    chunks = of_type(b.tick(), "STATUSTEXT")
    assert len(chunks) == 2 and {c.id for c in chunks} != {0} and len({c.id for c in chunks}) == 1
    assert [c.chunk_seq for c in chunks] == [0, 1]
    assert "".join(c.text for c in chunks) == text
    b.gcs.statustext(M.MAV_SEVERITY_INFO, "Armed")
    (short,) = of_type(b.tick(), "STATUSTEXT")
    assert (short.text, short.id) == ("Armed", 0)


def test_attitude_target_is_the_attitude_the_controller_steers_to(b):
    out = b.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_ATTITUDE_TARGET)
    (t,) = of_type(out, "ATTITUDE_TARGET")
    from gcs_tools.flightlog import quaternion_to_euler
    import numpy as np
    r, p, y = quaternion_to_euler(np.array([t.q]))
    assert (float(r[0]), float(p[0]), float(y[0])) == pytest.approx((0.1, -0.2, 0.3), abs=1e-6)
    assert t.type_mask & M.ATTITUDE_TARGET_TYPEMASK_THROTTLE_IGNORE


def test_the_firmware_version_is_the_package_version():
    """AUTOPILOT_VERSION.middleware_sw_version and pyproject.toml say the same release."""
    import tomllib
    from pathlib import Path
    from firmware_py.gcs.services import FIRMWARE_VERSION
    project = tomllib.loads((Path(__file__).parents[3] / "pyproject.toml").read_text())["project"]
    assert ".".join(map(str, FIRMWARE_VERSION)) == project["version"]


def test_the_stream_table_is_read_only_on_ticks_where_a_stream_is_due():
    """Most ticks send no telemetry (the fastest default stream is 20 Hz, the loop 400 Hz): on
    those the services look at no stream at all."""
    b = Bench(streams=True)
    looked = []
    send_streams = b.gcs._send_streams
    b.gcs._send_streams = lambda ls, now, built: looked.append(now) or send_streams(ls, now, built)
    attitude = sum(len(of_type(b.tick(), "ATTITUDE")) for _ in range(400))
    assert attitude == pytest.approx(20, abs=1)
    assert len(looked) <= 2 * 21                      # two links, the 20 Hz grid of the defaults


def test_a_stream_switched_off_and_back_to_its_default_resumes_at_its_rate(b):
    ls = b.gcs.links[0]
    ls.intervals_us = dict(b.gcs.default_intervals())
    b.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, -1)
    assert sum(len(of_type(b.tick(), "ATTITUDE")) for _ in range(100)) == 0
    b.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, 0)
    assert sum(len(of_type(b.tick(), "ATTITUDE")) for _ in range(400)) == pytest.approx(20, abs=1)
    b.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, 10_000)   # faster: from now
    assert sum(len(of_type(b.tick(), "ATTITUDE")) for _ in range(400)) == pytest.approx(100, abs=1)
