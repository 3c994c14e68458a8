"""The plant's end of the simulator protocol, without a transport.

DESIGN.md's lockstep contract, simulator side: each period's sample becomes one datagram
(BATTERY_STATUS at 10 Hz, HIL_GPS when a fix is due, HIL_STATE_QUATERNION truth, HIL_SENSOR
last) and a reply is valid only if it is the HIL_ACTUATOR_CONTROLS for that very time_usec
with finite motor controls in [0, 1]. Anything else is counted per kind, reported once and
treated like a lost reply: it never moves the vehicle. The UDP simulator (lockstep.py) and
the in-process runner share this class, so they send the same bytes.
"""
from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, field

from quadsitl_common import sim_codec as sc
from quadsitl_common.mavlink_udp import MAV_MODE_FLAG_SAFETY_ARMED, mavlink

from .plant import Plant, SensorSample

BATTERY_PERIOD_US = 100_000      # BATTERY_STATUS at 10 Hz of sim time
STALL_REPORT_S = 5.0


@dataclass
class LinkStats:
    steps: int = 0
    resends: int = 0
    stale_replies: int = 0
    bad: dict[str, int] = field(default_factory=dict)
    first_step: tuple[float, int] | None = None      # (wall s, sim us) after the first reply
    half_step: tuple[float, int] | None = None       # the same at half the --duration
    behind_s: float = 0.0                            # --speed S: worst lag behind the pace

    def steady_ratio(self, now_wall_s: float, now_sim_us: int, since=None) -> float | None:
        """Sim seconds per wall second since the first reply (start-up excluded), or since
        ``since`` (wall s, sim us)."""
        mark = since or self.first_step
        if mark is None or now_wall_s <= mark[0]:
            return None
        return (now_sim_us - mark[1]) * 1e-6 / (now_wall_s - mark[0])

    def total_bad(self) -> int:
        return sum(self.bad.values())


