"""Simulator side of the lockstep contract (DESIGN.md) over UDP.

The plant is the clock: it sends each period's datagram (sim_protocol.py) and waits for
the HIL_ACTUATOR_CONTROLS that carries the same ``time_usec``. A missing answer makes it
resend the very same datagram after a wall-clock timeout, so loss on the link never changes
the trajectory. Invalid answers are counted, reported once per kind, and treated like a
lost reply: they never move the vehicle. Only the partner (sim_partner.py: the first
firmware, or one that reclaims the link with the session token) is listened to; every other
sender is counted as a stranger and never reaches the lockstep.
"""
from __future__ import annotations

import socket
import sys
import time

from quadsitl_common import sim_codec as sc

from .plant import Plant
from .sim_partner import SimPartner
from .sim_protocol import STALL_REPORT_S, LinkStats, SimProtocol

__all__ = ["LinkStats", "LockstepSimulator"]


class LockstepSimulator(SimProtocol):
    def __init__(self, plant: Plant, sock: socket.socket, *, speed: float | None = None,
                 reply_timeout_s: float = 0.05, duration_s: float | None = None,
                 truth_log=None, system_id: int = 1, log=sys.stderr, on_partner=None,
                 token: str | None = None):
        super().__init__(plant, system_id=system_id, duration_s=duration_s, truth_log=truth_log, log=log)
        self.on_partner = on_partner        # called once the firmware is found (e.g. pin the CPU)
        self.sock = sock
        self.speed = speed                  # None: as fast as the firmware answers
        self.reply_timeout_s = reply_timeout_s
        self.partner = SimPartner(token=token, silence_s=reply_timeout_s, say=self._say)

    @property
    def peer(self) -> tuple[str, int] | None:
        return self.partner.addr

    def _from(self, data: bytes, addr) -> list | None:
        """The messages of the partner's datagram; None for a stranger's (counted), or for the
        HEARTBEAT that made ``addr`` the partner (``self.peer`` is then ``addr``)."""
        partner = self.partner
        if addr == partner.addr:
            partner.heard()
            return self.parse(data, addr)
        msgs, _nbad = sc.SimCodec.parse(data)
        partner.consider(msgs, addr)
        return None

    def wait_for_firmware(self) -> None:
        how = "with a session token" if self.partner.token is not None else "no session token"
        self._say(f"waiting for the firmware on udp {self.sock.getsockname()[0]}:"
                  f"{self.sock.getsockname()[1]} ({how})")
        self.sock.settimeout(0.2)
        while self.peer is None and not self.stop_requested:
            try:
                data, addr = self.sock.recvfrom(65535)
            except (socket.timeout, BlockingIOError, InterruptedError):
                continue
            except ConnectionResetError:
                continue
            self._from(data, addr)
            if self.peer is not None:
                self._say(f"firmware at {addr[0]}:{addr[1]}, sysid {self.partner.system_id}; lockstep running")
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
            peer = self.peer
            msgs = self._from(data, addr)
            if msgs is None:
                if self.peer != peer:           # reclaimed: the new address gets the sample now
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
                for msg in self._from(data, addr) or ():
                    if msg.get_type() == "HIL_ACTUATOR_CONTROLS":
                        got = self.controls_from(msg, msg.time_usec)
                        if got is not None:
                            pwm_us, armed = got
                    elif msg.get_type() != "HEARTBEAT":
                        self._bad("unexpected message", f"{msg.get_type()} on the sim link")
            self.plant.advance(pwm_us, armed)
            self.stats.steps += 1
        return self.stats

    def summary(self, wall_s: float) -> str:
        p = self.partner.stats
        moves = f", the firmware moved {p.moves}x" if p.moves else ""
        return f"{super().summary(wall_s)}, {p.line()}{moves}"
