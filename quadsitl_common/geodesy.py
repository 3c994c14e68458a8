"""Flat-earth projection about an origin, the one used by the plant's GPS and the firmware."""
from __future__ import annotations

import math

EARTH_RADIUS_M = 6378137.0   # WGS-84 equatorial radius


def ned_to_geodetic(n_m: float, e_m: float, d_m: float, origin) -> tuple[float, float, float]:
    """NED offset [m] from origin (lat deg, lon deg, alt m AMSL) -> (lat deg, lon deg, alt m AMSL)."""
    lat0, lon0, alt0 = origin
    lat = lat0 + math.degrees(n_m / EARTH_RADIUS_M)
    lon = lon0 + math.degrees(e_m / (EARTH_RADIUS_M * math.cos(math.radians(lat0))))
    return lat, lon, alt0 - d_m


def geodetic_to_ned(lat_deg: float, lon_deg: float, alt_m: float, origin) -> tuple[float, float, float]:
    """Inverse of ``ned_to_geodetic``."""
    lat0, lon0, alt0 = origin
    n = math.radians(lat_deg - lat0) * EARTH_RADIUS_M
    e = math.radians(lon_deg - lon0) * EARTH_RADIUS_M * math.cos(math.radians(lat0))
    return n, e, alt0 - alt_m
