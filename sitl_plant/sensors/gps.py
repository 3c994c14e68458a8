"""GPS receiver: position/velocity at its own rate, white noise, fixed latency.

A fix is measured at time t and delivered ``latency_s`` later, as a real
receiver's solution arrives after the instant it describes.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass

from quadsitl_common.geodesy import ned_to_geodetic



@dataclass(frozen=True)
class GpsFix:
    measured_at_s: float
    lat_deg: float
    lon_deg: float
    alt_m: float
    vel_ned_m_s: tuple[float, float, float]
    eph_m: float
    epv_m: float


class Gps:
    def __init__(self, rate_hz: float, latency_s: float, horizontal_noise_m: float,
                 vertical_noise_m: float, velocity_noise_m_s: float, home, noise):
        self.period_s = 1.0 / rate_hz
        self.latency_s = latency_s
        self.h_noise, self.v_noise, self.vel_noise = horizontal_noise_m, vertical_noise_m, velocity_noise_m_s
        self.home = home
        self._noise = noise
        self._pending: deque[tuple[float, GpsFix]] = deque()
        self._next_measure_s = 0.0
        self.next_due_s = 0.0      # earliest time step() has anything to do (a measurement or a delivery)

    def step(self, t_s: float, pos_ned_m, vel_ned_m_s) -> GpsFix | None:
        """Call once per sensor period (or only once ``t_s + 1e-9 >= next_due_s``: before, it
        does nothing); returns the fix delivered now, if any."""
        if t_s + 1e-9 >= self._next_measure_s:
            self._next_measure_s += self.period_s
            g = self._noise.gauss
            h, v, w = self.h_noise, self.v_noise, self.vel_noise
            n, e, d = pos_ned_m
            lat, lon, alt = ned_to_geodetic(n + h * g(), e + h * g(), d + v * g(), self.home)
            vel = (vel_ned_m_s[0] + w * g(), vel_ned_m_s[1] + w * g(), vel_ned_m_s[2] + w * g())
            self._pending.append((t_s + self.latency_s,
                                  GpsFix(t_s, lat, lon, alt, vel, max(h, 0.01), max(v, 0.01))))
        fix = None
        if self._pending and self._pending[0][0] <= t_s + 1e-9:
            fix = self._pending.popleft()[1]
            while self._pending and self._pending[0][0] <= t_s + 1e-9:
                fix = self._pending.popleft()[1]   # only the newest is worth sending
        self.next_due_s = min(self._next_measure_s, self._pending[0][0]) if self._pending else self._next_measure_s
        return fix
