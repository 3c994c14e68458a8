"""SITL implementations of the HAL: UDP sim link (lockstep or real time), UDP GCS links, clocks.

The sim link speaks PX4's simulator protocol (DESIGN.md lockstep contract): the
plant's HIL_SENSOR is the clock and every one is answered by exactly one
HIL_ACTUATOR_CONTROLS with the same time_usec; a repeated time_usec (the plant
resent after a loss) is answered with the last controls, without a new tick.
"""
from __future__ import annotations

import select
import socket
import time
from typing import Sequence

from quadsitl_common import sim_codec as sc

from ..messages import ImuSample, SensorFrame
from .pacing import DEFAULT_SPIN_S, TickPacer
from .sim_link import SimEndpoint

HEARTBEAT_PERIOD_S = 0.5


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

    def __init__(self, plant_addr: tuple[str, int], *, bind_addr: tuple[str, int] = ("127.0.0.1", 0),
                 system_id: int = 1, clock=None):
        super().__init__(system_id=system_id, clock=clock)
        self.plant_addr = plant_addr
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(bind_addr)
        self.sock.settimeout(0.2)             # once: setting it per tick costs a syscall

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
                return data
            if sc.SimCodec.parse(data)[0]:
                self.stats.bad("datagram from a stranger on the sim link")

    def _announce(self, last_hb: float) -> float:
        """HEARTBEAT to the plant until its samples arrive (lockstep contract step 1)."""
        if not self.connected and time.monotonic() - last_hb > HEARTBEAT_PERIOD_S:
            self.sock.sendto(self.heartbeat(), self.plant_addr)
            return time.monotonic()
        return last_hb

    # ------------------------------------------------------------------ SensorInput
    def wait_frame(self) -> SensorFrame | None:
        last_hb = 0.0
        while not self.stop_requested:
            last_hb = self._announce(last_hb)
            data = self._receive()
            if data is None:
                continue
            frame = self.on_datagram(data)
            if frame is not None:
                return frame
            if self.resend is not None:
                self.sock.sendto(self.resend, self.plant_addr)
        return None

    # ------------------------------------------------------------------ PwmOut
    def write(self, pwm_us: Sequence[float], armed: bool) -> None:
        self.sock.sendto(self.reply(pwm_us, armed), self.plant_addr)

    def close(self) -> None:
        self.sock.close()


class UdpRealtimeSimLink(UdpSimLink):
    """Real time (no lockstep): tick on our own wall-clock schedule with the newest samples.

    The TickPacer (hal/pacing.py) keeps the period on an absolute schedule, sleeping and then
    busy-waiting the last ``spin_s``; ``pacer`` holds the lateness statistics that the shutdown
    line, SYS_STATUS and `make bench` report."""

    actuator_flags = 0                        # no LOCKSTEP flag: the plant does not wait for us

    def __init__(self, plant_addr: tuple[str, int], *, loop_rate_hz: float = 400.0,
                 bind_addr: tuple[str, int] = ("127.0.0.1", 0), system_id: int = 1,
                 spin_s: float = DEFAULT_SPIN_S):
        super().__init__(plant_addr, bind_addr=bind_addr, system_id=system_id, clock=WallClock())
        self.pacer = TickPacer(1.0 / loop_rate_hz, spin_s=spin_s)
        self.sock.settimeout(0.0)             # never blocks: the pacer waits
        self._frame: SensorFrame | None = None
        self._fresh = False

    def _drain(self) -> None:
        while (data := self._receive()) is not None:
            frame = self.on_datagram(data)
            if frame is not None:
                self._frame, self._fresh = frame, True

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

    def receive(self) -> list[bytes]:
        if not self._poll.poll(0):
            return []
        out = []
        while True:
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

    def close(self) -> None:
        self.sock.close()
