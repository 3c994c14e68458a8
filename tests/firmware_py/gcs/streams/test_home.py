"""HOME_POSITION: on request once home is known, and broadcast when it moves and every two seconds."""
import pytest

from quadsitl_common.mavlink_udp import mavlink as M
from tests.firmware_py.gcs.fakes import Bench, ack, of_type


@pytest.fixture
def b():
    return Bench()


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
    b.gcs.streams.home.next_us = 0
    assert len(of_type(b.tick(), "HOME_POSITION")) == 1
    assert of_type(b.tick(100_000), "HOME_POSITION") == []
    b.commander.home_geodetic, b.commander.home_ned = (-15.79, -47.88, 1173.0), (0.0, 0.0, -1.0)
    assert len(of_type(b.tick(100_000), "HOME_POSITION")) == 1          # changed: within 0.1 s
    assert len(of_type(b.tick(2_000_000), "HOME_POSITION")) == 1        # and at a low rate


def test_home_that_only_jitters_is_not_broadcast_again_before_the_period(b):
    b.gcs.streams.home.next_us = 0
    b.tick()
    b.commander.home_geodetic, b.commander.home_ned = (-15.7939001, -47.8828001, 1172.1), (0.0, 0.0, -0.1)
    assert of_type(b.tick(100_000), "HOME_POSITION") == []            # 1 cm: estimator noise


def test_get_message_interval_of_home_position_is_its_broadcast_period(b):
    out = b.command(M.MAV_CMD_GET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_HOME_POSITION)
    assert of_type(out, "MESSAGE_INTERVAL")[0].interval_us == 2_000_000
    assert ack(b.command(M.MAV_CMD_GET_MESSAGE_INTERVAL, 1e20), 510).result == M.MAV_RESULT_DENIED
