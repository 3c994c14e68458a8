"""The firmware's end of the simulator protocol, without a transport.

DESIGN.md's lockstep contract: every new HIL_SENSOR is one tick, answered by exactly one
HIL_ACTUATOR_CONTROLS with the same time_usec; a repeated time_usec (the plant resent after
a loss) is answered with the last reply, without a new tick. HIL_GPS, BATTERY_STATUS and
HIL_STATE_QUATERNION (truth, for logs and tests) ride along. The UDP links (hal/sitl.py)
and the in-process link (hal/inprocess.py) are this class plus a way to move datagrams, so
both runners decode the same bytes with the same code and fly the same trajectory.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

from quadsitl_common import sim_codec as sc
from quadsitl_common.mavlink_udp import MAV_MODE_FLAG_SAFETY_ARMED, mavlink

from ..messages import BaroSample, BatterySample, GpsSample, ImuSample, MagSample, SensorFrame

LOCKSTEP_FLAG = 1                      # HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP
MAG_BITS, BARO_BIT = 0b111 << 6, 1 << 9
_UNUSED_CONTROLS = (0.0,) * 12          # motors 5..16


class SimClock:
    """Lockstep: time is the last HIL_SENSOR.time_usec."""

    def __init__(self):
        self.time_us = 0

    def now_us(self) -> int:
        return self.time_us

    def on_sample(self, time_us: int) -> None:
        """A new HIL_SENSOR: the plant's time is the firmware's."""
        self.time_us = time_us


@dataclass
class InputStats:
    """Bad input counted per kind; ``new`` holds kinds not yet reported (report once).
    ``events`` holds link news for the pilot (the plant lost, the plant back), each said once
    as a warning STATUSTEXT by the firmware's next tick."""
    counts: dict[str, int] = field(default_factory=dict)
    new: list[str] = field(default_factory=list)
    events: list[str] = field(default_factory=list)

    def bad(self, kind: str) -> None:
        n = self.counts.get(kind, 0) + 1
        self.counts[kind] = n
        if n == 1:
            self.new.append(kind)

    def take_new(self) -> list[str]:
        out, self.new = self.new, []
        return out

    def take_events(self) -> list[str]:
        out, self.events = self.events, []
        return out


def _finite(*values) -> bool:
    return all(math.isfinite(v) for v in values)


