"""The offboard setpoint messages as a MAVSDK / MAVROS script sends them: frames, type_mask
combinations, and bad input (NaN, unknown bits, wrong frames) ignored with a reason, never flown."""
import dataclasses
import math

import pytest

from firmware_py.navigation.offboard import Offboard
from quadsitl_common.geodesy import ned_to_geodetic
from quadsitl_common.mavlink_udp import mavlink as M
from quadsitl_common.rotations import quat_from_euler
from tests.firmware_py.gcs.fakes import ORIGIN, Bench, of_type

# MAVSDK's masks (offboard_impl.cpp): position + yaw, velocity NED + yaw, velocity body + yaw rate
POS_YAW = 0b100111111000
VEL_YAW = 0b100111000111
VEL_BODY_RATE = 0b010111000111
ALL_IGNORED = 0b110111111111


def bench(capable=True):
    b = Bench()
    b.commander.offboard = Offboard(lambda: capable)
    return b


def local(b, mask, frame=M.MAV_FRAME_LOCAL_NED, pos=(0.0, 0.0, 0.0), vel=(0.0, 0.0, 0.0),
          acc=(0.0, 0.0, 0.0), yaw=0.0, rate=0.0, target=(1, 1)):
    b.send(b.client.set_position_target_local_ned_encode(0, *target, frame, mask, *pos, *vel, *acc, yaw, rate))
    return b.tick()


def texts(out):
    return [t.text for t in of_type(out, "STATUSTEXT")]


def test_a_position_setpoint_is_handed_over_in_local_ned():
    b = bench()
    local(b, POS_YAW, pos=(5.0, -2.0, -10.0), yaw=1.0)
    sp = b.commander.offboard.last
    assert sp.pos_ned_m == (5.0, -2.0, -10.0) and sp.vel_ned_m_s == (None, None, None)
    assert sp.yaw_rad == 1.0 and sp.yaw_rate_rad_s is None and sp.type_mask == POS_YAW
    assert sp.time_us == b.clock.t_us


def test_body_velocity_is_turned_by_the_heading_and_down_stays_down():
    b = bench()
    yaw = b.view.estimate.euler_rad[2]
    local(b, VEL_BODY_RATE, frame=M.MAV_FRAME_BODY_NED, vel=(2.0, 0.0, -0.5), rate=0.3)
    sp = b.commander.offboard.last
    assert sp.vel_ned_m_s[0] == pytest.approx(2.0 * math.cos(yaw))
    assert sp.vel_ned_m_s[1] == pytest.approx(2.0 * math.sin(yaw))
    assert sp.vel_ned_m_s[2] == -0.5 and sp.yaw_rate_rad_s == pytest.approx(0.3) and sp.pos_ned_m == (None, None, None)


def test_an_offset_streamed_again_keeps_its_target_instead_of_walking_away():
    b = bench()
    local(b, POS_YAW, frame=M.MAV_FRAME_LOCAL_OFFSET_NED, pos=(3.0, 0.0, 0.0))
    first = b.commander.offboard.last.pos_ned_m
    assert first == (1.0 + 3.0, 2.0, -3.0)
    b.view.estimate = dataclasses.replace(b.view.estimate, pos_ned_m=(2.0, 2.0, -3.0))
    local(b, POS_YAW, frame=M.MAV_FRAME_LOCAL_OFFSET_NED, pos=(3.0, 0.0, 0.0))
    assert b.commander.offboard.last.pos_ned_m == first
    local(b, POS_YAW, frame=M.MAV_FRAME_LOCAL_OFFSET_NED, pos=(1.0, 0.0, 0.0))   # a new offset: from here
    assert b.commander.offboard.last.pos_ned_m == (3.0, 2.0, -3.0)


