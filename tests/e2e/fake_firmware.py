"""A minimal pymavlink client that plays the firmware on the sim link (tests and bench)."""
from __future__ import annotations

import socket
import time

from pymavlink.dialects.v20 import common as mavlink


class FakeFirmware:
    def __init__(self, plant_port: int, host: str = "127.0.0.1"):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind((host, 0))
        self.plant = (host, plant_port)
        self.mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
        self.mav.robust_parsing = True

    def connect(self, timeout_s: float = 10.0) -> None:
        """Heartbeat until the first sample arrives (it is kept for the first ``receive``)."""
        self.sock.settimeout(0.1)
        deadline = time.monotonic() + timeout_s
        self._pending = None
        while time.monotonic() < deadline:
            self.sock.sendto(self.mav.heartbeat_encode(2, 12, 0, 0, 0).pack(self.mav), self.plant)
            try:
                data, _ = self.sock.recvfrom(65535)
            except socket.timeout:
                continue
            self._pending = data
            return
        raise TimeoutError("plant did not start sending samples")

    def receive(self, timeout_s: float = 5.0):
        """Return the messages of the next datagram."""
        if self._pending is not None:
            data, self._pending = self._pending, None
        else:
            self.sock.settimeout(timeout_s)
            data, _ = self.sock.recvfrom(65535)
        return self.mav.parse_buffer(data) or []

    def send_controls(self, time_usec: int, pwm_us, armed: bool = True) -> None:
        controls = [(p - 1000.0) / 1000.0 for p in pwm_us] + [0.0] * 12
        self.send_raw(self.mav.hil_actuator_controls_encode(
            time_usec, controls, mavlink.MAV_MODE_FLAG_SAFETY_ARMED if armed else 0, 1).pack(self.mav))

    def send_raw(self, data: bytes) -> None:
        self.sock.sendto(data, self.plant)

    def close(self) -> None:
        self.sock.close()
