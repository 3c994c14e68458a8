"""Read a telemetry log (.tlog) into a :class:`gcs_tools.flightlog.FlightLog` of one vehicle.

Time base: the vehicle's own clock, never the tlog's wall-clock stamps (lockstep SITL runs
sim time several times faster than real time). ``time_boot_ms`` messages set the clock;
``time_usec`` messages (SERVO_OUTPUT_RAW's uint32 wraps every 71.6 min, HIL_STATE_QUATERNION
is the plant's clock) keep their own stamp when it agrees with the clock within
``CLOCK_AGREEMENT_S``; messages without a stamp (HEARTBEAT, BATTERY_STATUS, STATUSTEXT, ...)
get the latest clock value before them. A reboot (``time_boot_ms`` going back) continues the
time axis from where it was, so ``time_s`` never decreases.
"""
from __future__ import annotations

import struct
from collections import Counter
from pathlib import Path

import numpy as np
from pymavlink import mavutil

from .file_limits import TLOG_MAX_BYTES, check_size
from .flightlog import Event, FlightLog, FlightLogError, Series
from .link import is_autopilot_heartbeat

__all__ = ["load"]

CLOCK_AGREEMENT_S = 2.0          # a time_usec stamp further than this from the clock is not boot time
REBOOT_STEP_S = 1.0              # time_boot_ms going back by more than this is a reboot
REBOOT_GAP_S = 0.001             # where the new boot's first sample goes after the old boot's last
SERVO_WRAP_S = 2 ** 32 / 1e6     # SERVO_OUTPUT_RAW.time_usec is a uint32


class _Clock:
    """The vehicle time axis, kept monotonic across reboots."""

    def __init__(self):
        self.raw_s: float | None = None       # last time_boot_ms seen, s
        self.offset_s = 0.0                   # added after each reboot

    @property
    def now_s(self) -> float | None:
        return None if self.raw_s is None else self.raw_s + self.offset_s

    def boot_ms(self, ms: int) -> float:
        raw = ms / 1000.0
        if self.raw_s is not None and raw < self.raw_s - REBOOT_STEP_S:
            # the new boot starts just after the last sample of the old one (the gap is unknown)
            self.offset_s += self.raw_s + REBOOT_GAP_S - raw
        self.raw_s = raw
        return raw + self.offset_s

    def usec(self, usec: int, wrap_s: float | None = None) -> float | None:
        """A message's own time_usec on the axis, or the clock when it does not agree."""
        now = self.now_s
        if now is None:
            return None
        t = usec / 1e6 + self.offset_s
        if wrap_s is not None:
            t += round((now - t) / wrap_s) * wrap_s
        return t if abs(t - now) <= CLOCK_AGREEMENT_S else now


def _message_time(clock: _Clock, msg) -> float | None:
    if hasattr(msg, "time_boot_ms"):
        return clock.boot_ms(msg.time_boot_ms)
    if msg.get_type() == "SERVO_OUTPUT_RAW":
        return clock.usec(msg.time_usec, SERVO_WRAP_S)
    if msg.get_type() == "HIL_STATE_QUATERNION":
        return clock.usec(msg.time_usec)
    return clock.now_s


def _numeric_fields(msg) -> dict[str, object]:
    out = {}
    for name in msg.get_fieldnames():
        v = getattr(msg, name)
        if isinstance(v, (int, float)):
            out[name] = v
        elif isinstance(v, (list, tuple)) and v and isinstance(v[0], (int, float)):
            out[name] = list(v)
    return out