class SimProtocol:
    """Encodes samples and validates replies; counts what it refuses."""

    def __init__(self, plant: Plant, *, system_id: int = 1, duration_s: float | None = None,
                 truth_log=None, log=sys.stderr):
        self.plant = plant
        self.duration_us = None if duration_s is None else round(duration_s * 1e6)
        self.truth_log = truth_log
        self.codec = sc.SimCodec(system_id, mavlink.MAV_COMP_ID_USER1)
        self.log = log
        self.stats = LinkStats()
        self.stop_requested = False
        self._next_battery_us = 0

    # ------------------------------------------------------------------ reporting
    def _say(self, text: str) -> None:
        print(f"sitl_plant: {text}", file=self.log, flush=True)

    def _bad(self, kind: str, detail: str) -> None:
        n = self.stats.bad.get(kind, 0) + 1
        self.stats.bad[kind] = n
        if n == 1:
            self._say(f"ignored {kind}: {detail} (further ones are counted, not printed)")

    # ------------------------------------------------------------------ encoding
    def encode_sample(self, s: SensorSample) -> bytes:
        pack, p, tr = self.codec.pack, self.plant, s.truth
        out = bytearray()
        if s.time_us >= self._next_battery_us:
            self._next_battery_us += BATTERY_PERIOD_US
            for b in p.batteries():
                cells = p.packs[b.index].cells
                mv = min(int(b.voltage_v / cells * 1000), 65534)
                volts = [mv] * cells + [65535] * (10 - cells)
                out += pack(
                    sc.BATTERY_STATUS, b.index, mavlink.MAV_BATTERY_FUNCTION_ALL, mavlink.MAV_BATTERY_TYPE_LIPO, 32767,
                    volts, int(b.current_a * 100), int(b.consumed_mah), -1,
                    int(round(b.remaining * 100)))
        if s.gps is not None:
            g = s.gps
            vn, ve, vd = g.vel_ned_m_s
            ground_speed = math.hypot(vn, ve)
            cog = int(math.degrees(math.atan2(ve, vn)) % 360.0 * 100) if ground_speed > 0.1 else 65535
            out += pack(
                sc.HIL_GPS, s.time_us, 3, int(round(g.lat_deg * 1e7)), int(round(g.lon_deg * 1e7)),
                int(round(g.alt_m * 1000)), int(g.eph_m * 100), int(g.epv_m * 100),
                int(ground_speed * 100), int(round(vn * 100)), int(round(ve * 100)),
                int(round(vd * 100)), cog, 12)
        lat, lon, alt = p.geodetic()
        vn, ve, vd = tr.vel_ned_m_s
        ax, ay, az = tr.specific_force_frd_m_s2
        to_mg = 1000.0 / p.g
        out += pack(
            sc.HIL_STATE_QUATERNION, s.time_us, tr.q_wxyz, *tr.rates_frd_rad_s, int(round(lat * 1e7)), int(round(lon * 1e7)),
            int(round(alt * 1000)), int(round(vn * 100)), int(round(ve * 100)), int(round(vd * 100)),
            0, 0, int(ax * to_mg), int(ay * to_mg), int(az * to_mg))
        out += pack(
            sc.HIL_SENSOR, s.time_us, *s.accel_frd_m_s2, *s.gyro_frd_rad_s, *s.mag_frd_gauss, s.pressure_hpa, 0.0,
            s.pressure_alt_m, s.temperature_c, s.fields_updated)
        return bytes(out)

    # ------------------------------------------------------------------ decoding
    def controls_from(self, msg, time_us: int):
        """Return (pwm_us[4], armed) for a valid reply to ``time_us``, else None."""
        if msg.get_type() != "HIL_ACTUATOR_CONTROLS":
            if msg.get_type() != "HEARTBEAT":
                self._bad("unexpected message", f"{msg.get_type()} on the sim link")
            return None
        if msg.time_usec != time_us:
            if msg.time_usec < time_us:
                self.stats.stale_replies += 1   # a reply to a resent sample: expected
            else:
                self._bad("reply from the future", f"time_usec {msg.time_usec} > {time_us}")
            return None
        c = msg.controls[:4]
        if not all(math.isfinite(v) for v in c):
            self._bad("non-finite controls", f"{list(c)}")
            return None
        if not all(0.0 <= v <= 1.0 for v in c):
            self._bad("out-of-range controls", f"{list(c)} (motor controls must be in [0, 1])")
            return None
        armed = bool(msg.mode & MAV_MODE_FLAG_SAFETY_ARMED)
        return [1000.0 + 1000.0 * v for v in c], armed

    def parse(self, data: bytes, addr) -> list:
        msgs, nbad = sc.SimCodec.parse(data)
        if nbad:
            self._bad("malformed datagram", f"{len(data)} bytes from {addr[0]}:{addr[1]}")
        return [m for m, _sysid in msgs]

    def next_sample(self) -> SensorSample | None:
        """Measure, log truth, and stop at --duration (None then)."""
        sample = self.plant.sample()
        if self.truth_log is not None:
            self.truth_log.write(sample.truth)
        if self.duration_us is not None and sample.time_us >= self.duration_us:
            return None
        return sample

    def summary(self, wall_s: float) -> str:
        st = self.stats
        sim_s = self.plant.time_us * 1e-6
        bad = ", ".join(f"{k} {v}" for k, v in sorted(st.bad.items())) or "none"
        now = time.monotonic()
        steady = st.steady_ratio(now, self.plant.time_us)
        pace = f"{steady:.3f}x from the first reply, " if steady is not None else ""
        if st.half_step is not None:              # past the start-up of the other processes
            pace += f"{st.steady_ratio(now, self.plant.time_us, st.half_step):.3f}x over the second half, "
        return (f"done: {sim_s:.3f} s simulated in {wall_s:.2f} s wall ({sim_s / max(wall_s, 1e-9):.1f}x), "
                f"{pace}at most {st.behind_s * 1000:.0f} ms behind the pace, "
                f"{st.steps} steps, {st.resends} resends, {st.stale_replies} stale replies, bad input: {bad}")
