"""MAVLink 2 message signing on the GCS/API links, as the MAVLink spec and PX4 define it.

- **Setting the key**: SETUP_SIGNING stores the 32-byte key and the timestamp in the EEPROM
  (storage/signing_store.py) and signs from then on; an all-zero key switches signing off.
  PX4 takes SETUP_SIGNING only on USB; our links bind to loopback, so the trusted case is:
  no key set yet (the first local GCS sets it), or the message itself signed with the current
  key (the gate below refuses any other once a key exists). ``--signing-key-file`` does the
  same at boot.
- **Incoming**, once a key exists: a frame counts only if it is signed with the key and its
  timestamp is newer than the last one of its stream (link id, system, component), or, for a
  stream not seen yet, not more than one minute older than ours (the spec's rule, as the C
  library's ``mavlink_signature_check``: signature first, so a forged frame cannot move a
  stream's timestamp). Unsigned frames are dropped, counted, never answered, except those PX4
  accepts unsigned (``mavlink_sign_control.cpp``): RADIO_STATUS, ADSB_VEHICLE, COLLISION.
  HEARTBEAT is not among them (PX4 neither): a GCS without the key is not heard at all.
- **Outgoing**: every frame signed, link id = the link's index (0 GCS, 1 API), by pymavlink's
  ``MAVLink.signing`` on each link's codec.
- **Timestamp**: the firmware has no real-time clock. Ours is the newest of: the one stored,
  one more per frame sent (pymavlink), and the newest timestamp of a good frame received (the
  GCS's clock), as the spec allows a system without a clock. It is saved on SETUP_SIGNING, at
  each disarm and at shutdown (PX4: at shutdown), so it moves forward across reboots.
"""
from __future__ import annotations

import hashlib
import struct

from quadsitl_common.mavlink_udp import mavlink

from ..storage.signing_store import OFF_KEY, SigningRecord

M = mavlink
# PX4 mavlink_sign_control.cpp unsigned_messages: always accepted unsigned
UNSIGNED_OK = frozenset({M.MAVLINK_MSG_ID_RADIO_STATUS, M.MAVLINK_MSG_ID_ADSB_VEHICLE,
                         M.MAVLINK_MSG_ID_COLLISION})
NEW_STREAM_WINDOW = 6_000_000       # one minute in 10 us units (the spec's, pymavlink's)
MAX_STREAMS = 64                    # C library: MAVLINK_MAX_SIGNING_STREAMS 16; a new one past it is refused
SIGNATURE_BYTES = 13                # link id (1), timestamp (6), signature (6)


def signature(key: bytes, frame_without_signature: bytes) -> bytes:
    """The spec's 48-bit signature: the first 6 bytes of SHA-256(key + header..timestamp)."""
    return hashlib.sha256(key + frame_without_signature).digest()[:6]


def _accept_all(_mav, _msgid) -> bool:
    return True                     # the codec decodes everything; `Signing.accept` decides


