"""Sending streams when due, per link: default rates, SET/GET_MESSAGE_INTERVAL, REQUEST_MESSAGE,
the truth relay, CAMERA_TRIGGER."""
import pytest

from firmware_py.gcs.streams.rates import DEFAULT_STREAMS, default_intervals
from quadsitl_common.mavlink_udp import mavlink as M, parse_datagram
from tests.firmware_py.gcs.fakes import Bench, ack, of_type


@pytest.fixture
def b():
    return Bench()


def test_default_streams_on_every_link_at_their_rates():
    b = Bench(streams=True)
    counts = {}
    for _ in range(400):                               # one second
        for m in b.tick():
            counts[m.get_type()] = counts.get(m.get_type(), 0) + 1
    for name, hz in DEFAULT_STREAMS.items():
        per_msg = 2 if name == "BATTERY_STATUS" else 1            # one per pack
        assert counts.get(name, 0) == pytest.approx(max(hz, 1.0) * per_msg, abs=1), name


def test_request_autopilot_capabilities_520(b):
    out = b.command(M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 1)
    assert ack(out, 520).result == M.MAV_RESULT_ACCEPTED and of_type(out, "AUTOPILOT_VERSION")


def test_request_of_a_message_we_cannot_build_is_denied_as_px4_does(b):
    out = b.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_CAMERA_INFORMATION)
    assert ack(out, 512).result == M.MAV_RESULT_DENIED
    assert ack(b.command(M.MAV_CMD_REQUEST_MESSAGE, 1e20), 512).result == M.MAV_RESULT_DENIED


def test_request_message_interval_answers_for_the_message_in_param2(b):
    b.gcs.links[0].intervals_us = dict(default_intervals())
    out = b.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE)
    assert ack(out, 512).result == M.MAV_RESULT_ACCEPTED
    m = of_type(out, "MESSAGE_INTERVAL")[0]
    assert (m.message_id, m.interval_us) == (M.MAVLINK_MSG_ID_ATTITUDE, 50_000)


def test_set_message_interval_changes_the_rate_on_that_link_only(b):
    b.gcs.links[0].intervals_us = dict(default_intervals())
    b.gcs.links[1].intervals_us = dict(default_intervals())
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
    ls.intervals_us = dict(default_intervals())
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
    b.gcs.links[0].intervals_us = dict(default_intervals())
    out = b.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_HEARTBEAT, -1)
    assert ack(out, 511).result == M.MAV_RESULT_FAILED
    assert sum(len(of_type(b.tick(), "HEARTBEAT")) for _ in range(800)) == 2       # 2 s at 400 Hz


def test_a_huge_interval_is_kept_within_what_message_interval_can_report(b):
    b.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, 1e12)
    out = b.command(M.MAV_CMD_GET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE)
    assert of_type(out, "MESSAGE_INTERVAL")[0].interval_us == 2**31 - 1


def test_any_negative_interval_is_off(b):
    ls = b.gcs.links[0]
    ls.intervals_us = dict(default_intervals())
    assert ack(b.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, -2), 511).result \
        == M.MAV_RESULT_ACCEPTED
    assert ls.intervals_us["ATTITUDE"] == -1


def test_get_message_interval(b):
    b.gcs.links[0].intervals_us = dict(default_intervals())
    out = b.command(M.MAV_CMD_GET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE)
    assert ack(out, 510).result == M.MAV_RESULT_ACCEPTED
    assert of_type(out, "MESSAGE_INTERVAL")[0].interval_us == 50_000
    out = b.command(M.MAV_CMD_GET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_HIL_STATE_QUATERNION)
    assert of_type(out, "MESSAGE_INTERVAL")[0].interval_us == -1            # not streamed
    out = b.command(M.MAV_CMD_GET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_CAMERA_INFORMATION)
    assert of_type(out, "MESSAGE_INTERVAL")[0].interval_us == 0             # not available


def test_truth_is_relayed_only_when_a_gcs_asks_for_it(b):
    b.gcs.links[0].intervals_us = dict(default_intervals())
    b.view.truth_msg = b.client.hil_state_quaternion_encode(
        5_000_000, [1.0, 0.0, 0.0, 0.0], 0.1, 0.2, 0.3, -157939000, -478828000, 1172000, 10, 20, -30,
        0, 0, 0, 0, 1000)
    assert all(not of_type(b.tick(), "HIL_STATE_QUATERNION") for _ in range(400))
    b.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_HIL_STATE_QUATERNION, 20_000)
    got = [m for _ in range(400) for m in of_type(b.tick(), "HIL_STATE_QUATERNION")]
    assert len(got) == pytest.approx(50, abs=1)
    assert (got[0].lat, got[0].vz, got[0].zacc, got[0].rollspeed) == (-157939000, -30, 1000, pytest.approx(0.1))


def test_the_stream_table_is_read_only_on_ticks_where_a_stream_is_due():
    """Most ticks send no telemetry (the fastest default stream is 20 Hz, the loop 400 Hz): on
    those the services look at no stream at all."""
    b = Bench(streams=True)
    looked = []
    send_due = b.gcs.streams.send_due
    b.gcs.streams.send_due = lambda ls, now, built: looked.append(now) or send_due(ls, now, built)
    attitude = sum(len(of_type(b.tick(), "ATTITUDE")) for _ in range(400))
    assert attitude == pytest.approx(20, abs=1)
    assert len(looked) <= 2 * 21                      # two links, the 20 Hz grid of the defaults


def test_a_stream_switched_off_and_back_to_its_default_resumes_at_its_rate(b):
    ls = b.gcs.links[0]
    ls.intervals_us = dict(default_intervals())
    b.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, -1)
    assert sum(len(of_type(b.tick(), "ATTITUDE")) for _ in range(100)) == 0
    b.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, 0)
    assert sum(len(of_type(b.tick(), "ATTITUDE")) for _ in range(400)) == pytest.approx(20, abs=1)
    b.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, 10_000)   # faster: from now
    assert sum(len(of_type(b.tick(), "ATTITUDE")) for _ in range(400)) == pytest.approx(100, abs=1)


def test_each_photo_of_the_navigator_is_announced_by_camera_trigger_on_every_link(b):
    b.commander.camera_triggers = [1_000_000, 1_250_000]
    b.clock.t_us += 1
    b.gcs.update()
    for link in b.links:
        shots = of_type([m for d in link.sent for m in parse_datagram(b.rx, d)[0]], "CAMERA_TRIGGER")
        assert [(s.time_usec, s.seq) for s in shots] == [(1_000_000, 1), (1_250_000, 2)]
    assert b.commander.camera_triggers == []
