"""Magnetometer: the local earth field rotated into FRD, plus white noise [gauss].

The field at home comes from a small table of surveyed sites (World Magnetic
Model values) and otherwise from the IGRF-13 centred dipole, which is right in
direction to tens of degrees; pass ``field_ned_gauss`` to set it exactly.
"""
from __future__ import annotations

import math

from ..rigid_body import rotate_ned_to_body

# (lat, lon) -> field NED [gauss]. Brasilia: WMM2025, F 22.8 uT, D -21.9 deg, I -9.3 deg.
KNOWN_SITES = {(-15.7939, -47.8828): (0.2088, -0.0839, -0.0368)}
_G10, _G11, _H11 = -29404.8e-9, -1450.9e-9, 4652.5e-9   # IGRF-13 (2020) dipole terms [T]


def earth_field_ned_gauss(lat_deg: float, lon_deg: float) -> tuple[float, float, float]:
    for (la, lo), field in KNOWN_SITES.items():
        if abs(la - lat_deg) < 0.5 and abs(lo - lon_deg) < 0.5:
            return field
    th, ph = math.radians(90.0 - lat_deg), math.radians(lon_deg)
    c = _G10 * math.cos(th) + (_G11 * math.cos(ph) + _H11 * math.sin(ph)) * math.sin(th)
    # B = -grad V for the degree-1 potential at the earth's surface
    b_r = 2.0 * c
    b_th = -(_G10 * -math.sin(th) + (_G11 * math.cos(ph) + _H11 * math.sin(ph)) * math.cos(th))
    b_ph = -(-_G11 * math.sin(ph) + _H11 * math.cos(ph))
    tesla_to_gauss = 1e4
    return (-b_th * tesla_to_gauss, b_ph * tesla_to_gauss, -b_r * tesla_to_gauss)


class Magnetometer:
    def __init__(self, field_ned_gauss, noise_gauss: float, noise):
        self.field_ned = tuple(field_ned_gauss)
        self.noise_gauss = noise_gauss
        self._noise = noise

    def sample(self, q_wxyz) -> tuple[float, float, float]:
        bx, by, bz = rotate_ned_to_body(q_wxyz, self.field_ned)
        n = self.noise_gauss
        if n > 0.0:
            g = self._noise.gauss
            return bx + n * g(), by + n * g(), bz + n * g()
        return bx, by, bz