def load(path, *, system_id: int | None = None) -> FlightLog:
    """Read a .tlog into a :class:`FlightLog` of one vehicle.

    ``system_id`` picks the vehicle; by default the first autopilot whose HEARTBEAT is in the
    log (without any, the sender of most messages that is not a GCS). Corrupt bytes are
    skipped (pymavlink resynchronises); a truncated last record is ignored. The file is read
    record by record, but every message's fields are kept, so a log over ``TLOG_MAX_BYTES``
    (file_limits) is refused before it is opened. Raises FlightLogError for a missing file, a
    file over that cap or a log with no autopilot in it.
    """
    path = Path(path)
    if not path.is_file():
        raise FlightLogError(f"cannot read {path}: no such file")
    check_size(path, TLOG_MAX_BYTES, "tlog", lambda reason: FlightLogError(
        f"{path}: {reason} (a flight log keeps every message in memory)"))
    try:
        conn = mavutil.mavlink_connection(str(path), dialect="common", notimestamps=False)
    except Exception as exc:         # pymavlink raises what the file layer raises
        raise FlightLogError(f"cannot read {path}: {exc}") from exc
    rows: dict[str, list] = {}
    times: dict[str, list] = {}
    heartbeats: list[tuple[float | None, object]] = []
    texts: list[tuple[float | None, int, str]] = []
    pending: list = []               # messages before the first autopilot heartbeat, if no id given
    clock = _Clock()
    sysid = system_id

    def take(msg):
        t = _message_time(clock, msg)
        kind = msg.get_type()
        if kind == "HEARTBEAT":
            heartbeats.append((t, msg))
        if kind == "STATUSTEXT":
            texts.append((t, msg.severity, msg.text))
        rows.setdefault(kind, []).append(_numeric_fields(msg))
        times.setdefault(kind, []).append(t)

    try:
        while True:
            try:
                msg = conn.recv_match()
            except (struct.error, ValueError, IndexError):   # a cut-off last record
                break
            if msg is None:
                break
            kind = msg.get_type()
            if kind == "BAD_DATA":
                continue
            if sysid is None:
                if kind == "HEARTBEAT" and is_autopilot_heartbeat(msg):
                    sysid = msg.get_srcSystem()
                    for m in pending:
                        if m.get_srcSystem() == sysid:
                            take(m)
                    pending.clear()
                else:
                    pending.append(msg)
                    continue
            if msg.get_srcSystem() != sysid:
                continue
            if kind == "HEARTBEAT" and not is_autopilot_heartbeat(msg):
                continue             # another component of the vehicle (a camera, a gimbal)
            take(msg)
    finally:
        conn.close()
    if sysid is None and system_id is None and pending:
        # no autopilot heartbeat (a cut log): the sender of most messages that is not a GCS
        gcs = {m.get_srcSystem() for m in pending if m.get_type() == "HEARTBEAT" and not is_autopilot_heartbeat(m)}
        senders = Counter(m.get_srcSystem() for m in pending if m.get_srcSystem() not in gcs)
        if senders:
            sysid = senders.most_common(1)[0][0]
            for m in pending:
                if m.get_srcSystem() == sysid:
                    take(m)
    if sysid is None or not rows:
        who = f"system {system_id}" if system_id is not None else "an autopilot"
        raise FlightLogError(f"{path}: no MAVLink messages from {who} in the log")
    first_t = next((t for ts in times.values() for t in ts if t is not None), None)
    if first_t is None:
        raise FlightLogError(f"{path}: no message with a vehicle time stamp (time_boot_ms) in the log")

    def fill(t):
        # messages before the first time stamp: the start of the axis
        return first_t if t is None else t

    series = {kind: _to_series([fill(t) for t in times[kind]], rows[kind]) for kind in rows}
    return FlightLog(path, sysid, series, [(fill(t), hb) for t, hb in heartbeats],
                     [Event(fill(t), sev, text) for t, sev, text in texts])


def _to_series(times: list[float], rows: list[dict]) -> Series:
    t = np.asarray(times, dtype=float)
    names = rows[0].keys()
    cols = {}
    for name in names:
        vals = [r.get(name) for r in rows]
        try:
            cols[name] = np.asarray(vals, dtype=float)
        except (TypeError, ValueError):    # a field that changed shape (mixed MAVLink 1/2 lengths)
            continue
    return Series(t, cols)
