"""The router: addressing (target_system / target_component), the dispatch table, bad input
counted and reported once, STATUSTEXT on every link (chunked when long)."""
import pytest

from quadsitl_common.mavlink_udp import mavlink as M
from tests.firmware_py.gcs.fakes import Bench, ack, of_type


@pytest.fixture
def b():
    return Bench()


def test_a_command_for_another_component_is_not_ours_to_answer(b):
    assert b.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1.0, target=(1, 100)) == []
    assert b.commander.calls == []


@pytest.mark.parametrize("target", [(0, 0), (1, 0), (1, 1)])
def test_broadcast_and_our_ids_are_accepted(b, target):
    assert ack(b.command(M.MAV_CMD_NAV_LAND, target=target), M.MAV_CMD_NAV_LAND)


def test_a_command_for_another_system_is_ignored(b):
    out = b.command(M.MAV_CMD_NAV_LAND, target=(7, 1))
    assert of_type(out, "COMMAND_ACK") == [] and b.commander.calls == []
    assert b.gcs.bad == {}                     # normal behind a router: not an error, no STATUSTEXT
    assert of_type(out, "STATUSTEXT") == []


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


def test_a_datagram_that_is_not_mavlink_is_counted_and_reported_once(b):
    for _ in range(2):
        b.links[0].inbox.append(b"\xfd\x09garbage")
        texts = [m.text for m in of_type(b.tick(), "STATUSTEXT")]
    assert b.gcs.bad == {"malformed MAVLink": 2}
    assert texts == []                                 # the second time: counted, not said again


def test_a_handler_that_raises_is_counted_and_the_loop_goes_on(b):
    def boom(ls, msg, now):
        raise ValueError("bad field")
    b.gcs.router.add_handlers({"PING": boom})
    b.send(b.client.ping_encode(1, 1, 0, 0))
    b.send(b.client.timesync_encode(0, 42))
    out = b.tick()
    assert b.gcs.bad == {"bad PING: ValueError": 1}
    assert [m.text for m in of_type(out, "STATUSTEXT")] == ["ignored bad PING: ValueError"]
    assert of_type(out, "TIMESYNC")                     # the next message was still answered


def test_a_message_without_a_handler_is_ignored(b):
    b.send(b.client.vibration_encode(0, 0.1, 0.1, 0.1, 0, 0, 0))
    assert b.tick() == [] and b.gcs.bad == {}


def test_every_frame_on_a_link_has_the_next_sequence_number_so_losses_can_be_counted(b):
    # pymavlink's pack() does not advance the sequence: the vehicle once sent every frame as seq 0,
    # and MAVProxy counted millions of lost packets
    seqs = []
    for _ in range(3):                     # three parameter lists: more than 256 frames, seq wraps
        b.send(b.client.param_request_list_encode(1, 1))
        for _ in range(400):
            seqs += [m.get_seq() for m in b.tick()]
    assert len(seqs) > 256
    assert all((b_ - a) % 256 == 1 for a, b_ in zip(seqs, seqs[1:]))
