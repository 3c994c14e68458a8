"""The sim link's MAVLink 2 frames, packed and parsed with precompiled structs.

The lockstep exchanges a few frames per tick (HIL_SENSOR, HIL_STATE_QUATERNION, sometimes
HIL_GPS and BATTERY_STATUS one way, HIL_ACTUATOR_CONTROLS back). pymavlink's generic path
builds a message object, a header object and a pure-Python CRC per frame (~12 us of CRC
alone without the optional fastcrc wheel); on the sim link that was a third of the tick.
Here the wire layout still comes from pymavlink's generated classes (struct format, field
order, CRC_EXTRA), so the bytes are the same standard MAVLink 2 that pymavlink writes and
reads: a test holds them equal byte for byte. What differs is only the cost: one
``struct.pack``/``unpack`` per frame and the CRC in C (binascii), and messages are small
named tuples instead of pymavlink objects.
"""
from __future__ import annotations

import binascii
import struct
from collections import namedtuple

from pymavlink.dialects.v20 import common as mavlink

MAGIC_V2, MAGIC_V1 = 0xFD, 0xFE
IFLAG_SIGNED = 0x01
SIGNATURE_LEN = 13
_HEADER_V2 = struct.Struct("<BBBBBBBHB")          # magic len incompat compat seq sys comp msgid(24 bit)
_CRC = struct.Struct("<H")

# CRC-16/MCRF4XX (MAVLink's X.25) is CRC-CCITT with reflected input and output: reflecting
# every byte and the register turns it into binascii.crc_hqx, which runs in C.
_REV8 = bytes(int(f"{i:08b}"[::-1], 2) for i in range(256))


def _rev16(x: int) -> int:
    return (_REV8[x & 0xFF] << 8) | _REV8[x >> 8]


def x25crc(data: bytes, crc: int = 0xFFFF) -> int:
    """MAVLink's checksum of ``data`` continuing from ``crc`` (pymavlink's x25crc(...).crc)."""
    return _rev16(binascii.crc_hqx(data.translate(_REV8), _rev16(crc)))


class _Layout:
    """One message type's wire layout, taken from pymavlink's generated class."""

    def __init__(self, cls):
        self.msgid = cls.id
        self.name = cls.msgname
        self.crc_extra = bytes((cls.crc_extra,))
        self.struct = cls.unpacker
        self.size = cls.unpacker.size
        self.fieldnames = tuple(cls.fieldnames)
        ordered = list(cls.ordered_fieldnames)
        lengths = dict(zip(ordered, cls.array_lengths))      # pymavlink lists them in wire order
        # MAVLink 2 extension fields come last; a sender that leaves them out sends zeros
        self._defaults = tuple([0] * lengths[f] if lengths[f] else 0 for f in cls.fieldnames)
        name = self.name
        self.tuple = type(name, (namedtuple(name, self.fieldnames),),
                          {"__slots__": (), "get_type": lambda self, _n=name: _n})
        # One packer and one unpacker per message, generated from the layout as pymavlink
        # generates its classes: definition order <-> wire order, arrays flattened/grouped.
        where, i = {}, 0
        for f in ordered:
            n = lengths[f]
            where[f] = (i, i + n) if n else (i, None)
            i += n or 1
        args = ", ".join(f"*v[{cls.fieldnames.index(f)}]" if lengths[f] else f"v[{cls.fieldnames.index(f)}]"
                         for f in ordered)
        fields = ", ".join(f"list(f[{a}:{b}])" if b is not None else f"f[{a}]"
                           for a, b in (where[f] for f in cls.fieldnames))
        env = {"pack": self.struct.pack, "unpack": self.struct.unpack_from, "make": self.tuple}
        self._pack = eval(f"lambda v: pack({args})", env)                 # noqa: S307 - our own source
        self._unpack = eval(f"lambda p: (lambda f: make({fields}))(unpack(p))", env)   # noqa: S307

    def pack_payload(self, values) -> bytes:
        """Definition-order values (arrays as sequences) -> the full payload."""
        if len(values) < len(self._defaults):
            values = (*values, *self._defaults[len(values):])
        return self._pack(values)

    def unpack(self, payload: bytes):
        if len(payload) < self.size:                  # MAVLink 2 strips trailing zero bytes
            payload = payload + bytes(self.size - len(payload))
        return self._unpack(payload)


