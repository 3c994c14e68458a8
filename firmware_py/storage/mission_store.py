"""Where an accepted mission lives across reboots: the EEPROM (mega2560) or a dataman store (pixhawk).

Both stores keep the same payload and answer the same calls, `load()`, `save(items,
mission_type)` and `free(mission_type)`. The payload is the vehicle's whole plan: the mission,
the geofence (MAV_MISSION_TYPE_FENCE) and the rally points (MAV_MISSION_TYPE_RALLY), written
together so one power-cut-safe write (two copies, below) keeps all three consistent::

    payload     header: format version (uint8), record bytes (uint8), mission, fence and rally
                item counts (uint16 each; format 1, read still, had the mission count only)
                then one 32-byte record per item, mission then fence then rally, in seq order
                (little-endian):
                frame u8, autocontinue u8, command u16, param1..param4 f32, x i32, y i32, z f32

The three share the store's `capacity` (items); the fence holds at most FENCE_MAX and the rally
points RALLY_MAX (PX4's DM_KEY_FENCE_POINTS_MAX, DM_KEY_SAFE_POINTS_MAX), where they fit.

A record holds the MISSION_ITEM_INT fields as they came, so a download returns exactly what was
uploaded. Records have a fixed size so the capacity is known when MISSION_COUNT arrives.

- `EepromMissionStore`: the mega2560's EEPROM "mission" area (two CRC-checked copies, see
  `eeprom.py`). 496 bytes: 15 items of mission, fence and rally together.
- `DatamanStore`: the pixhawk keeps missions where PX4 does, in a dataman-like store on an emulated
  microSD card (a Storage of `dataman_bytes()`, a file next to the EEPROM image). Like PX4's
  DM_KEY_WAYPOINTS_OFFBOARD_0/1 it has two slots of `DATAMAN_ITEMS` items; a new mission is written
  to the slot not in use, and a slot is valid only if its header (tag, sequence, length, CRC32 of
  header and payload) checks, so a write cut off mid-way leaves the previous mission in force.
"""
from __future__ import annotations

import math
import struct
import zlib
from dataclasses import dataclass

from .eeprom import Eeprom, EepromError

FORMAT_VERSION = 2
_HEADER = struct.Struct("<BBHHH")              # format version, record bytes, mission/fence/rally counts
_HEADER_V1 = struct.Struct("<BBH")             # format 1: version, record bytes, mission count
MISSION, FENCE, RALLY = 0, 1, 2                # MAV_MISSION_TYPE
TYPE_NAMES = {MISSION: "mission items", FENCE: "fence items", RALLY: "rally points"}
FENCE_MAX = 64                                 # PX4 DM_KEY_FENCE_POINTS_MAX
RALLY_MAX = 32                                 # PX4 DM_KEY_SAFE_POINTS_MAX
_RECORD = struct.Struct("<BBH4f2if")           # frame, autocontinue, command, param1-4, x, y, z
RECORD_BYTES = _RECORD.size                    # 32
DATAMAN_ITEMS = 2000                           # PX4: NUM_MISSIONS_SUPPORTED per dataman slot
_DM_SLOT = struct.Struct("<4sIII")             # tag, sequence, payload length, crc32
_DM_TAG = b"DMWP"
_LINE_BYTES = 64

# MAVLink frames whose x/y are not degE7 (common.xml MAV_FRAME)
MAV_FRAME_LOCAL_NED = 1                        # x, y: metres * 1e4
MAV_FRAME_MISSION = 2                          # x, y: the raw param5/param6 of a command


def wire_scale(frame: int) -> float:
    """MISSION_ITEM_INT x/y units of `frame`: degE7, m * 1e4 (LOCAL_NED) or raw (MAV_FRAME_MISSION)."""
    return {MAV_FRAME_LOCAL_NED: 1e-4, MAV_FRAME_MISSION: 1.0}.get(frame, 1e-7)


