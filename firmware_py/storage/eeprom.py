"""The EEPROM image layout: a header, then areas kept as two alternating copies.

Image (all integers little-endian)::

    line 0      header: magic b"QSIT", layout version, board code, board name, image size, CRC32
    areas       per board, at offsets computed from its row in `boards.py` (see `layout`);
                each area is two slots A and B, each a slot header + payload:
                tag (4 bytes), sequence (uint32), payload length (uint16), 0 (uint16),
                CRC32 of the first 12 header bytes and the payload.

A write goes to the slot that does not hold the newest valid copy, with the next sequence
number, and is flushed before returning; reading takes the valid slot with the highest
sequence. A write cut off by a power loss thus damages only the copy being written and the
area falls back to the previous one. Slots start on line boundaries so writing one copy
never rewrites a line of the other.

The slot's first line (its header and the first payload bytes) is written last, in a flush
of its own: the header is the commit record. This matters for payloads that end with their
own CRC-32, as the gain table does: the CRC-32 of ``header + payload`` is then the same
for every such payload of a given length (the CRC residue), so a new header over the old
copy's payload would pass the slot CRC and bring back the table of two writes ago.
Written last, a new header only ever lands on the new payload.

Boot sequence (what the firmware does with a `FileStorage`)::

    eeprom = Eeprom(storage, board_name)
    report = eeprom.mount(storage.set_aside)   # foreign -> file kept aside, then formatted
    params.load(); gains.load_table(eeprom)    # a None area -> defaults

Changing a board's `area_plan` (boards.py), the header or the slot format needs a new
`LAYOUT_VERSION`: an image of another version is foreign (kept aside, started on defaults),
never misread.
"""
from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass, field, replace
from typing import Callable

from ..hal import Storage, StorageError
from .boards import board_named

MAGIC = b"QSIT"
LAYOUT_VERSION = 3          # 2: mega2560 params 512 -> 320, gains 896 -> 1088 bytes per slot
                            # 3: a "signing" area (mega2560: from the mission; pixhawk: from params)
LINE_BYTES = 64

_HEADER = struct.Struct("<4sHH16sII")     # magic, version, board code, board name, size, crc
_SLOT = struct.Struct("<4sIHHI")          # tag, sequence, payload length, reserved, crc
SLOT_HEADER_BYTES = _SLOT.size
_ERASED_SLOT_HEADER = b"\xff" * _SLOT.size

_AREA_TAGS = {"params": b"PARM", "gains": b"GAIN", "mission": b"MISN", "signing": b"SIGN"}
_AREA_LABELS = {"params": "parameter set", "gains": "gain table", "mission": "mission",
                "signing": "signing key"}


class EepromError(StorageError):
    """Base of the errors of this module."""


class AreaTooSmall(EepromError):
    """A payload does not fit its area; nothing was written."""

    def __init__(self, board: str, area: str, needed: int, free: int) -> None:
        label = _AREA_LABELS.get(area, area)
        super().__init__(f"{label} needs {needed} bytes, the {board} {area} area has "
                         f"{free} bytes free")
        self.board, self.area, self.needed, self.free = board, area, needed, free


class ImageNotFormatted(EepromError):
    """Writing into an image whose header is not ours (format or mount it first)."""


@dataclass(frozen=True)
class Area:
    name: str
    slots: tuple[int, int]     # byte offsets of slot A and slot B
    slot_bytes: int            # header + payload capacity

    @property
    def capacity(self) -> int:
        return self.slot_bytes - SLOT_HEADER_BYTES


@dataclass(frozen=True)
class OpenReport:
    """What `Eeprom.open` found.

    image : "ok" | "blank" (erased, nothing to keep) | "foreign" (not ours; see `reason`)
    areas : per area "ok" | "recovered" (one copy damaged, the other used) |
            "empty" (never written) | "bad" (no valid copy; caller uses defaults).
            Empty when the image is not "ok": no area is trusted then.
    """
    image: str
    reason: str = ""
    areas: dict[str, str] = field(default_factory=dict)
    formatted: bool = False
    set_aside_to: object = None

    @property
    def bad_areas(self) -> list[str]:
        return [name for name, status in self.areas.items() if status == "bad"]

    @property
    def recovered_areas(self) -> list[str]:
        return [name for name, status in self.areas.items() if status == "recovered"]


def layout(board: str) -> dict[str, Area]:
    """Area offsets of `board`, computed from its size and area plan."""
    profile = board_named(board)
    size = profile.storage_bytes
    areas: dict[str, Area] = {}
    offset = LINE_BYTES                           # line 0 is the header
    for name, slot_bytes in profile.area_plan:
        if slot_bytes is None:
            slot_bytes = (size - offset) // 2 // LINE_BYTES * LINE_BYTES
        areas[name] = Area(name, (offset, offset + slot_bytes), slot_bytes)
        offset += 2 * slot_bytes
    if offset > size:
        raise AssertionError(f"{board} layout needs {offset} bytes of {size}")
    return areas


