"""A telemetry log (.tlog) as numpy arrays on the vehicle's clock.

:func:`load` reads every message one autopilot sent into a :class:`FlightLog`: per message
type a :class:`Series` (``time_s`` plus one array per field, in MAVLink units), plus the
accessors a flight report needs in SI units and NED (``estimate_position``,
``estimate_attitude``, ``reference``, ``truth``, ``motors``, ``batteries``, ``modes``,
``status_texts``, ``mission_events``). An accessor returns None when the log lacks its
message, so a report can skip that part with a note.

Time base: the vehicle's own clock, never the tlog's wall-clock stamps (lockstep SITL runs
sim time several times faster than real time). ``time_boot_ms`` messages set the clock;
``time_usec`` messages (SERVO_OUTPUT_RAW's uint32 wraps every 71.6 min, HIL_STATE_QUATERNION
is the plant's clock) keep their own stamp when it agrees with the clock within
``CLOCK_AGREEMENT_S``; messages without a stamp (HEARTBEAT, BATTERY_STATUS, STATUSTEXT, ...)
get the latest clock value before them. A reboot (``time_boot_ms`` going back) continues the
time axis from where it was, so ``time_s`` never decreases.

:class:`TlogRecorder` writes such a log from a live pymavlink connection: pymavlink's own
``setup_logfile`` only records on serial/TCP links, not on ``udpin`` (``mavudp.recv_msg`` never
writes it).
"""
from __future__ import annotations

import math
import struct
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pymavlink import mavutil

from quadsitl_common.esc import pulse_us_to_volts
from quadsitl_common.geodesy import EARTH_RADIUS_M, geodetic_to_ned

from .link import is_autopilot_heartbeat

M = mavutil.mavlink
CLOCK_AGREEMENT_S = 2.0          # a time_usec stamp further than this from the clock is not boot time
REBOOT_STEP_S = 1.0              # time_boot_ms going back by more than this is a reboot
REBOOT_GAP_S = 0.001             # where the new boot's first sample goes after the old boot's last
SERVO_WRAP_S = 2 ** 32 / 1e6     # SERVO_OUTPUT_RAW.time_usec is a uint32
MOTORS = 4
UINT16_UNSET = 65535             # BATTERY_STATUS.voltages: cell not present


class FlightLogError(Exception):
    """The file is not a readable telemetry log of a vehicle; the message says why."""


@dataclass(frozen=True)
class Series:
    """One message type (or a derived signal): ``time_s`` [vehicle s] and named columns."""
    time_s: np.ndarray
    columns: dict[str, np.ndarray]

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    def __contains__(self, name: str) -> bool:
        return name in self.columns

    def __len__(self) -> int:
        return int(self.time_s.size)

    def between(self, t1_s: float | None, t2_s: float | None) -> "Series":
        m = np.ones(self.time_s.shape, dtype=bool)
        if t1_s is not None:
            m &= self.time_s >= t1_s
        if t2_s is not None:
            m &= self.time_s <= t2_s
        return Series(self.time_s[m], {k: v[m] for k, v in self.columns.items()})

    def at(self, time_s: np.ndarray, name: str) -> np.ndarray:
        """Column ``name`` linearly interpolated at ``time_s`` (held at the ends)."""
        return np.interp(time_s, self.time_s, self.columns[name])


@dataclass(frozen=True)
class ModeSpan:
    """A stretch of time in one flight mode, from HEARTBEAT."""
    t_start_s: float
    t_end_s: float
    mode: str
    armed: bool


@dataclass(frozen=True)
class Event:
    """A timed text: STATUSTEXT (severity as MAV_SEVERITY) or a mission event."""
    time_s: float
    severity: int
    text: str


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