def test_a_global_relative_position_becomes_local_ned_and_is_kept_for_the_echo():
    b = bench()
    lat, lon, _ = ned_to_geodetic(10.0, -5.0, 0.0, ORIGIN)
    b.send(b.client.set_position_target_global_int_encode(0, 1, 1, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, POS_YAW,
                                                          round(lat * 1e7), round(lon * 1e7), 7.0,
                                                          0, 0, 0, 0, 0, 0, 0.5, 0))
    b.tick()
    sp = b.commander.offboard.last
    assert sp.pos_ned_m == pytest.approx((10.0, -5.0, -7.0), abs=0.02)    # home at the origin's altitude
    assert sp.global_target[2:] == (7.0, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)


@pytest.mark.parametrize("mask, kwargs, why", [
    (POS_YAW, dict(pos=(math.nan, 0.0, -5.0)), "x = nan"),
    (VEL_YAW, dict(vel=(math.inf, 0.0, 0.0)), "vx = inf"),
    (VEL_YAW, dict(vel=(500.0, 0.0, 0.0)), "vx = 500"),
    (POS_YAW | 0x1000, {}, "type_mask bits 0x1000 unknown"),
    (ALL_IGNORED, {}, "every field ignored"),
    (0b111000111111, {}, "force not supported"),       # acceleration with FORCE_SET (bit 9)
    (POS_YAW, dict(frame=M.MAV_FRAME_GLOBAL_INT), "frame 5 unsupported"),
    (POS_YAW, dict(frame=M.MAV_FRAME_BODY_NED), "position in BODY_NED"),
    (POS_YAW, dict(pos=(50_000.0, 0.0, -5.0)), "km away"),
    (POS_YAW & ~M.POSITION_TARGET_TYPEMASK_YAW_IGNORE, dict(yaw=math.nan), "yaw = nan"),
])
def test_bad_setpoints_are_ignored_with_the_reason(mask, kwargs, why):
    b = bench()
    out = local(b, mask, **kwargs)
    assert b.commander.offboard.last is None
    said = texts(out)
    assert len(said) == 1 and why in said[0], said


def test_the_reason_is_said_at_most_once_a_second():
    b = bench()
    said = []
    for _ in range(40):                                  # 20 Hz for 2 s
        said += texts(local(b, ALL_IGNORED))
        b.tick(dt_us=47_500)
    assert 2 <= len(said) <= 3


def test_another_systems_setpoint_is_not_ours():
    b = bench()
    local(b, POS_YAW, target=(7, 1))
    assert b.commander.offboard.last is None


def test_global_terrain_frame_and_partial_global_positions_are_refused():
    b = bench()
    lat, lon = round(ORIGIN[0] * 1e7), round(ORIGIN[1] * 1e7)
    b.send(b.client.set_position_target_global_int_encode(0, 1, 1, M.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT, POS_YAW,
                                                          lat, lon, 5.0, 0, 0, 0, 0, 0, 0, 0, 0))
    assert "no terrain estimate" in texts(b.tick())[0]
    b.send(b.client.set_position_target_global_int_encode(0, 1, 1, M.MAV_FRAME_GLOBAL_INT, POS_YAW | 4,
                                                          lat, lon, 5.0, 0, 0, 0, 0, 0, 0, 0, 0))
    b.tick(dt_us=1_000_000)
    assert b.commander.offboard.last is None


def test_an_attitude_quaternion_is_taken_with_its_thrust_and_bad_ones_are_refused():
    b = bench()
    q = quat_from_euler(0.1, -0.05, 0.4)
    b.send(b.client.set_attitude_target_encode(0, 1, 1, 0b00000111, q, 0, 0, 0, 0.6))
    b.tick()
    last = b.commander.offboard.last
    assert last.attitude_rad == pytest.approx((0.1, -0.05, 0.4))
    assert last.thrust == pytest.approx(0.6) and last.rates_frd_rad_s is None
    b3 = bench(capable=False)
    b3.send(b3.client.set_attitude_target_encode(0, 1, 1, 0b00000111, q, 0, 0, 0, 0.6))
    assert "cannot hold attitude" in texts(b3.tick())[0] and b3.commander.offboard.last is None
    b4 = bench()
    b4.send(b4.client.set_attitude_target_encode(0, 1, 1, 7, quat_from_euler(0.8, 0, 0), 0, 0, 0, 0.6))
    assert "tilt" in texts(b4.tick())[0]