class Eeprom:
    """The image of `board` over a Storage of the board's size.

    Parameters
    ----------
    storage : Storage
        Must be exactly the board's `storage_bytes`.
    board : str
        A key of `boards.BOARDS`; `profile` is its row.
    """

    def __init__(self, storage: Storage, board: str) -> None:
        self.profile = profile = board_named(board)
        if storage.size != profile.storage_bytes:
            raise ValueError(f"{board} needs a {profile.storage_bytes}-byte storage, got {storage.size}")
        self.storage = storage
        self.board = board
        self.areas = layout(board)

    # -- whole image ----------------------------------------------------------------------
    def open(self) -> OpenReport:
        """Check the header and every area. Reads only: a bad image is left as found."""
        raw = self.storage.read_block(0, _HEADER.size)
        if raw == b"\xff" * len(raw):
            return OpenReport("blank", "erased image")
        reason = self._header_problem(raw)
        if reason:
            return OpenReport("foreign", reason)
        return OpenReport("ok", areas={name: self._scan(name)[1] for name in self.areas})

    def format(self) -> None:
        """Write our header and erase every area (all data lost)."""
        name = self.board.encode("ascii")
        head = _HEADER.pack(MAGIC, LAYOUT_VERSION, self.profile.code, name,
                            self.storage.size, 0)
        head = head[:-4] + struct.pack("<I", zlib.crc32(head[:-4]))
        self.storage.write_block(0, head + b"\xff" * (LINE_BYTES - len(head)))
        for area in self.areas.values():
            for off in area.slots:
                self.storage.write_block(off, b"\xff" * area.slot_bytes)
        self.storage.flush()

    def mount(self, set_aside: Callable[[], object]) -> OpenReport:
        """Open; a blank image is formatted, a foreign one is first handed to `set_aside`
        (e.g. `FileStorage.set_aside`, which keeps the file as ``<name>.bad-<n>``).

        Returns the report of what was found, with `formatted` and `set_aside_to` filled in.
        """
        report = self.open()
        if report.image == "ok":
            return report
        where = set_aside() if report.image == "foreign" else None
        self.format()
        return replace(report, formatted=True, set_aside_to=where,
                       areas={name: "empty" for name in self.areas})

    def write_time_us(self, n_bytes: int) -> int:
        """How long writing `n_bytes` takes on this board's memory [us]."""
        return n_bytes * self.profile.write_us_per_byte

    # -- areas ----------------------------------------------------------------------------
    def capacity(self, name: str) -> int:
        """Payload bytes area `name` can hold."""
        return self._area(name).capacity

    def read_area(self, name: str) -> bytes | None:
        """The newest valid payload of `name`, or None (empty, bad, or image not ours)."""
        self._area(name)
        if self._header_problem(self.storage.read_block(0, _HEADER.size)):
            return None
        best = self._scan(name)[0]
        return None if best is None else best[2]

    def write_area(self, name: str, payload: bytes) -> None:
        """Store `payload` in the older slot of `name` and flush (header line last).

        Raises
        ------
        AreaTooSmall
            The payload is larger than `capacity(name)`; nothing is written.
        ImageNotFormatted
            The header is not ours (call `mount` or `format` first).
        """
        area = self._area(name)
        payload = bytes(payload)
        if len(payload) > area.capacity:
            raise AreaTooSmall(self.board, name, len(payload), area.capacity)
        problem = self._header_problem(self.storage.read_block(0, _HEADER.size))
        if problem:
            raise ImageNotFormatted(f"{self.board} image: {problem}")
        best = self._scan(name)[0]
        seq = 1 if best is None else best[1] + 1
        target = 0 if best is None or best[0] == 1 else 1
        head = _SLOT.pack(_AREA_TAGS[name], seq, len(payload), 0, 0)[:12]
        data = head + struct.pack("<I", zlib.crc32(head + payload)) + payload
        off = area.slots[target]
        if len(data) > LINE_BYTES:         # the rest of the copy first, the header line last
            self.storage.write_block(off + LINE_BYTES, data[LINE_BYTES:])
            self.storage.flush()
        self.storage.write_block(off, data[:LINE_BYTES])
        self.storage.flush()

    # -- internals ------------------------------------------------------------------------
    def _area(self, name: str) -> Area:
        if name not in self.areas:
            raise KeyError(f"{self.board} has no {name!r} area (areas: {', '.join(self.areas)})")
        return self.areas[name]

    def _header_problem(self, raw: bytes) -> str:
        magic, version, code, board, size, crc = _HEADER.unpack(raw)
        if magic != MAGIC:
            return f"magic {magic!r} is not {MAGIC!r}"
        # Version before CRC: another layout version may have another header, and saying
        # so is more useful than a CRC mismatch.
        if version != LAYOUT_VERSION:
            return f"layout version {version}, this firmware reads {LAYOUT_VERSION}"
        if zlib.crc32(raw[:-4]) != crc:
            return "header CRC mismatch"
        name = board.rstrip(b"\0").decode("ascii", "replace")
        if name != self.board or code != self.profile.code:
            return f"image is for board {name!r}, this is {self.board!r}"
        if size != self.storage.size:
            return f"image size {size}, this board has {self.storage.size}"
        return ""

    def _scan(self, name: str) -> tuple[tuple[int, int, bytes] | None, str]:
        """(slot index, sequence, payload) of the newest valid copy, and the area status."""
        area = self.areas[name]
        valid: list[tuple[int, int, bytes]] = []
        damaged = 0
        for i, off in enumerate(area.slots):
            got = self._read_slot(area, off)
            if got is None:
                damaged += 1
            elif got != "empty":
                valid.append((i, got[0], got[1]))
        if not valid:
            return None, ("bad" if damaged else "empty")
        # Sequence numbers do not wrap in practice: 2**32 writes is 40000 times an
        # EEPROM cell's endurance.
        best = max(valid, key=lambda v: v[1])
        return best, ("recovered" if damaged else "ok")

    def _read_slot(self, area: Area, off: int):
        """(sequence, payload), "empty" for an erased slot header, None if damaged."""
        raw = self.storage.read_block(off, SLOT_HEADER_BYTES)
        if raw == _ERASED_SLOT_HEADER:
            return "empty"
        tag, seq, length, _reserved, crc = _SLOT.unpack(raw)
        if tag != _AREA_TAGS[area.name] or length > area.capacity:
            return None
        payload = self.storage.read_block(off + SLOT_HEADER_BYTES, length)
        if zlib.crc32(raw[:12] + payload) != crc:
            return None
        return seq, payload
