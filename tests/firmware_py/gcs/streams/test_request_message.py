"""MAV_CMD_REQUEST_MESSAGE answers every message the vehicle sends on its own: each default
stream, each one a GCS can turn on, HOME_POSITION, AUTOPILOT_VERSION and the mission service's
MISSION_CURRENT; ids it never sends, and messages it has no data for yet, are DENIED (PX4)."""
from types import SimpleNamespace

import pytest

from firmware_py.gcs.streams.rates import DEFAULT_STREAMS, STREAMABLE
from quadsitl_common.mavlink_udp import mavlink as M, parse_datagram
from tests.firmware_py.gcs.fakes import Bench, ack, of_type

# sent when something happens, not on a schedule: nothing to ask for
EVENTS = {"STATUSTEXT", "COMMAND_ACK", "CAMERA_TRIGGER", "MISSION_ITEM_REACHED"}


def _mission(n=3):
    return SimpleNamespace(items=tuple(range(n)), current=1 if n else 0, state=M.MISSION_STATE_ACTIVE,
                           mode=1, last_reached=None, reached_serial=0)


@pytest.fixture
def b():
    b = Bench(streams=True)
    b.commander.mission = _mission()
    b.view.truth_msg = b.client.hil_state_quaternion_encode(
        5_000_000, [1.0, 0.0, 0.0, 0.0], 0.1, 0.2, 0.3, -157939000, -478828000, 1172000, 10, 20, -30,
        0, 0, 0, 0, 1000)
    return b


def _request(b, name):
    out = b.command(M.MAV_CMD_REQUEST_MESSAGE, getattr(M, f"MAVLINK_MSG_ID_{name}"))
    return ack(out, M.MAV_CMD_REQUEST_MESSAGE).result, of_type(out, name)


def sent_unasked(b, seconds=3):
    names = set()
    for _ in range(400 * seconds):
        names |= {m.get_type() for m in b.tick()}
    return names - EVENTS


def test_every_message_the_vehicle_sends_unasked_can_be_requested(b):
    names = sent_unasked(b) | {"MISSION_CURRENT"}      # the mission service's (not on this bench's links)
    assert set(DEFAULT_STREAMS) <= names
    for name in sorted(names | set(STREAMABLE)):
        result, got = _request(b, name)
        assert result == M.MAV_RESULT_ACCEPTED, name
        assert got, f"{name}: ACCEPTED but not sent"


def test_mission_current_as_the_mission_service_sends_it(b):
    result, (m,) = _request(b, "MISSION_CURRENT")
    assert result == M.MAV_RESULT_ACCEPTED
    assert (m.seq, m.total, m.mission_state) == (1, 3, M.MISSION_STATE_ACTIVE)
    b.commander.mission = _mission(0)
    _, (m,) = _request(b, "MISSION_CURRENT")
    assert (m.total, m.mission_state) == (0xFFFF, M.MISSION_STATE_NO_MISSION)      # PX4: no mission


def test_a_message_without_data_yet_is_denied(b):
    b.view.truth_msg = None
    assert _request(b, "HIL_STATE_QUATERNION") == (M.MAV_RESULT_DENIED, [])
    del b.commander.mission
    assert _request(b, "MISSION_CURRENT") == (M.MAV_RESULT_DENIED, [])


@pytest.mark.parametrize("msgid", [M.MAVLINK_MSG_ID_CAMERA_INFORMATION, M.MAVLINK_MSG_ID_STATUSTEXT,
                                   M.MAVLINK_MSG_ID_COMMAND_ACK, 65000, -1, 0.5, 1e20, float("nan"),
                                   float("inf")])
def test_ids_the_vehicle_does_not_send_are_denied(b, msgid):
    out = b.command(M.MAV_CMD_REQUEST_MESSAGE, msgid)
    assert ack(out, M.MAV_CMD_REQUEST_MESSAGE).result == M.MAV_RESULT_DENIED


def test_a_request_answers_on_the_asking_link_only(b):
    b.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, -1, link=0)
    b.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, -1, link=1)
    out = b.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_ATTITUDE, link=1)
    assert len(of_type(out, "ATTITUDE")) == 1
    assert not of_type([m for d in b.links[0].sent for m in parse_datagram(b.rx, d)[0]], "ATTITUDE")
