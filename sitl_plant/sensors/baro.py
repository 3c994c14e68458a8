"""Barometer: ISA static pressure at the vehicle's altitude plus white noise."""
from __future__ import annotations

from ..environment.atmosphere import pressure_altitude_m, pressure_pa, temperature_k


class Barometer:
    def __init__(self, noise_pa: float, noise):
        self.noise_pa = noise_pa
        self._noise = noise

    def sample(self, alt_amsl_m: float) -> tuple[float, float, float]:
        """Return (pressure hPa, pressure altitude m, temperature degC)."""
        p = pressure_pa(alt_amsl_m)
        if self.noise_pa > 0.0:
            p += self.noise_pa * self._noise.gauss()
        return p / 100.0, pressure_altitude_m(p), temperature_k(alt_amsl_m) - 273.15
