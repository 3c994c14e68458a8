"""MAVLink 2 signing on the GCS links (gcs/signing.py), as the spec and PX4 define it: the key
set by SETUP_SIGNING and kept in the EEPROM, unsigned and badly signed input refused and
counted, replays refused, every frame out signed."""
import struct

import pytest

from firmware_py.gcs.services import GcsServices
from firmware_py.gcs.signing import signature
from firmware_py.hal.storage import MemoryStorage
from firmware_py.storage.boards import BOARDS
from firmware_py.storage.eeprom import Eeprom
from firmware_py.storage.signing_store import SigningStore
from quadsitl_common.mavlink_udp import mavlink as M, new_codec, parse_datagram
from tests.firmware_py.gcs.fakes import Bench, of_type, quiet_home

KEY = bytes(range(1, 33))
OTHER = bytes(range(50, 82))
T0 = 40_000_000_000_000              # 10 us since 2015: 2027
ARM = M.MAV_CMD_COMPONENT_ARM_DISARM


class SignedBench(Bench):
    """The Bench's services with a signing store on a pixhawk EEPROM in RAM."""

    def __init__(self, record=None):
        super().__init__()
        self.storage = MemoryStorage(BOARDS["pixhawk"].storage_bytes)
        self.eeprom = Eeprom(self.storage, "pixhawk")
        self.eeprom.mount(lambda: None)
        self.store = SigningStore(self.eeprom)
        self.gcs = GcsServices(self.links, system_id=1, params=self.params, commander=self.commander,
                               view=self.view, clock=self.clock, signing=(self.store, record))
        for ls in self.gcs.links:
            ls.intervals_us = {}
        quiet_home(self.gcs)

    def use_key(self, key, timestamp=T0, link_id=3, codec=None):
        s = (codec or self.client).signing
        s.secret_key, s.sign_outgoing, s.link_id, s.timestamp = key, True, link_id, timestamp

    def setup_signing(self, key, timestamp=T0):
        self.send(self.client.setup_signing_encode(1, 1, list(key), timestamp))
        return self.tick()

    def acks(self, out):
        return [a for a in of_type(out, "COMMAND_ACK") if a.command == ARM]


def frame_signature(frame: bytes):
    """(link id, timestamp, signature ok with KEY) of a signed frame the vehicle sent."""
    tlow, thigh = struct.unpack("<IH", frame[-12:-6])
    return frame[-13], tlow | thigh << 32, signature(KEY, frame[:-6]) == frame[-6:]


@pytest.fixture
def b():
    b = SignedBench()
    b.setup_signing(KEY)
    b.use_key(KEY)
    return b


def test_without_a_key_everything_is_heard_as_before():
    b = SignedBench()
    assert b.acks(b.command(ARM, 1.0))[0].result == M.MAV_RESULT_ACCEPTED
    b.use_key(OTHER)                         # a signed frame is fine too: nobody checks it
    assert b.acks(b.command(ARM, 0.0))[0].result == M.MAV_RESULT_ACCEPTED
    assert b.gcs.bad == {}


def test_setup_signing_stores_the_key_and_signs_every_frame_out_link_by_link():
    b = SignedBench()
    out = b.setup_signing(KEY)
    assert "MAVLink signing on (key stored)" in [t.text for t in of_type(out, "STATUSTEXT")]
    assert b.store.load().key == KEY and b.store.load().timestamp == T0
    for link_id, link in enumerate(b.links):
        link.sent.clear()
        b.gcs.router.send_all(b.gcs.router.links[0].mav.heartbeat_encode(2, 12, 0, 0, 3))
        got = frame_signature(link.sent[-1])
        assert got[0] == link_id and got[1] > T0 and got[2]


def test_an_unsigned_arm_is_refused_counted_and_not_answered(b):
    b.client.signing.sign_outgoing = False
    out = b.command(ARM, 1.0)
    assert b.acks(out) == [] and b.commander.calls == []
    assert b.gcs.bad["unsigned message"] == 1
    assert "ignored unsigned message" in [t.text for t in of_type(out, "STATUSTEXT")]


def test_a_signed_arm_is_accepted(b):
    assert b.acks(b.command(ARM, 1.0))[0].result == M.MAV_RESULT_ACCEPTED
    assert b.commander.calls == [("arm", False)]


def test_a_replayed_signed_command_is_refused(b):
    frame = b.client.command_long_encode(1, 1, ARM, 0, 1.0, 0, 0, 0, 0, 0, 0).pack(b.client)
    b.links[0].inbox.append(frame)
    assert len(b.acks(b.tick())) == 1
    b.links[1].inbox.append(frame)            # the same bytes again, even on the other link
    b.links[0].inbox.append(frame)
    assert b.acks(b.tick()) == [] and b.gcs.bad["replayed signature"] == 2
    assert b.commander.calls == [("arm", False)]