@dataclass(frozen=True)
class MissionItem:
    """One mission item, as uploaded in MISSION_ITEM_INT.

    Attributes
    ----------
    seq : int
        Index in the mission.
    frame, command : int
        MAV_FRAME_* and MAV_CMD_*.
    params : tuple of 4 float
        param1..param4 as sent (NaN kept: for PX4 a NaN yaw means "keep heading").
    x_wire, y_wire : int
        MISSION_ITEM_INT x and y: degE7 in global frames, m * 1e4 in LOCAL_NED, raw in
        MAV_FRAME_MISSION. Use `x` and `y` for degrees or metres.
    z : float
        Altitude [m] (relative to home or AMSL, by frame); LOCAL_NED: down [m].
    autocontinue : bool
    """
    seq: int
    frame: int
    command: int
    params: tuple[float, float, float, float]
    x_wire: int
    y_wire: int
    z: float
    autocontinue: bool = True

    @property
    def x(self) -> float:
        """Latitude [deg] in global frames, north [m] in LOCAL_NED."""
        return self.x_wire * wire_scale(self.frame)

    @property
    def y(self) -> float:
        """Longitude [deg] in global frames, east [m] in LOCAL_NED."""
        return self.y_wire * wire_scale(self.frame)

    def same_as(self, other: "MissionItem") -> bool:
        """Equal field by field, NaN equal to NaN (a download compared with its upload)."""
        same = lambda a, b: a == b or (math.isnan(a) and math.isnan(b))     # noqa: E731
        return (self.seq, self.frame, self.command, self.x_wire, self.y_wire, self.autocontinue) == \
            (other.seq, other.frame, other.command, other.x_wire, other.y_wire, other.autocontinue) \
            and all(same(a, b) for a, b in zip(self.params + (self.z,), other.params + (other.z,)))


class MissionStoreError(Exception):
    """The mission cannot be stored or read back (too many items, medium failure, bad payload)."""


@dataclass(frozen=True)
class LoadReport:
    """What `load()` found.

    status : "ok" | "empty" (never written or cleared) | "recovered" (newest copy damaged, the
             previous mission used) | "corrupt" (no valid copy: no mission)
    """
    items: tuple[MissionItem, ...]
    status: str
    detail: str = ""
    fence: tuple[MissionItem, ...] = ()
    rally: tuple[MissionItem, ...] = ()


def pack_items(items, fence=(), rally=()) -> bytes:
    out = [_HEADER.pack(FORMAT_VERSION, RECORD_BYTES, len(items), len(fence), len(rally))]
    for it in (*items, *fence, *rally):
        out.append(_RECORD.pack(it.frame, 1 if it.autocontinue else 0, it.command, *it.params,
                                it.x_wire, it.y_wire, it.z))
    return b"".join(out)


def unpack_plan(payload: bytes) -> tuple[tuple[MissionItem, ...], ...]:
    """(mission, fence, rally) of a payload; format 1 payloads hold a mission only."""
    if len(payload) < _HEADER_V1.size:
        raise MissionStoreError(f"mission payload of {len(payload)} bytes has no header")
    version, record_bytes = payload[0], payload[1]
    if version not in (1, FORMAT_VERSION) or record_bytes != RECORD_BYTES:
        raise MissionStoreError(f"mission format {version}/{record_bytes}, this firmware reads "
                                f"1..{FORMAT_VERSION}/{RECORD_BYTES}")
    if version == 1:
        head, counts = _HEADER_V1.size, (_HEADER_V1.unpack_from(payload)[2], 0, 0)
    elif len(payload) < _HEADER.size:
        raise MissionStoreError(f"mission payload of {len(payload)} bytes has no header")
    else:
        head, counts = _HEADER.size, _HEADER.unpack_from(payload)[2:]
    if len(payload) != head + sum(counts) * RECORD_BYTES:
        raise MissionStoreError(f"mission payload of {len(payload)} bytes does not hold "
                                f"{'+'.join(map(str, counts))} items")
    out, off = [], head
    for count in counts:
        items = []
        for seq in range(count):
            frame, auto, command, p1, p2, p3, p4, x, y, z = _RECORD.unpack_from(payload, off)
            off += RECORD_BYTES
            items.append(MissionItem(seq, frame, command, (p1, p2, p3, p4), x, y, z, bool(auto)))
        out.append(tuple(items))
    return tuple(out)


def unpack_items(payload: bytes) -> tuple[MissionItem, ...]:
    return unpack_plan(payload)[MISSION]


class _Plan:
    """What both stores share: the plan last read or written, the room each type has, one write."""
    capacity: int
    board: str
    _plan: list | None = None

    def free(self, mission_type: int = MISSION) -> int:
        """Items of ``mission_type`` that fit beside the other two types stored now."""
        plan = self._current()
        others = sum(len(p) for t, p in enumerate(plan) if t != mission_type)
        cap = {FENCE: FENCE_MAX, RALLY: RALLY_MAX}.get(mission_type, self.capacity)
        return max(0, min(cap, self.capacity - others))

    def save(self, items, mission_type: int = MISSION) -> None:
        """Store ``items`` as the plan's ``mission_type``, the other two kept."""
        items = tuple(items)
        free = self.free(mission_type)
        if len(items) > free:
            name = "items" if mission_type == MISSION else TYPE_NAMES.get(mission_type, "items")
            others = sum(len(p) for t, p in enumerate(self._current()) if t != mission_type)
            if free == self.capacity - others and others:
                limit = f"the {self.board} holds {self.capacity} items in all, {others} of the other " \
                        f"types stored: {free} free"
            else:
                limit = f"the {self.board} holds {free}"
            raise MissionStoreError(f"{len(items)} {name}, {limit}")
        plan = list(self._current())
        plan[mission_type] = items
        self._write(pack_items(*plan))
        self._plan = plan

    def _current(self) -> list:
        if self._plan is None:
            report = self.load()
            self._plan = [report.items, report.fence, report.rally]
        return self._plan

    def _report(self, payload: bytes, status: str, detail: str = "") -> LoadReport:
        try:
            mission, fence, rally = unpack_plan(payload)
        except MissionStoreError as exc:
            self._plan = [(), (), ()]
            return LoadReport((), "corrupt", str(exc))
        self._plan = [mission, fence, rally]
        return LoadReport(mission, status, detail, fence, rally)

    def _write(self, payload: bytes) -> None:
        raise NotImplementedError