class SimEndpoint:
    """Decodes the plant's datagrams into sensor frames and encodes the replies.

    ``clock`` is the firmware's time base: by default the plant's time_usec (lockstep); the
    real-time link gives a wall clock whose ``on_sample`` ignores the plant's time, and
    replies without the LOCKSTEP flag (``actuator_flags``).
    """

    pacer = None                            # real time: the TickPacer (hal/pacing.py)
    actuator_flags = LOCKSTEP_FLAG          # HIL_ACTUATOR_CONTROLS.flags of every reply

    def __init__(self, *, system_id: int = 1, clock=None):
        self.codec = sc.SimCodec(system_id, mavlink.MAV_COMP_ID_AUTOPILOT1)
        self.clock = clock if clock is not None else SimClock()
        self.stats = InputStats()
        self.stop_requested = False
        self.connected = False
        self.truth = None                      # last HIL_STATE_QUATERNION (for logs and tests only)
        self._last_sensor_us = -1
        self._last_reply: bytes | None = None
        self._last_gps_us = -1
        self._pending_gps: GpsSample | None = None
        self._batteries: dict[int, BatterySample] = {}
        self._last_good = {}
        self.resend: bytes | None = None          # set by on_datagram: the reply to send again
        self.past_sample_us: int | None = None    # the last HIL_SENSOR older than ours (a restarted plant?)

    # ------------------------------------------------------------------ decoding
    def on_datagram(self, data: bytes) -> SensorFrame | None:
        """Take one datagram from the plant; the new tick's frame if it holds a new HIL_SENSOR.
        A repeated sample sets ``resend`` (the last reply to send again)."""
        self.resend = None
        msgs, nbad = sc.SimCodec.parse(data)
        if nbad:
            self.stats.bad("malformed datagram on the sim link")
        frame = None
        for msg, _sysid in msgs:
            kind = msg.get_type()
            if kind == "HIL_SENSOR":
                frame = self._on_sensor(msg) or frame
            elif kind == "HIL_GPS":
                self._on_gps(msg)
            elif kind == "HIL_STATE_QUATERNION":
                self.truth = msg
            elif kind == "BATTERY_STATUS":
                self._on_battery(msg)
            elif kind != "HEARTBEAT":
                self.stats.bad(f"unexpected {kind} on the sim link")
        if frame is not None:
            self.connected = True
        return frame

    def _on_gps(self, m) -> None:
        if m.time_usec == self._last_gps_us:
            return                               # the same fix, resent with its sample
        vel = (m.vn / 100.0, m.ve / 100.0, m.vd / 100.0)
        lat, lon, alt = m.lat * 1e-7, m.lon * 1e-7, m.alt / 1000.0
        if not (_finite(lat, lon, alt) and -90 <= lat <= 90 and -180 <= lon <= 180):
            self.stats.bad("HIL_GPS with an impossible position")
            return
        self._last_gps_us = m.time_usec
        self._pending_gps = GpsSample(m.time_usec, lat, lon, alt, vel, m.fix_type, m.eph / 100.0,
                                      m.epv / 100.0, m.satellites_visible)

    def _on_battery(self, m) -> None:
        cells = [v for v in m.voltages if v != 65535]
        volts = sum(cells) / 1000.0 if cells else float("nan")
        self._batteries[m.id] = BatterySample(self.clock.now_us(), m.id, volts, m.current_battery / 100.0,
                                              m.battery_remaining / 100.0 if m.battery_remaining >= 0 else -1.0)

    def _sanitised(self, name: str, values: tuple[float, ...]) -> tuple[float, ...] | None:
        """Keep the last good value of a sensor that sent NaN/inf (counted)."""
        if _finite(*values):
            self._last_good[name] = values
            return values
        self.stats.bad(f"non-finite {name} in HIL_SENSOR")
        return self._last_good.get(name)

    def _on_sensor(self, m) -> SensorFrame | None:
        t = m.time_usec
        if t == self._last_sensor_us:
            self.resend = self._last_reply       # the plant lost our reply
            return None
        if t < self._last_sensor_us:
            self.stats.bad("HIL_SENSOR from the past")
            self.past_sample_us = t
            return None
        accel = self._sanitised("accel", (m.xacc, m.yacc, m.zacc))
        gyro = self._sanitised("gyro", (m.xgyro, m.ygyro, m.zgyro))
        if accel is None or gyro is None:
            return None
        mag = baro = None
        if m.fields_updated & MAG_BITS:
            f = self._sanitised("mag", (m.xmag, m.ymag, m.zmag))
            mag = MagSample(t, f) if f is not None else None
        if m.fields_updated & BARO_BIT:
            b = self._sanitised("baro", (m.abs_pressure, m.temperature))
            baro = BaroSample(t, b[0] * 100.0, b[1]) if b is not None else None
        self._last_sensor_us = t
        self.clock.on_sample(t)
        gps, self._pending_gps = self._pending_gps, None
        return SensorFrame(ImuSample(t, accel, gyro), mag, baro, gps)

    # ------------------------------------------------------------------ encoding
    def reply(self, pwm_us: Sequence[float], armed: bool) -> bytes:
        """This tick's HIL_ACTUATOR_CONTROLS (kept for a resend)."""
        controls = [min(max((p - 1000.0) / 1000.0, 0.0), 1.0) for p in pwm_us]
        controls.extend(_UNUSED_CONTROLS[:16 - len(controls)])
        # lockstep: the clock is the sample's time_usec, so the reply carries the sample's
        self._last_reply = self.codec.pack(sc.HIL_ACTUATOR_CONTROLS, max(self.clock.now_us(), 0),
                                           controls, MAV_MODE_FLAG_SAFETY_ARMED if armed else 0,
                                           self.actuator_flags)
        return self._last_reply

    def heartbeat(self, custom_mode: int = 0) -> bytes:
        """HEARTBEAT to the plant; ``custom_mode`` carries the session token's tag (hal/sitl.py)."""
        return self.codec.pack(sc.HEARTBEAT, mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_PX4,
                               0, custom_mode, 0, 3)

    def batteries(self) -> list[BatterySample]:
        return [self._batteries[k] for k in sorted(self._batteries)]

    def timing_report(self) -> str | None:
        """Lockstep has no tick timing to report (the plant is the clock)."""
        return None