def test_a_frame_signed_with_another_key_is_refused(b):
    b.use_key(OTHER)
    assert b.acks(b.command(ARM, 1.0)) == [] and b.gcs.bad == {"bad signature": 1}


def test_a_forged_frame_cannot_push_a_streams_timestamp_ahead(b):
    # pymavlink's own check records the timestamp before checking the signature; ours does not
    b.use_key(OTHER, timestamp=2**47)
    b.command(ARM, 1.0)
    b.use_key(KEY, timestamp=T0 + 10)
    assert b.acks(b.command(ARM, 1.0))[0].result == M.MAV_RESULT_ACCEPTED


def test_a_new_stream_may_be_a_minute_older_than_us_not_more(b):
    late = new_codec(255, 191)
    b.use_key(KEY, timestamp=T0 - 6_100_000, link_id=7, codec=late)      # 61 s behind
    b.links[0].inbox.append(late.command_long_encode(1, 1, ARM, 0, 1.0, 0, 0, 0, 0, 0, 0).pack(late))
    assert b.acks(b.tick()) == [] and b.gcs.bad["stale signature"] == 1
    b.use_key(KEY, timestamp=T0 - 5_900_000, link_id=8, codec=late)      # 59 s behind
    b.links[0].inbox.append(late.command_long_encode(1, 1, ARM, 0, 1.0, 0, 0, 0, 0, 0, 0).pack(late))
    assert len(b.acks(b.tick())) == 1


def test_radio_status_is_heard_unsigned_as_px4_does(b):
    b.client.signing.sign_outgoing = False
    b.send(b.client.radio_status_encode(200, 190, 100, 90, 80, 0, 0))
    b.tick()
    b.send(b.client.heartbeat_encode(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 4))
    b.tick()
    assert b.gcs.bad == {"unsigned message": 1}            # the HEARTBEAT, not the RADIO_STATUS


def test_our_timestamp_follows_the_newest_good_frame(b):
    b.use_key(KEY, timestamp=T0 + 50_000_000)                                    # the GCS's clock
    b.command(ARM, 1.0)
    b.gcs.router.send_all(b.gcs.router.links[0].mav.heartbeat_encode(2, 12, 0, 0, 3))
    assert frame_signature(b.links[0].sent[-1])[1] > T0 + 50_000_000


def test_an_unsigned_setup_signing_cannot_replace_the_key(b):
    b.client.signing.sign_outgoing = False
    b.setup_signing(OTHER)
    assert b.store.load().key == KEY and b.gcs.signing.key == KEY


def test_a_signed_zero_key_switches_signing_off(b):
    out = b.setup_signing(bytes(32), 0)
    assert "MAVLink signing off" in [t.text for t in of_type(out, "STATUSTEXT")]
    assert b.store.load() is None
    b.client.signing.sign_outgoing = False
    assert b.acks(b.command(ARM, 1.0))[0].result == M.MAV_RESULT_ACCEPTED
    b.links[0].sent.clear()
    b.gcs.router.send_all(b.gcs.router.links[0].mav.heartbeat_encode(2, 12, 0, 0, 3))
    assert b.links[0].sent[-1][2] & M.MAVLINK_IFLAG_SIGNED == 0


def test_the_key_comes_back_from_the_eeprom_and_the_timestamp_is_saved_at_disarm(b):
    b.use_key(KEY, timestamp=T0 + 1000)
    b.command(ARM, 1.0)
    b.command(ARM, 0.0)                                   # disarm: the timestamp is saved
    b.tick()
    saved = b.store.load()
    assert saved.key == KEY and saved.timestamp >= T0 + 1001
    again = SignedBench(record=SigningStore(Eeprom(b.storage.reboot(), "pixhawk")).load())
    assert again.gcs.signing.key == KEY and again.gcs.signing.timestamp == saved.timestamp
    again.use_key(KEY, timestamp=T0 + 5000)
    assert again.acks(again.command(ARM, 1.0))[0].result == M.MAV_RESULT_ACCEPTED


def test_garbage_with_the_signed_flag_is_counted_not_raised(b):
    frame = bytearray(b.client.command_long_encode(1, 1, ARM, 0, 1.0, 0, 0, 0, 0, 0, 0).pack(b.client))
    frame[-1] ^= 0xFF
    b.links[0].inbox.append(bytes(frame))
    assert b.acks(b.tick()) == [] and b.gcs.bad == {"bad signature": 1}
    assert parse_datagram(new_codec(9, 9), bytes(frame))[0]          # a valid frame, a wrong signature
