"""A vehicle's telemetry log as numpy arrays on the vehicle's clock, and what a flight report
reads from it.

A :class:`FlightLog` (built by :func:`gcs_tools.tlog_reader.load`) holds per message type a
:class:`Series` (``time_s`` plus one array per field, in MAVLink units), plus the accessors a
flight report needs in SI units and NED (``estimate_position``, ``estimate_attitude``,
``reference``, ``truth``, ``motors``, ``batteries``, ``modes``, ``status_texts``,
``mission_events``). An accessor returns None when the log lacks its message, so a report can
skip that part with a note. How the time axis is made is tlog_reader's doc.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pymavlink import mavutil

from quadsitl_common.esc import pulse_us_to_volts
from quadsitl_common.geodesy import EARTH_RADIUS_M, geodetic_to_ned

M = mavutil.mavlink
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



class FlightLog:
    """Every message one vehicle sent, by type; built by :func:`gcs_tools.tlog_reader.load`."""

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