_LAYOUTS: dict[int, _Layout] = {}


def layout(msgid: int) -> _Layout | None:
    lay = _LAYOUTS.get(msgid)
    if lay is None:
        cls = mavlink.mavlink_map.get(msgid)
        if cls is None:
            return None
        lay = _LAYOUTS[msgid] = _Layout(cls)
    return lay


def layout_of(name: str) -> _Layout:
    return layout(getattr(mavlink, f"MAVLINK_MSG_ID_{name}"))


class SimCodec:
    """Pack and parse one end's frames (its system and component id, its sequence number)."""

    def __init__(self, system_id: int, component_id: int):
        self.system_id = system_id
        self.component_id = component_id
        self.seq = 0

    def pack(self, lay: _Layout, *values) -> bytes:
        """One MAVLink 2 frame of ``lay``'s message, fields in definition order."""
        # as pymavlink: trailing zero bytes are stripped, one byte stays
        payload = lay.pack_payload(values).rstrip(b"\0") or b"\0"
        mid = lay.msgid
        head = _HEADER_V2.pack(MAGIC_V2, len(payload), 0, 0, self.seq, self.system_id, self.component_id,
                               mid & 0xFFFF, mid >> 16)
        self.seq = (self.seq + 1) & 0xFF
        body = head + payload
        return body + _CRC.pack(x25crc(body[1:] + lay.crc_extra))

    @staticmethod
    def parse(data: bytes) -> tuple[list, int]:
        """Every valid frame in one datagram as (message, system id); and the count of bad
        chunks (bad CRC, unknown id, cut off, bytes between frames). Never raises."""
        out, bad, i, end = [], 0, 0, len(data)
        skipped = False
        while i < end:
            magic = data[i]
            if magic == MAGIC_V2:
                if i + 10 > end:
                    bad += 1
                    break
                n, iflags = data[i + 1], data[i + 2]
                head, msgid = 10, data[i + 7] | data[i + 8] << 8 | data[i + 9] << 16
                sysid = data[i + 5]
                sig = SIGNATURE_LEN if iflags & IFLAG_SIGNED else 0
            elif magic == MAGIC_V1:
                if i + 6 > end:
                    bad += 1
                    break
                n, head, msgid, sysid, sig = data[i + 1], 6, data[i + 5], data[i + 3], 0
            else:                                     # garbage between frames: resynchronise
                if not skipped:
                    bad += 1
                    skipped = True
                i += 1
                continue
            stop = i + head + n + 2 + sig
            lay = layout(msgid)
            if stop > end or lay is None:
                bad += 1
                if stop > end:
                    break
                i = stop
                continue
            crc_at = i + head + n
            frame = data[i + 1:crc_at]
            if _CRC.unpack_from(data, crc_at)[0] != x25crc(frame + lay.crc_extra) or \
                    (magic == MAGIC_V1 and n != lay.size):
                bad += 1
                i += 1                                # not a frame after all: look further on
                skipped = True
                continue
            try:
                msg = lay.unpack(data[i + head:crc_at])
            except struct.error:                      # longer than the message: not MAVLink
                bad += 1
                i = stop
                continue
            out.append((msg, sysid))
            skipped = False
            i = stop
        return out, bad


HEARTBEAT = layout_of("HEARTBEAT")
HIL_SENSOR = layout_of("HIL_SENSOR")
HIL_GPS = layout_of("HIL_GPS")
HIL_STATE_QUATERNION = layout_of("HIL_STATE_QUATERNION")
HIL_ACTUATOR_CONTROLS = layout_of("HIL_ACTUATOR_CONTROLS")
BATTERY_STATUS = layout_of("BATTERY_STATUS")