class Signing:
    """The key, the streams seen and the timestamp of one vehicle's links.

    `router` gives the links and the counters of refused input (kinds "unsigned message",
    "bad signature", "replayed signature", "stale signature", "too many signing streams");
    `store` is a SigningStore (or anything with ``save(key, timestamp)``), `record` what it held
    at boot, `commander` a view with ``armed``.
    """

    def __init__(self, router, store, record: SigningRecord | None, commander) -> None:
        self.router, self.store, self.commander = router, store, commander
        self.key: bytes | None = None
        self.streams: dict[tuple[int, int, int], int] = {}   # (link id, sysid, compid) -> last timestamp
        self._rx_timestamp = 0
        self._was_armed = False
        self.install(record.key if record else None, record.timestamp if record else 0)

    # ------------------------------------------------------------------ key
    @property
    def timestamp(self) -> int:
        """Ours now: what the next signed frame of the most advanced link would carry."""
        return max([self._rx_timestamp] + [ls.mav.signing.timestamp for ls in self.router.links])

    def install(self, key: bytes | None, timestamp: int) -> None:
        """Sign with `key` from `timestamp` on (None or zero: off); streams start afresh."""
        self.key = None if key is None or bytes(key) == OFF_KEY else bytes(key)
        self.streams.clear()
        self._rx_timestamp = timestamp if self.key else 0
        for link_id, ls in enumerate(self.router.links):
            s = ls.mav.signing
            s.secret_key, s.sign_outgoing = self.key, self.key is not None
            s.allow_unsigned_callback = _accept_all if self.key else None
            s.link_id, s.timestamp = link_id, self._rx_timestamp
            s.stream_timestamps.clear()

    def save(self) -> None:
        """Store the key with today's timestamp (a failing EEPROM is reported, not raised)."""
        if self.key is None:
            return
        try:
            self.store.save(self.key, self.timestamp)
        except Exception as exc:   # noqa: BLE001 - StorageError/OSError: say so, keep flying
            self.router.statustext(M.MAV_SEVERITY_ERROR, f"signing timestamp not saved: {exc}"[:50])

    def update(self) -> None:
        """Each tick: save the timestamp when the vehicle disarms."""
        armed = self.commander.armed
        if self._was_armed and not armed:
            self.save()
        self._was_armed = armed

    # ------------------------------------------------------------------ incoming
    def accept(self, ls, msg) -> bool:
        """Whether `msg` (decoded on link `ls`) may be handled; a refusal is counted."""
        if self.key is None:
            return True
        # pymavlink's own check (run because the codec holds the key for sending) records every
        # stream it sees, forged ones too: keep its table empty, ours is `streams`
        if ls.mav.signing.stream_timestamps:
            ls.mav.signing.stream_timestamps.clear()
        header = msg.get_header()
        if not header.incompat_flags & M.MAVLINK_IFLAG_SIGNED:
            if msg.get_msgId() in UNSIGNED_OK:
                return True
            return self._refuse("unsigned message")
        frame = bytes(msg.get_msgbuf())
        if len(frame) < SIGNATURE_BYTES or signature(self.key, frame[:-6]) != frame[-6:]:
            return self._refuse("bad signature")
        link_id = frame[-SIGNATURE_BYTES]
        tlow, thigh = struct.unpack("<IH", frame[-12:-6])
        ts = tlow | thigh << 32
        stream = (link_id, header.srcSystem, header.srcComponent)
        last = self.streams.get(stream)
        if last is not None:
            if ts <= last:
                return self._refuse("replayed signature")
        elif ts + NEW_STREAM_WINDOW < self.timestamp:
            return self._refuse("stale signature")
        elif len(self.streams) >= MAX_STREAMS:
            return self._refuse("too many signing streams")
        self.streams[stream] = ts
        if ts > self._rx_timestamp:
            self._rx_timestamp = ts
            for other in self.router.links:       # our next frames are newer than the GCS's
                if other.mav.signing.timestamp < ts:
                    other.mav.signing.timestamp = ts
        return True

    def _refuse(self, kind: str) -> bool:
        self.router.count_bad(kind)
        return False

    # ------------------------------------------------------------------ SETUP_SIGNING
    def handlers(self) -> dict:
        return {"SETUP_SIGNING": self.handle_setup_signing}

    def handle_setup_signing(self, ls, msg, now_us: int) -> None:
        """Reached only when trusted: no key yet, or signed with the key (`accept`)."""
        if not self.router.for_our_component(msg):
            return
        key = bytes(msg.secret_key)
        if len(key) != len(OFF_KEY):
            self.router.count_bad("SETUP_SIGNING key length")
            return
        key = None if key == OFF_KEY else key
        timestamp = int(msg.initial_timestamp) & (2**48 - 1)
        try:
            self.store.save(key, timestamp)
        except Exception as exc:   # noqa: BLE001 - StorageError/AreaTooSmall: not stored, not used
            self.router.statustext(M.MAV_SEVERITY_ERROR, f"signing key not stored: {exc}"[:50])
            return
        self.install(key, timestamp)
        self.router.statustext(M.MAV_SEVERITY_INFO,
                               "MAVLink signing on (key stored)" if key else "MAVLink signing off")
