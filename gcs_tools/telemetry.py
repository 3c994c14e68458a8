"""Shared telemetry decoding for ``quadsitl watch``, ``record`` and ``inspect``.

* names: PX4 flight mode (pymavlink's ``mode_string_v10``), armed flag, enum names without
  their prefix (``MAV_STATE_ACTIVE`` -> ``ACTIVE``), STATUSTEXT severities;
* time: a message's own vehicle time (``time_boot_ms`` / boot-based ``time_usec``) and a
  per-vehicle clock for messages that carry none (HEARTBEAT, SYS_STATUS, BATTERY_STATUS);
* link quality: MAVLink sequence-number gaps per (sysid, compid), as pymavlink's
  ``mav_loss``/``mav_count`` but per sender and resettable;
* the .tlog format: each record is an 8-byte big-endian microsecond wall-clock stamp followed
  by one raw MAVLink 1/2 frame (what MAVProxy and QGroundControl write). :class:`TlogReader`
  reads it record by record, counts corrupt bytes and resynchronises, and stops cleanly at a
  truncated last record.
"""
from __future__ import annotations

import time
import mmap
import struct
from collections import deque
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mavlink

from .link import is_autopilot_heartbeat

M = mavlink

TLOG_STAMP = struct.Struct(">Q")            # microseconds since the UNIX epoch, big-endian
MARKER_V1, MARKER_V2 = 0xFE, 0xFD
# time_usec fields are either since boot or since the UNIX epoch (GPS_RAW_INT may be either);
# 1e12 us is 11.6 days since boot, far below any epoch time (1.7e15 us in 2023)
BOOT_TIME_LIMIT_US = 1e12
RESYNC_WINDOW_S = 3 * 24 * 3600.0   # a resynchronised record's stamp is this close to the last (as pymavlink)


# -- names ---------------------------------------------------------------------------------
def enum_name(enum: str, value: int, prefix: str | None = None) -> str:
    """Name of ``value`` in MAVLink enum ``enum`` without its common prefix (``str(value)`` if unknown)."""
    entries = M.enums.get(enum, {})
    if value not in entries:
        return str(value)
    name = entries[value].name
    prefix = enum + "_" if prefix is None else prefix
    return name[len(prefix):] if name.startswith(prefix) else name


def severity_name(severity: int) -> str:
    return enum_name("MAV_SEVERITY", severity)


# PX4 sub-modes pymavlink names only by their main mode: (main, sub) of custom_mode -> name
PX4_SUB_MODE_NAMES = {(3, 1): "ORBIT"}      # POSCTL.ORBIT (px4_custom_mode.h): the circle


def mode_name(heartbeat) -> str:
    """Flight mode of a HEARTBEAT: PX4 custom_mode main/sub decoded by pymavlink (``LOITER``, ``MISSION``)."""
    main_sub = ((heartbeat.custom_mode >> 16) & 0xFF, (heartbeat.custom_mode >> 24) & 0xFF)
    if heartbeat.autopilot == M.MAV_AUTOPILOT_PX4 and main_sub in PX4_SUB_MODE_NAMES:
        return PX4_SUB_MODE_NAMES[main_sub]
    return mavutil.mode_string_v10(heartbeat)


def is_armed(heartbeat) -> bool:
    return bool(heartbeat.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)


# messages sent once per instance (battery pack): summarised per instance, as pymavlink's
# ardupilotmega dialect marks them with an instance field
INSTANCE_FIELDS = {"BATTERY_STATUS": "id"}


def series_name(msg) -> str:
    """The message name, with the instance for per-instance messages (``BATTERY_STATUS[1]``)."""
    name = msg.get_type()
    field_name = INSTANCE_FIELDS.get(name)
    return f"{name}[{getattr(msg, field_name)}]" if field_name else name


# -- time ----------------------------------------------------------------------------------
def own_vehicle_time_s(msg) -> float | None:
    """The vehicle time a message carries itself [s since boot], or None.

    ``time_boot_ms`` where the message has it; else ``time_usec`` when it counts from boot
    (not from the UNIX epoch)."""
    d = msg.__dict__
    if "time_boot_ms" in d:
        return d["time_boot_ms"] * 1e-3
    t = d.get("time_usec")
    if t is not None and 0 < t < BOOT_TIME_LIMIT_US:
        return t * 1e-6
    return None


