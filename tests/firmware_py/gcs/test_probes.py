"""PING, TIMESYNC, MAVFTP without files, and a ground station's HEARTBEAT reaching the commander."""
import pytest

from firmware_py.gcs.ftp import HEADER as FTP_HEADER
from quadsitl_common.mavlink_udp import mavlink as M
from tests.firmware_py.gcs.fakes import Bench, of_type


@pytest.fixture
def b():
    return Bench()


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
