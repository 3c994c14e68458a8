"""The estimator's NED origin: set by the first good GPS fix, its altitude refined by GPS.

Flat earth about it (``quadsitl_common.geodesy``, R = 6378137 m). Its lat/lon are the first
fix's; its altitude is that of z = 0 (the start), learnt from GPS height against the
barometric z with the start-up gains and then ``origin_alt.M``.
"""
from __future__ import annotations

from dataclasses import dataclass

from quadsitl_common.geodesy import geodetic_to_ned


@dataclass(slots=True)
class NedOrigin:
    lla: tuple[float, float, float] | None = None   # lat deg, lon deg, alt m AMSL of NED (0, 0, 0)
    alt_correction_m: float = 0.0   # GPS-learnt change of the altitude since it was set
    alt_fixes: int = 0              # GPS heights used for the altitude (start-up gain index)

    def to_ned(self, lat_deg: float, lon_deg: float, alt_amsl_m: float) -> tuple[float, float, float]:
        return geodetic_to_ned(lat_deg, lon_deg, alt_amsl_m, self.lla)

    def refine_alt(self, e_down_m: float, gain_schedule: tuple[float, ...]) -> None:
        """One GPS height innovation (down, m): the datum of z = 0 moves, z stays barometric."""
        n_alt = self.alt_fixes
        k = gain_schedule[n_alt if n_alt < len(gain_schedule) else -1] * e_down_m
        self.alt_fixes = n_alt + 1
        lat0, lon0, alt0 = self.lla
        self.lla = (lat0, lon0, alt0 - k)
        self.alt_correction_m -= k
