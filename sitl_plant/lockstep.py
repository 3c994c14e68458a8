"""Simulator side of the lockstep contract (DESIGN.md) over UDP.

The plant is the clock: it sends each period's datagram (sim_protocol.py) and waits for
the HIL_ACTUATOR_CONTROLS that carries the same ``time_usec``. A missing answer makes it
resend the very same datagram after a wall-clock timeout, so loss on the link never changes
the trajectory. Invalid answers are counted, reported once per kind, and treated like a
lost reply: they never move the vehicle.
"""
from __future__ import annotations

import socket
import sys
import time

from .plant import Plant
from .sim_protocol import STALL_REPORT_S, LinkStats, SimProtocol

__all__ = ["LinkStats", "LockstepSimulator"]


class LockstepSimulator(SimProtocol):
    def __init__(self, plant: Plant, sock: socket.socket, *, speed: float | None = None,
                 reply_timeout_s: float = 0.05, duration_s: float | None = None,
                 truth_log=None, system_id: int = 1, log=sys.stderr, on_partner=None):
        super().__init__(plant, system_id=system_id, duration_s=duration_s, truth_log=truth_log, log=log)
        self.on_partner = on_partner        # called once the firmware is found (e.g. pin the CPU)
        self.sock = sock
        self.speed = speed                  # None: as fast as the firmware answers
        self.reply_timeout_s = reply_timeout_s
        self.peer: tuple[str, int] | None = None

    def wait_for_firmware(self) -> None:
        self._say(f"waiting for the firmware on udp {self.sock.getsockname()[0]}:"
                  f"{self.sock.getsockname()[1]}")
        self.sock.settimeout(0.2)
        while self.peer is None and not self.stop_requested:
            try:
                data, addr = self.sock.recvfrom(65535)
            except (socket.timeout, BlockingIOError, InterruptedError):
                continue
            except ConnectionResetError:
                continue
            msgs = self.parse(data, addr)
            if msgs:
                self.peer = addr
                self._say(f"firmware at {addr[0]}:{addr[1]}; lockstep running")
                if self.on_partner is not None:
                    self.on_partner()

    def exchange(self, datagram: bytes, time_us: int):
        """Send one sample and return the valid reply's (pwm_us, armed); resend on timeout."""
        sock = self.sock
        sock.sendto(datagram, self.peer)
        waited_since = time.monotonic()
        reported_stall = False
        while not self.stop_requested:
            try:
                data, addr = sock.recvfrom(65535)
            except (socket.timeout, BlockingIOError):
                self.stats.resends += 1
                if not reported_stall and time.monotonic() - waited_since > STALL_REPORT_S:
                    reported_stall = True
                    self._say(f"no reply from the firmware for {STALL_REPORT_S:.0f} s at "
                              f"t={time_us / 1e6:.3f} s; still resending")
                sock.sendto(datagram, self.peer)
                continue
            except (InterruptedError, ConnectionResetError):
                continue
            msgs = self.parse(data, addr)
            if addr != self.peer:
                if any(m.get_type() == "HEARTBEAT" for m in msgs):
                    self._say(f"firmware moved to {addr[0]}:{addr[1]}")
                    self.peer = addr
                    sock.sendto(datagram, self.peer)
                continue
            for msg in msgs:
                got = self.controls_from(msg, time_us)
                if got is not None:
                    return got
        return None

    def run(self) -> LinkStats:
        self.wait_for_firmware()
        self.sock.settimeout(self.reply_timeout_s)     # once, for every exchange()
        half_us = None if self.duration_us is None else self.duration_us // 2
        wall0 = time.monotonic()
        sim0_us = self.plant.time_us
        while not self.stop_requested:
            sample = self.next_sample()
            if sample is None:
                break
            datagram = self.encode_sample(sample)
            if self.speed is not None:
                target = wall0 + (sample.time_us - sim0_us) * 1e-6 / self.speed
                lag = target - time.monotonic()
                if lag > 0:
                    time.sleep(lag)
                else:
                    self.stats.behind_s = max(self.stats.behind_s, -lag)
                    if lag < -0.25:     # far behind (stalled firmware): do not burst to catch up
                        wall0 -= lag
            got = self.exchange(datagram, sample.time_us)
            if got is None:
                break
            pwm_us, armed = got
            self.plant.advance(pwm_us, armed)
            self.stats.steps += 1
            if self.stats.steps == 1:
                self.stats.first_step = (time.monotonic(), self.plant.time_us)
            elif half_us is not None and self.stats.half_step is None and self.plant.time_us >= half_us:
                self.stats.half_step = (time.monotonic(), self.plant.time_us)
        return self.stats

    def run_free(self) -> LinkStats:
        """Real-time mode (no lockstep): advance on the wall clock with the newest valid controls."""
        speed = self.speed or 1.0
        self.wait_for_firmware()
        pwm_us, armed = [1000.0] * 4, False
        wall0 = time.monotonic()
        sim0_us = self.plant.time_us
        self.sock.settimeout(0.0)
        while not self.stop_requested:
            sample = self.next_sample()
            if sample is None:
                break
            lag = wall0 + (sample.time_us - sim0_us) * 1e-6 / speed - time.monotonic()
            if lag > 0:
                time.sleep(lag)
            self.sock.sendto(self.encode_sample(sample), self.peer)
            while True:
                try:
                    data, addr = self.sock.recvfrom(65535)
                except (BlockingIOError, socket.timeout):
                    break
                except (InterruptedError, ConnectionResetError):
                    continue
                msgs = self.parse(data, addr)
                for msg in msgs:
                    if msg.get_type() == "HIL_ACTUATOR_CONTROLS":
                        got = self.controls_from(msg, msg.time_usec)
                        if got is not None:
                            pwm_us, armed = got
                    elif msg.get_type() != "HEARTBEAT":
                        self._bad("unexpected message", f"{msg.get_type()} on the sim link")
            self.plant.advance(pwm_us, armed)
            self.stats.steps += 1
        return self.stats