class FlightLog:
    """Every message one vehicle sent, by type; built by :func:`load`."""

    def __init__(self, path: Path, system_id: int, series: dict[str, Series],
                 heartbeats: list[tuple[float, object]], texts: list[Event]):
        self.path = path
        self.system_id = system_id
        self.series = series
        self._heartbeats = heartbeats
        self._texts = texts

    # -- raw access ----------------------------------------------------------------------
    def has(self, msg_type: str) -> bool:
        return msg_type in self.series and len(self.series[msg_type]) > 0

    def get(self, msg_type: str) -> Series | None:
        return self.series.get(msg_type) if self.has(msg_type) else None

    @property
    def types(self) -> list[str]:
        return sorted(self.series)

    @property
    def time_span_s(self) -> tuple[float, float]:
        ts = [s.time_s for s in self.series.values() if len(s)]
        return (min(float(t[0]) for t in ts), max(float(t[-1]) for t in ts)) if ts else (math.nan, math.nan)

    # -- the estimator ---------------------------------------------------------------------
    def estimate_position(self) -> Series | None:
        """LOCAL_POSITION_NED: n_m, e_m, d_m, vn_m_s, ve_m_s, vd_m_s (estimate, local origin)."""
        s = self.get("LOCAL_POSITION_NED")
        if s is None:
            return None
        return Series(s.time_s, {"n_m": s["x"], "e_m": s["y"], "d_m": s["z"],
                                 "vn_m_s": s["vx"], "ve_m_s": s["vy"], "vd_m_s": s["vz"]})

    def estimate_attitude(self) -> Series | None:
        """ATTITUDE: roll_rad, pitch_rad, yaw_rad (Z-Y-X), p_rad_s, q_rad_s, r_rad_s (FRD)."""
        s = self.get("ATTITUDE")
        if s is None:
            return None
        return Series(s.time_s, {"roll_rad": s["roll"], "pitch_rad": s["pitch"], "yaw_rad": s["yaw"],
                                 "p_rad_s": s["rollspeed"], "q_rad_s": s["pitchspeed"], "r_rad_s": s["yawspeed"]})

    # -- the controller's reference ----------------------------------------------------------
    def reference(self) -> Series | None:
        """POSITION_TARGET_LOCAL_NED: n_m, e_m, d_m, vn/ve/vd_m_s, an/ae/ad_m_s2, yaw_rad,
        yaw_rate_rad_s; fields the type_mask marks as ignored are NaN."""
        s = self.get("POSITION_TARGET_LOCAL_NED")
        if s is None:
            return None
        mask = s["type_mask"].astype(int)
        groups = [  # (type_mask bit, output column, message field)
            ("X", "n_m", "x"), ("Y", "e_m", "y"), ("Z", "d_m", "z"),
            ("VX", "vn_m_s", "vx"), ("VY", "ve_m_s", "vy"), ("VZ", "vd_m_s", "vz"),
            ("AX", "an_m_s2", "afx"), ("AY", "ae_m_s2", "afy"), ("AZ", "ad_m_s2", "afz"),
            ("YAW", "yaw_rad", "yaw"), ("YAW_RATE", "yaw_rate_rad_s", "yaw_rate")]
        groups = [(getattr(M, f"POSITION_TARGET_TYPEMASK_{bit}_IGNORE"), out, f) for bit, out, f in groups]
        cols = {out: np.where(mask & bit, np.nan, s[field]) for bit, out, field in groups}
        return Series(s.time_s, cols)

    def attitude_target(self) -> Series | None:
        """ATTITUDE_TARGET: the attitude the controller steers to, roll_rad, pitch_rad, yaw_rad."""
        s = self.get("ATTITUDE_TARGET")
        if s is None:
            return None
        roll, pitch, yaw = quaternion_to_euler(s["q"])
        return Series(s.time_s, {"roll_rad": roll, "pitch_rad": pitch, "yaw_rad": yaw})

    # -- the plant's truth ---------------------------------------------------------------------
    def local_origin(self) -> tuple[float, float, float] | None:
        """(lat deg, lon deg, alt m AMSL) of the estimator's local NED origin.

        From HOME_POSITION (geodetic home and its local x, y, z), else from GLOBAL_POSITION_INT
        and LOCAL_POSITION_NED samples with the same time_boot_ms (median over the pairs).
        """
        home = self.get("HOME_POSITION")
        if home is not None:
            lat, lon, alt = home["latitude"][-1] / 1e7, home["longitude"][-1] / 1e7, home["altitude"][-1] / 1e3
            n, e, d = home["x"][-1], home["y"][-1], home["z"][-1]
            return _origin_from(lat, lon, alt, n, e, d)
        g, loc = self.get("GLOBAL_POSITION_INT"), self.get("LOCAL_POSITION_NED")
        if g is None or loc is None:
            return None
        common, ig, il = np.intersect1d(g.time_s, loc.time_s, return_indices=True)
        if common.size == 0:
            return None
        origins = np.array([_origin_from(g["lat"][i] / 1e7, g["lon"][i] / 1e7, g["alt"][i] / 1e3,
                                         loc["x"][j], loc["y"][j], loc["z"][j]) for i, j in zip(ig, il)])
        return tuple(float(v) for v in np.median(origins, axis=0))

    def truth(self) -> Series | None:
        """HIL_STATE_QUATERNION relayed by the vehicle (the plant's state): n_m, e_m, d_m about
        the estimator's local origin, vn/ve/vd_m_s, roll/pitch/yaw_rad, p/q/r_rad_s.
        None when the log has no truth (or no origin to place it)."""
        s = self.get("HIL_STATE_QUATERNION")
        origin = self.local_origin()
        if s is None or origin is None:
            return None
        ned = np.array([geodetic_to_ned(la / 1e7, lo / 1e7, al / 1e3, origin)
                        for la, lo, al in zip(s["lat"], s["lon"], s["alt"])]).reshape(-1, 3)
        roll, pitch, yaw = quaternion_to_euler(s["attitude_quaternion"])
        return Series(s.time_s, {"n_m": ned[:, 0], "e_m": ned[:, 1], "d_m": ned[:, 2],
                                 "vn_m_s": s["vx"] / 100.0, "ve_m_s": s["vy"] / 100.0, "vd_m_s": s["vz"] / 100.0,
                                 "roll_rad": roll, "pitch_rad": pitch, "yaw_rad": yaw,
                                 "p_rad_s": s["rollspeed"], "q_rad_s": s["pitchspeed"], "r_rad_s": s["yawspeed"]})

    # -- actuators and power -------------------------------------------------------------------
    def motors(self) -> Series | None:
        """SERVO_OUTPUT_RAW: pwm{i}_us and voltage{i}_v for motors 1-4 (seed numbering).

        The voltage is what the ESC reads from the pulse, V = (pwm - 750)/250 above 1000 us
        (Velosa 2011 eq. 6.62 inverse, ``quadsitl_common.esc.pulse_us_to_volts``)."""
        s = self.get("SERVO_OUTPUT_RAW")
        if s is None:
            return None
        to_v = np.vectorize(pulse_us_to_volts, otypes=[float])
        cols = {}
        for i in range(1, MOTORS + 1):
            pwm = s[f"servo{i}_raw"].astype(float)
            cols[f"pwm{i}_us"] = pwm
            cols[f"voltage{i}_v"] = to_v(pwm)
        return Series(s.time_s, cols)

    def batteries(self) -> dict[int, Series]:
        """BATTERY_STATUS per pack id: voltage_v (sum of the cells), current_a, remaining
        (fraction, NaN when unknown). Empty when the log has none."""
        s = self.get("BATTERY_STATUS")
        if s is None:
            return {}
        cells = s["voltages"].astype(float)
        cells[cells >= UINT16_UNSET] = np.nan
        voltage = np.nansum(cells, axis=1) / 1000.0
        voltage[np.all(np.isnan(cells), axis=1)] = np.nan
        current = np.where(s["current_battery"] < 0, np.nan, s["current_battery"] / 100.0)
        remaining = np.where(s["battery_remaining"] < 0, np.nan, s["battery_remaining"] / 100.0)
        out = {}
        for pack in np.unique(s["id"]).astype(int):
            m = s["id"] == pack
            out[int(pack)] = Series(s.time_s[m], {"voltage_v": voltage[m], "current_a": current[m],
                                                  "remaining": remaining[m]})
        return out

    # -- what the vehicle did ------------------------------------------------------------------
    def modes(self) -> list[ModeSpan]:
        """Flight-mode spans from the autopilot's HEARTBEAT (PX4 mode names as pymavlink gives them)."""
        spans: list[ModeSpan] = []
        end = self.time_span_s[1]
        for t, hb in self._heartbeats:
            mode = mavutil.mode_string_v10(hb)
            armed = bool(hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)
            if spans and spans[-1].mode == mode and spans[-1].armed == armed:
                continue
            if spans:
                spans[-1] = ModeSpan(spans[-1].t_start_s, t, spans[-1].mode, spans[-1].armed)
            spans.append(ModeSpan(t, end, mode, armed))
        return spans

    def armed_interval(self) -> tuple[float, float] | None:
        """(first armed, last armed) time: the heartbeat that armed to the one that disarmed."""
        armed = [s for s in self.modes() if s.armed]
        return (armed[0].t_start_s, armed[-1].t_end_s) if armed else None

    def status_texts(self) -> list[Event]:
        return list(self._texts)

    def mission_events(self) -> list[Event]:
        """MISSION_ITEM_REACHED, and MISSION_CURRENT when the current item changes."""
        out = []
        reached = self.get("MISSION_ITEM_REACHED")
        if reached is not None:
            last = None
            for t, seq in zip(reached.time_s, reached["seq"].astype(int)):
                if seq != last:           # the vehicle repeats it a few times
                    out.append(Event(float(t), M.MAV_SEVERITY_INFO, f"reached item {seq}"))
                last = seq
        cur = self.get("MISSION_CURRENT")
        if cur is not None:
            last = None
            for t, seq in zip(cur.time_s, cur["seq"].astype(int)):
                if seq != last:
                    out.append(Event(float(t), M.MAV_SEVERITY_INFO, f"current item {seq}"))
                last = seq
        return sorted(out, key=lambda e: e.time_s)