class VehicleTimeline:
    """Vehicle time [s since boot] for every message of a stream, per sender.

    A message that carries its own time keeps it. One that does not (HEARTBEAT, SYS_STATUS,
    STATUSTEXT, BATTERY_STATUS) is placed by linear interpolation of its wall stamp between
    the sender's timed messages before and after it, so it waits for the next timed one:
    lockstep SITL runs sim time several times faster than the wall clock the tlog stamps,
    and a rate measured on wall stamps would be that many times too high. Untimed messages
    before the sender's first timed one, and those left at :meth:`flush`, are placed with the
    sender's mean vehicle/wall ratio; without one (a single timed message) they get None.
    """

    def __init__(self):
        self._first: dict[int, tuple[float, float]] = {}     # sysid -> (vehicle s, wall s) of its first timed message
        self._last: dict[int, tuple[float, float]] = {}
        self._pending: dict[int, list] = {}                  # untimed, after the last timed message
        self._early: dict[int, list] = {}                    # untimed, before the first timed message

    def add(self, msg) -> list[tuple[object, float | None]]:
        """The (message, vehicle time) pairs that can be placed now (possibly none), in arrival
        order per sender."""
        sysid = msg.get_srcSystem()
        wall = getattr(msg, "_timestamp", None)
        own = own_vehicle_time_s(msg)
        if wall is None:          # nothing to place it by
            last = self._last.get(sysid)
            return [(msg, own if own is not None else (last[0] if last else None))]
        if own is None:
            (self._pending if sysid in self._last else self._early).setdefault(sysid, []).append(msg)
            return []
        prev = self._last.get(sysid)
        out = []
        if prev is None:
            self._first[sysid] = (own, wall)
        else:
            out = [(m, self._between(prev, own, wall, m._timestamp)) for m in self._pending.pop(sysid, [])]
        self._last[sysid] = (own, wall)
        if sysid in self._early and self._ratio(sysid) is not None:
            out = [(m, self._extrapolate(sysid, self._first[sysid], m._timestamp))
                   for m in self._early.pop(sysid)] + out
        out.append((msg, own))
        return out

    def flush(self) -> list[tuple[object, float | None]]:
        """Place the messages still waiting (those after the last timed message)."""
        out = []
        for waiting in (self._early, self._pending):
            for sysid, msgs in waiting.items():
                anchor = self._first[sysid] if waiting is self._early and sysid in self._first else self._last.get(sysid)
                out += [(m, self._extrapolate(sysid, anchor, m._timestamp)) for m in msgs]
            waiting.clear()
        return out

    def _ratio(self, sysid: int) -> float | None:
        """Mean vehicle seconds per wall second of the sender so far (None before two timed messages)."""
        (v0, w0), (v1, w1) = self._first.get(sysid, (0, 0)), self._last.get(sysid, (0, 0))
        return (v1 - v0) / (w1 - w0) if w1 > w0 and v1 > v0 else None

    def _extrapolate(self, sysid: int, anchor, wall: float) -> float | None:
        ratio = self._ratio(sysid)
        if anchor is None or ratio is None:
            return None
        return max(anchor[0] + (wall - anchor[1]) * ratio, 0.0)

    @staticmethod
    def _between(prev, own: float, wall: float, at: float) -> float:
        pv, pw = prev
        if wall <= pw or own < pv:     # no wall span to interpolate over, or a reboot
            return own
        return min(max(pv + (at - pw) * (own - pv) / (wall - pw), pv), own)


# -- link quality --------------------------------------------------------------------------
@dataclass
class SeqCounter:
    """Received and lost frames of one sender, from gaps in the 8-bit MAVLink sequence number."""
    received: int = 0
    lost: int = 0
    last_seq: int | None = None

    def add(self, seq: int) -> None:
        if self.last_seq is not None:
            gap = (seq - self.last_seq - 1) % 256
            # a repeated seq (gap 255) is a duplicate, not 255 losses
            if gap != 255:
                self.lost += gap
        self.last_seq = seq
        self.received += 1

    @property
    def loss_fraction(self) -> float:
        total = self.received + self.lost
        return self.lost / total if total else 0.0


