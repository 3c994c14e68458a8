"""The vehicle-state streams: GPS, attitude, VFR_HUD, estimator status, the controller's targets."""
import math

import pytest

from quadsitl_common.mavlink_udp import mavlink as M
from tests.firmware_py.gcs.fakes import ORIGIN, Bench, ack, of_type


@pytest.fixture
def b():
    return Bench()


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


def test_position_target_is_the_reference_the_controller_tracks(b):
    out = b.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED)
    (t,) = of_type(out, "POSITION_TARGET_LOCAL_NED")
    assert (t.x, t.y, t.z, t.vx, t.vz, t.afy) == pytest.approx((1.0, 2.0, -3.5, 0.5, -0.1, 0.1))
    assert (t.yaw, t.yaw_rate) == pytest.approx((0.3, 0.05)) and t.coordinate_frame == M.MAV_FRAME_LOCAL_NED
    b.view.reference = None                       # disarmed on the ground: no target to report
    out = b.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED, 1)
    assert not of_type(out, "POSITION_TARGET_LOCAL_NED")


def test_attitude_target_is_the_attitude_the_controller_steers_to(b):
    out = b.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_ATTITUDE_TARGET)
    (t,) = of_type(out, "ATTITUDE_TARGET")
    from gcs_tools.flightlog import quaternion_to_euler
    import numpy as np
    r, p, y = quaternion_to_euler(np.array([t.q]))
    assert (float(r[0]), float(p[0]), float(y[0])) == pytest.approx((0.1, -0.2, 0.3), abs=1e-6)
    assert t.type_mask & M.ATTITUDE_TARGET_TYPEMASK_THROTTLE_IGNORE
