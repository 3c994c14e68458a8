"""SITL implementations of the HAL: UDP sim link (lockstep or real time), UDP GCS links, clocks.

The sim link speaks PX4's simulator protocol (DESIGN.md lockstep contract): the
plant's HIL_SENSOR is the clock and every one is answered by exactly one
HIL_ACTUATOR_CONTROLS with the same time_usec; a repeated time_usec (the plant
resent after a loss) is answered with the last controls, without a new tick.

Trust (docs/notes/sim_link_trust.md): the HEARTBEATs to the plant carry the session
token's tag in ``custom_mode`` (quadsitl_common/sim_token.py), so a relaunched firmware
can reclaim the link from a new port and a stranger cannot. A plant that sends nothing
for ``PLANT_SILENCE_S`` of wall time is reported lost; the heartbeats then resume, so a
restarted plant finds this firmware, and its return is reported too.
"""
from __future__ import annotations

import select
import socket
import time
from typing import Sequence

from quadsitl_common import sim_codec as sc
from quadsitl_common import sim_token

from ..messages import ImuSample, SensorFrame
from .pacing import DEFAULT_SPIN_S, TickPacer
from .sim_link import SimEndpoint

HEARTBEAT_PERIOD_S = 0.5
PLANT_SILENCE_S = 2.0       # wall time without a datagram from the plant: lost (at 400 Hz: 800 samples)


class MonotonicTimer:
    """Wall-clock microseconds for measuring task run time (never the firmware's time base)."""

    def __call__(self) -> int:
        return time.perf_counter_ns() // 1000


class WallClock:
    """Real time: microseconds since the firmware started."""

    def __init__(self):
        self._t0 = time.monotonic_ns()

    def now_us(self) -> int:
        return (time.monotonic_ns() - self._t0) // 1000

    def on_sample(self, time_us: int) -> None:
        """The plant's sample times are not this clock (the sim link's hook)."""


