"""The MAVLink 2 signing key and timestamp in the EEPROM "signing" area (two CRC'd copies).

Payload (little-endian): format version u8, key 32 bytes, timestamp u64 [10 us since 2015].
An all-zero key means signing is off: disabling writes that record rather than erasing the
area, so a later power cut cannot bring the previous key back from the other copy.
A cut write leaves the old record or the new one (eeprom.py: one-line slots, header and
payload in one flush).
"""
from __future__ import annotations

import struct
from dataclasses import dataclass

from .eeprom import Eeprom

AREA = "signing"
FORMAT_VERSION = 1
KEY_BYTES = 32
_PAYLOAD = struct.Struct("<B32sQ")
OFF_KEY = bytes(KEY_BYTES)


@dataclass(frozen=True)
class SigningRecord:
    key: bytes             # 32 bytes; never all zero (that is "off", returned as None)
    timestamp: int         # 10 us since 2015-01-01, the last one saved


class SigningStoreError(Exception):
    """The stored record cannot be read (other format); signing stays off."""


def encode(key: bytes, timestamp: int) -> bytes:
    if len(key) != KEY_BYTES:
        raise ValueError(f"a signing key has {KEY_BYTES} bytes, not {len(key)}")
    return _PAYLOAD.pack(FORMAT_VERSION, bytes(key), max(0, min(int(timestamp), 2**48 - 1)))


def decode(payload: bytes) -> SigningRecord | None:
    if len(payload) != _PAYLOAD.size:
        raise SigningStoreError(f"signing record of {len(payload)} bytes, expected {_PAYLOAD.size}")
    version, key, timestamp = _PAYLOAD.unpack(payload)
    if version != FORMAT_VERSION:
        raise SigningStoreError(f"signing record format {version}, this firmware reads {FORMAT_VERSION}")
    return None if key == OFF_KEY else SigningRecord(key, timestamp)


class SigningStore:
    """`load()` and `save(key, timestamp)` over the board's EEPROM."""

    def __init__(self, eeprom: Eeprom) -> None:
        self.eeprom = eeprom

    def load(self) -> SigningRecord | None:
        """The stored key, or None (never set, switched off, or unreadable: see `problem`)."""
        payload = self.eeprom.read_area(AREA)
        return None if payload is None else decode(payload)

    def save(self, key: bytes | None, timestamp: int) -> None:
        """Store `key` (None or all zero: signing off) and `timestamp`; flushed on return.
        Raises the EEPROM's errors (StorageError, AreaTooSmall)."""
        self.eeprom.write_area(AREA, encode(key or OFF_KEY, timestamp if key else 0))