class LinkQuality:
    """Loss per (sysid, compid) sender, message rate over a sliding window, heartbeat age."""

    def __init__(self, window_s: float = 2.0):
        self.window_s = window_s
        self.senders: dict[tuple[int, int], SeqCounter] = {}
        self.stamps: deque[float] = deque()
        self.count = 0
        self.bad_data = 0
        self.last_heartbeat_s: dict[int, float] = {}

    def add(self, msg, now_s: float) -> None:
        if msg.get_type() == "BAD_DATA":
            self.bad_data += 1
            return
        self.count += 1
        self.stamps.append(now_s)
        if msg.get_msgId() >= 0:        # unknown message ids have no trustworthy header
            key = (msg.get_srcSystem(), msg.get_srcComponent())
            self.senders.setdefault(key, SeqCounter()).add(msg.get_seq())
        if is_autopilot_heartbeat(msg):
            self.last_heartbeat_s[msg.get_srcSystem()] = now_s

    def rate_hz(self, now_s: float) -> float:
        """Messages per second over the last ``window_s`` (or since the first message)."""
        cut = now_s - self.window_s
        while self.stamps and self.stamps[0] < cut:
            self.stamps.popleft()
        if not self.stamps:
            return 0.0
        span = min(self.window_s, max(now_s - self.stamps[0], 1e-3))
        return len(self.stamps) / span

    def loss(self, sysid: int | None = None) -> tuple[int, int]:
        """(received, lost) over the senders of ``sysid`` (all senders if None)."""
        rx = lost = 0
        for (s, _), c in self.senders.items():
            if sysid is None or s == sysid:
                rx, lost = rx + c.received, lost + c.lost
        return rx, lost

    def heartbeat_age_s(self, sysid: int, now_s: float) -> float | None:
        t = self.last_heartbeat_s.get(sysid)
        return None if t is None else now_s - t


# -- .tlog reading -------------------------------------------------------------------------
@dataclass
class BadData:
    """A run of bytes in a tlog that is not a valid record (looks like pymavlink's BAD_DATA)."""
    offset: int
    nbytes: int
    _timestamp: float | None = None

    def get_type(self) -> str:
        return "BAD_DATA"


@dataclass
class TlogTotals:
    records: int = 0
    bad_chunks: int = 0
    bad_bytes: int = 0
    truncated_bytes: int = 0      # an incomplete last record (the logger was killed mid-write)
    unknown: int = 0              # frames with a message id outside the common dialect
    first_stamp_s: float | None = None
    last_stamp_s: float | None = None


def _frame_length(buf, at: int) -> int | None:
    """Length of the MAVLink frame starting at ``at`` from its header, or None if no marker there."""
    marker = buf[at]
    if marker not in (MARKER_V1, MARKER_V2):
        return None
    if at + 2 >= len(buf):            # the header itself is cut off: longer than what is left
        return len(buf)
    if marker == MARKER_V1:
        return 8 + buf[at + 1]
    signed = buf[at + 2] & M.MAVLINK_IFLAG_SIGNED
    return 12 + buf[at + 1] + (M.MAVLINK_SIGNATURE_BLOCK_LEN if signed else 0)