@pytest.mark.parametrize("mask, thrust", [(0b01000111, 0.6), (0b00000111, math.nan)])
def test_the_thrust_ignored_or_nan_holds_the_altitude(mask, thrust):
    b = bench()
    b.send(b.client.set_attitude_target_encode(0, 1, 1, mask, (1, 0, 0, 0), 0, 0, 0, thrust))
    assert texts(b.tick()) == []
    assert b.commander.offboard.last.thrust is None


@pytest.mark.parametrize("thrust", [-0.1, 1.2])
def test_a_thrust_outside_0_to_1_is_refused_with_the_reason(thrust):
    b = bench()
    b.send(b.client.set_attitude_target_encode(0, 1, 1, 0b00000111, (1, 0, 0, 0), 0, 0, 0, thrust))
    assert "outside 0..1" in texts(b.tick())[0] and b.commander.offboard.last is None


def test_body_rates_with_the_attitude_ignored_are_taken_as_px4_flies_them():
    b = bench()
    # MAVSDK set_attitude_rate: attitude ignored, rates in rad/s, thrust 0.5
    b.send(b.client.set_attitude_target_encode(0, 1, 1, 0b10000000, (1, 0, 0, 0), 0.0, 0.1, 0.5, 0.5))
    assert texts(b.tick()) == []
    last = b.commander.offboard.last
    assert last.rates_frd_rad_s == pytest.approx((0.0, 0.1, 0.5)) and last.thrust == pytest.approx(0.5)
    b2 = bench()                       # an ignored rate axis is 0
    b2.send(b2.client.set_attitude_target_encode(0, 1, 1, 0b10000011, (1, 0, 0, 0), 0.3, 0.2, 0.5, 0.5))
    b2.tick()
    assert b2.commander.offboard.last.rates_frd_rad_s == pytest.approx((0.0, 0.0, 0.5))
    for mask, rates, why in [(0b10000111, (0, 0, 0), "ignored"), (0b10000000, (0, 0, 30.0), "rad/s"),
                             (0b10000000, (math.nan, 0, 0), "rad/s")]:
        b3 = bench()
        b3.send(b3.client.set_attitude_target_encode(0, 1, 1, mask, (1, 0, 0, 0), *rates, 0.5))
        assert why in texts(b3.tick())[0] and b3.commander.offboard.last is None


def test_do_set_mode_offboard_goes_to_the_commander_and_the_echo_carries_the_mask():
    from firmware_py.navigation.modes import NavState
    from firmware_py.gcs.streams.state import position_target_local_ned
    b = bench()
    b.command(M.MAV_CMD_DO_SET_MODE, 1, 6, 0)                   # MAVSDK's offboard.start()
    assert b.commander.calls == [("set_mode", NavState.OFFBOARD)]
    lat, lon, _ = ned_to_geodetic(10.0, -5.0, 0.0, ORIGIN)
    b.send(b.client.set_position_target_global_int_encode(0, 1, 1, M.MAV_FRAME_GLOBAL_INT, POS_YAW,
                                                          round(lat * 1e7), round(lon * 1e7), 1180.0,
                                                          0, 0, 0, 0, 0, 0, 0.5, 0))
    b.tick()
    b.commander.nav = NavState.OFFBOARD
    local_msg, global_msg = position_target_local_ned(b.gcs.sources, b.client, b.clock.t_us)
    assert local_msg.type_mask == POS_YAW and global_msg.get_type() == "POSITION_TARGET_GLOBAL_INT"
    assert (global_msg.lat_int, global_msg.alt, global_msg.coordinate_frame) == \
        (round(lat * 1e7), 1180.0, M.MAV_FRAME_GLOBAL_INT)