class UdpSimLink(SimEndpoint):
    """SensorInput + PwmOut over the plant's UDP sim port, in lockstep: block for the next
    HIL_SENSOR, one tick per new sample, one reply per tick."""

    ticks_without_plant = False           # lockstep: no sample, no tick (so the loss is said at once)

    def __init__(self, plant_addr: tuple[str, int], *, bind_addr: tuple[str, int] = ("127.0.0.1", 0),
                 system_id: int = 1, clock=None, token: str | None = None, say=None,
                 silence_s: float = PLANT_SILENCE_S):
        super().__init__(system_id=system_id, clock=clock)
        self.plant_addr = plant_addr
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(bind_addr)
        self.sock.settimeout(0.2)             # once: setting it per tick costs a syscall
        self.token = token                    # the session token, or None (hand start without one)
        self.silence_s = silence_s
        self._say = say                       # the process's log line (stderr), for news without a tick
        self._port = self.sock.getsockname()[1]
        self._heard_s = 0.0                   # monotonic time of the plant's last datagram
        self._lost_at_s: float | None = None  # when the plant went quiet, while it is lost
        self._told_past_us: int | None = None

    def _receive(self):
        """One datagram from the plant, or None after the socket's timeout; strangers are counted."""
        while True:
            try:
                data, addr = self.sock.recvfrom(65535)
            except (socket.timeout, BlockingIOError):
                return None
            except (ConnectionResetError, InterruptedError):
                continue
            if addr == self.plant_addr:
                self._heard_s = time.monotonic()
                return data
            if sc.SimCodec.parse(data)[0]:
                self.stats.bad("datagram from a stranger on the sim link")

    def heartbeat(self, custom_mode: int = 0) -> bytes:
        """With a token, the tag for this socket's port and this wall-clock second (sim_token.py)."""
        if self.token is not None:
            custom_mode = sim_token.tag(self.token, self.codec.system_id, self._port, int(time.time()))
        return super().heartbeat(custom_mode)

    def _announce(self, last_hb: float) -> float:
        """HEARTBEAT to the plant until its samples arrive (lockstep contract step 1), and
        again while it is lost."""
        if not self.connected and time.monotonic() - last_hb > HEARTBEAT_PERIOD_S:
            self._send(self.heartbeat())
            return time.monotonic()
        return last_hb

    def _send(self, data: bytes) -> None:
        try:
            self.sock.sendto(data, self.plant_addr)
        except OSError:
            pass        # the plant is gone (ECONNREFUSED on loopback): the watch says so

    # ------------------------------------------------------------------ the plant's health
    def _tell(self, text: str, at_once: bool) -> None:
        """News for the pilot: a warning STATUSTEXT at the next tick, or (when no tick will
        come soon) a log line now."""
        if at_once and self._say is not None:
            self._say(text)
        else:
            self.stats.events.append(text)

    def _watch(self) -> None:
        """Say once that the plant went quiet; heartbeats resume (``connected`` False)."""
        if self.connected and time.monotonic() - self._heard_s > self.silence_s:
            self.connected = False
            self._lost_at_s = self._heard_s
            self._tell(f"sim link: no sensor data from the plant for {self.silence_s:g} s "
                       f"(at t={self.clock.now_us() / 1e6:.3f} s); heartbeats to it resume",
                       at_once=not self.ticks_without_plant)
        if self.past_sample_us is not None and self._told_past_us is None:
            self._told_past_us = self.past_sample_us
            self._tell(f"sim link: the plant's samples start again at t={self.past_sample_us / 1e6:.3f} s, "
                       f"before this firmware's t={self.clock.now_us() / 1e6:.3f} s (a restarted plant?): "
                       "they are ignored; restart the firmware too", at_once=not self.ticks_without_plant)

    def _back(self) -> None:
        """A sensor frame after a loss: say how long the plant was away."""
        if self._lost_at_s is not None:
            gap_s = time.monotonic() - self._lost_at_s
            self._lost_at_s = None
            self._tell(f"sim link: sensor data from the plant again after {gap_s:.1f} s", at_once=False)

    # ------------------------------------------------------------------ SensorInput
    def wait_frame(self) -> SensorFrame | None:
        last_hb = 0.0
        while not self.stop_requested:
            last_hb = self._announce(last_hb)
            data = self._receive()
            if data is None:
                self._watch()
                continue
            frame = self.on_datagram(data)
            if frame is not None:
                if self._lost_at_s is not None:
                    self._back()
                return frame
            if self.resend is not None:
                self._send(self.resend)
            elif self.past_sample_us is not None:
                self._watch()
        return None

    # ------------------------------------------------------------------ PwmOut
    def write(self, pwm_us: Sequence[float], armed: bool) -> None:
        self._send(self.reply(pwm_us, armed))

    def close(self) -> None:
        self.sock.close()