class TlogReader:
    """Iterate over the messages of a .tlog; corrupt runs come out as :class:`BadData`.

    Each message gets ``_timestamp`` (the record's wall stamp [s]) as pymavlink's log readers
    set it. A record whose frame does not decode (bad marker, bad CRC) starts a corrupt run:
    the reader scans forward to the next offset holding a plausible stamp, a marker and a
    frame that decodes with a good CRC, and reports the skipped bytes. An incomplete last
    record ends the iteration and is counted in ``totals.truncated_bytes``.
    """

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.totals = TlogTotals()
        self._mav = M.MAVLink(None)
        self._mav.robust_parsing = True

    def __iter__(self) -> Iterator:
        with open(self.path, "rb") as f:
            size = f.seek(0, 2)
            if size == 0:
                return
            with mmap.mmap(f.fileno(), size, access=mmap.ACCESS_READ) as buf:
                yield from self._records(buf, size)

    def _decode(self, buf, at: int, size: int, strict: bool):
        """(message, record length) of the record at ``at``; (None, n) if corrupt; (None, -1) if cut off."""
        if at + 8 >= size:
            return None, -1
        n = _frame_length(buf, at + 8)
        if n is None:
            return None, 0
        if at + 8 + n > size:
            return None, -1
        try:
            msg = self._mav.decode(bytearray(buf[at + 8:at + 8 + n]))
        except (M.MAVError, struct.error, IndexError, ValueError, TypeError):
            return None, 0
        if strict and msg.get_msgId() < 0:          # unknown ids skip the CRC check: no evidence
            return None, 0
        (stamp_us,) = TLOG_STAMP.unpack_from(buf, at)
        msg._timestamp = stamp_us * 1e-6
        return msg, 8 + n

    def _plausible_stamp(self, buf, at: int) -> bool:
        (stamp_us,) = TLOG_STAMP.unpack_from(buf, at)
        last = self.totals.last_stamp_s
        return stamp_us > 0 and (last is None or abs(stamp_us * 1e-6 - last) <= RESYNC_WINDOW_S)

    def _resync(self, buf, start: int, size: int) -> int:
        """Offset of the next good record after ``start`` (``size`` if none)."""
        at = start
        while True:
            # a record's marker sits 8 bytes after its start: jump from marker to marker
            hits = [h for h in (buf.find(b"\xfd", at + 8), buf.find(b"\xfe", at + 8)) if h >= 0]
            if not hits:
                return size
            at = min(hits) - 8
            if self._plausible_stamp(buf, at):
                msg, n = self._decode(buf, at, size, strict=True)
                if msg is not None:
                    return at
            at += 1

    def _records(self, buf, size: int):
        t = self.totals
        at = 0
        while at < size:
            msg, n = self._decode(buf, at, size, strict=False)
            if msg is not None:
                t.records += 1
                t.unknown += msg.get_msgId() < 0
                t.first_stamp_s = msg._timestamp if t.first_stamp_s is None else t.first_stamp_s
                t.last_stamp_s = msg._timestamp
                at += n
                yield msg
                continue
            if n == -1 and at + 8 < size and buf[at + 8] in (MARKER_V1, MARKER_V2) and self._plausible_stamp(buf, at):
                t.truncated_bytes = size - at
                return
            nxt = self._resync(buf, at, size)
            if nxt >= size and at + 8 >= size:        # fewer than a stamp and a marker left: cut off
                t.truncated_bytes = size - at
                return
            t.bad_chunks += 1
            t.bad_bytes += nxt - at
            yield BadData(at, nxt - at, t.last_stamp_s)
            at = nxt


def write_tlog_record(f, msg, stamp_s: float) -> None:
    """Append one tlog record: the stamp in microseconds with the two low bits clear (MAVProxy
    keeps them for a link number), then the frame exactly as received."""
    f.write(TLOG_STAMP.pack(int(stamp_s * 1e6) & ~3) + bytes(msg.get_msgbuf()))


# -- message sources -----------------------------------------------------------------------
def live_messages(link, duration_s: float | None = None, should_stop=lambda: False, tick_s: float = 0.2):
    """Every message a live :class:`gcs_tools.link.Link` receives, BAD_DATA and all senders
    included, for ``duration_s`` of wall time (monotonic) or until ``should_stop()``.

    A hook on the pymavlink connection sees each parsed frame while ``link.recv`` drives the
    socket (and sends the link's GCS heartbeats). Yields None at least every ``tick_s`` so a
    caller can refresh a display while the link is quiet."""
    pending: list = []

    def hook(_conn, msg):
        pending.append(msg)

    link.conn.message_hooks.append(hook)
    try:
        deadline = None if duration_s is None else time.monotonic() + duration_s
        while not should_stop():
            left = tick_s if deadline is None else min(tick_s, deadline - time.monotonic())
            if left <= 0:
                break
            link.recv(None, timeout_s=left)
            batch, pending[:] = list(pending), []
            yield from batch
            yield None
    finally:
        link.conn.message_hooks.remove(hook)


def is_tlog_path(master: str) -> bool:
    """A --master naming an existing file is a log (pymavlink's own rule)."""
    return Path(master).is_file()