def payload_bytes(capacity: int) -> int:
    return _HEADER.size + capacity * RECORD_BYTES


class EepromMissionStore(_Plan):
    """The mission, fence and rally points in the EEPROM image's "mission" area (mega2560)."""

    def __init__(self, eeprom: Eeprom) -> None:
        self.eeprom = eeprom
        self.board = eeprom.board
        self.capacity = (eeprom.capacity("mission") - _HEADER.size) // RECORD_BYTES

    def load(self) -> LoadReport:
        status = self.eeprom.open().areas.get("mission", "bad")
        payload = self.eeprom.read_area("mission")
        if payload is None:
            self._plan = [(), (), ()]
            return LoadReport((), "corrupt" if status == "bad" else "empty",
                              "both copies of the EEPROM mission area are damaged" if status == "bad" else "")
        return self._report(payload, "recovered" if status == "recovered" else "ok")

    def _write(self, payload: bytes) -> None:
        try:
            self.eeprom.write_area("mission", payload)
        except (EepromError, OSError) as exc:
            raise MissionStoreError(f"EEPROM write failed: {exc}") from exc


def dataman_bytes(capacity: int = DATAMAN_ITEMS) -> int:
    """Size of a dataman store of `capacity` items per slot (two slots, whole lines)."""
    return 2 * _dm_slot_bytes(capacity)


def _dm_slot_bytes(capacity: int) -> int:
    return -(-(_DM_SLOT.size + payload_bytes(capacity)) // _LINE_BYTES) * _LINE_BYTES


class DatamanStore(_Plan):
    """The mission, fence and rally points in a dataman-like store of two slots (pixhawk; PX4
    keeps them on the microSD)."""

    def __init__(self, storage, board: str = "pixhawk", capacity: int = DATAMAN_ITEMS) -> None:
        if storage.size != dataman_bytes(capacity):
            raise ValueError(f"a dataman store of {capacity} items needs {dataman_bytes(capacity)} bytes, "
                             f"got {storage.size}")
        self.storage = storage
        self.board = board
        self.capacity = capacity
        slot = _dm_slot_bytes(capacity)
        self._slots = (0, slot)

    def load(self) -> LoadReport:
        best, damaged = self._scan()
        if best is None:
            self._plan = [(), (), ()]
            if damaged:
                return LoadReport((), "corrupt", "both dataman mission slots fail their CRC")
            return LoadReport((), "empty")
        return self._report(best[2], "recovered" if damaged else "ok",
                            "one dataman mission slot fails its CRC" if damaged else "")

    def _write(self, payload: bytes) -> None:
        best, _ = self._scan()
        seq = 1 if best is None else best[1] + 1
        target = self._slots[1] if best is not None and best[0] == self._slots[0] else self._slots[0]
        head = _DM_SLOT.pack(_DM_TAG, seq, len(payload), 0)[:12]
        crc = zlib.crc32(head + payload)
        try:
            self.storage.write_block(target, head + struct.pack("<I", crc) + payload)
            self.storage.flush()
        except OSError as exc:
            raise MissionStoreError(f"dataman write failed: {exc}") from exc

    def _scan(self):
        """((slot offset, sequence, payload) of the newest valid slot or None, damaged slot count)."""
        valid, damaged = [], 0
        for off in self._slots:
            raw = self.storage.read_block(off, _DM_SLOT.size)
            if raw == b"\xff" * _DM_SLOT.size:
                continue                                  # never written
            tag, seq, length, crc = _DM_SLOT.unpack(raw)
            if tag != _DM_TAG or length > payload_bytes(self.capacity):
                damaged += 1
                continue
            payload = self.storage.read_block(off + _DM_SLOT.size, length)
            if zlib.crc32(raw[:12] + payload) != crc:
                damaged += 1
                continue
            valid.append((off, seq, payload))
        return (max(valid, key=lambda v: v[1]) if valid else None), damaged