class UdpRealtimeSimLink(UdpSimLink):
    """Real time (no lockstep): tick on our own wall-clock schedule with the newest samples.

    The TickPacer (hal/pacing.py) keeps the period on an absolute schedule, sleeping and then
    busy-waiting the last ``spin_s``; ``pacer`` holds the lateness statistics that the shutdown
    line, SYS_STATUS and `make bench` report."""

    actuator_flags = 0                        # no LOCKSTEP flag: the plant does not wait for us
    ticks_without_plant = True                # the loop goes on: news goes out as STATUSTEXT

    def __init__(self, plant_addr: tuple[str, int], *, loop_rate_hz: float = 400.0,
                 bind_addr: tuple[str, int] = ("127.0.0.1", 0), system_id: int = 1,
                 spin_s: float = DEFAULT_SPIN_S, token: str | None = None, say=None,
                 silence_s: float = PLANT_SILENCE_S):
        super().__init__(plant_addr, bind_addr=bind_addr, system_id=system_id, clock=WallClock(),
                         token=token, say=say, silence_s=silence_s)
        self._last_hb_s = 0.0
        self.pacer = TickPacer(1.0 / loop_rate_hz, spin_s=spin_s)
        self.sock.settimeout(0.0)             # never blocks: the pacer waits
        self._frame: SensorFrame | None = None
        self._fresh = False

    def _drain(self) -> None:
        while (data := self._receive()) is not None:
            frame = self.on_datagram(data)
            if frame is not None:
                self._frame, self._fresh = frame, True
                if self._lost_at_s is not None:
                    self._back()

    def wait_frame(self) -> SensorFrame | None:
        last_hb = 0.0
        while self._frame is None and not self.stop_requested:      # before the first sample
            last_hb = self._announce(last_hb)
            self._drain()
            if self._frame is None:
                time.sleep(0.01)
        if self.stop_requested:
            return None
        self.pacer.wait()
        self._drain()
        if not self._fresh:                   # nothing new this tick: is the plant still there?
            self._watch()
            self._last_hb_s = self._announce(self._last_hb_s)
        f = self._frame
        t = self.clock.now_us()
        frame = SensorFrame(ImuSample(t, f.imu.accel_frd_m_s2, f.imu.gyro_frd_rad_s),
                            f.mag if self._fresh else None, f.baro if self._fresh else None,
                            f.gps if self._fresh else None)
        self._fresh = False
        return frame

    def timing_report(self) -> str:
        p50, p99, worst = self.pacer.lateness_percentiles_us()
        return (f"tick start lateness p50/p99/max {p50:.0f}/{p99:.0f}/{worst:.0f} us, "
                f"{self.pacer.late_count} late > 0.5 ms, {self.pacer.overruns} over a period, "
                f"{self.pacer.reanchors} re-anchored, busy-wait {self.pacer.spin_fraction * 100:.0f} % CPU")


class UdpGcsLink:
    """A GCS/API link like PX4 SITL's: bound locally, sending to the ground station's port.

    PX4 sends to 14550 (GCS) and 14540 (API); replies come back to the bound port.
    A ground station that talks to us from another address (udpout to our port) is sent to
    as well while it keeps talking (PARTNER_TIMEOUT_S), so a udpin GCS on the default port
    never loses the vehicle to it.
    """

    PARTNER_TIMEOUT_S = 5.0

    def __init__(self, name: str, local_addr: tuple[str, int], remote_addr: tuple[str, int]):
        self.name = name
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(local_addr)
        self.sock.setblocking(False)
        # receive() runs every tick and almost always finds nothing: one poll(0) says so
        # without raising (and catching) BlockingIOError
        self._poll = select.poll()
        self._poll.register(self.sock, select.POLLIN)
        self.remote = remote_addr
        self.partner: tuple[str, int] | None = None
        self._partner_seen_s = 0.0

    def send(self, data: bytes) -> None:
        self._sendto(data, self.remote)
        partner = self.partner
        if partner is not None and partner != self.remote:
            if time.monotonic() - self._partner_seen_s < self.PARTNER_TIMEOUT_S:
                self._sendto(data, partner)
            else:
                self.partner = None         # gone quiet: back to the default port only

    def _sendto(self, data: bytes, addr) -> None:
        try:
            self.sock.sendto(data, addr)
        except OSError:
            pass    # nobody listening (ECONNREFUSED on loopback): like a radio, keep going

    def receive(self, max_datagrams: int = 1 << 16) -> list[bytes]:
        if not self._poll.poll(0):
            return []
        out = []
        while len(out) < max_datagrams:     # the rest waits in the socket (gcs/input_budget.py)
            try:
                data, addr = self.sock.recvfrom(65535)
            except (BlockingIOError, socket.timeout):
                return out
            except (ConnectionRefusedError, ConnectionResetError, InterruptedError):
                continue        # an ICMP error for an earlier send: not data
            except OSError:
                return out
            self.partner = addr
            self._partner_seen_s = time.monotonic()
            out.append(data)
        return out

    def close(self) -> None:
        self.sock.close()