def _origin_from(lat: float, lon: float, alt: float, n: float, e: float, d: float) -> tuple[float, float, float]:
    """The origin from which (lat deg, lon deg, alt m) lies at NED (n, e, d) m: the inverse of
    ``quadsitl_common.geodesy.geodetic_to_ned`` in its origin (latitude first, since the east
    scale uses the origin's latitude)."""
    lat0 = lat - math.degrees(n / EARTH_RADIUS_M)
    lon0 = lon - math.degrees(e / (EARTH_RADIUS_M * math.cos(math.radians(lat0))))
    return lat0, lon0, alt + d


def quaternion_to_euler(q_wxyz) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Scalar-first quaternions (N, 4), body to NED -> Z-Y-X roll, pitch, yaw [rad]."""
    q = np.asarray(q_wxyz, dtype=float).reshape(-1, 4)
    w, x, y, z = q.T
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


def load(path, *, system_id: int | None = None) -> FlightLog:
    """Read a .tlog into a :class:`FlightLog` of one vehicle.

    ``system_id`` picks the vehicle; by default the first autopilot whose HEARTBEAT is in the
    log (without any, the sender of most messages that is not a GCS). Corrupt bytes are
    skipped (pymavlink resynchronises); a truncated last record is ignored. Raises FlightLogError for a missing file or a log with no autopilot in it.
    """
    path = Path(path)
    if not path.is_file():
        raise FlightLogError(f"cannot read {path}: no such file")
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


class TlogRecorder:
    """Record what a live pymavlink connection receives into a .tlog, as MAVProxy does.

    Each record is the 8-byte big-endian wall-clock time in microseconds then the message
    bytes. Use as a context manager, or call :meth:`close`::

        with TlogRecorder(gcs.conn, "flight.tlog"):
            ...fly...
    """

    def __init__(self, conn, path):
        self.conn = conn
        self.file = open(path, "wb")
        conn.message_hooks.append(self._hook)

    def _hook(self, conn, msg) -> None:
        if msg.get_type() == "BAD_DATA" or self.file.closed:
            return
        self.file.write(struct.pack(">Q", int(time.time() * 1e6)) + msg.get_msgbuf())

    def close(self) -> None:
        if self._hook in self.conn.message_hooks:
            self.conn.message_hooks.remove(self._hook)
        self.file.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
