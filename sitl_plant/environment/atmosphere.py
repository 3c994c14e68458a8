"""Gravity and the ISA troposphere (ICAO Doc 7488), the single place for these constants."""
from __future__ import annotations

GRAVITY_M_S2 = 9.80665          # standard gravity
SEA_LEVEL_PA = 101325.0
SEA_LEVEL_K = 288.15
LAPSE_K_M = 0.0065
R_AIR = 287.05287               # J/(kg K)
_EXP = GRAVITY_M_S2 / (R_AIR * LAPSE_K_M)   # 5.25588


def temperature_k(alt_amsl_m: float) -> float:
    return SEA_LEVEL_K - LAPSE_K_M * alt_amsl_m


def pressure_pa(alt_amsl_m: float) -> float:
    """ISA static pressure at a geopotential altitude (troposphere)."""
    return SEA_LEVEL_PA * (temperature_k(alt_amsl_m) / SEA_LEVEL_K) ** _EXP


def pressure_altitude_m(p_pa: float) -> float:
    """Inverse of ``pressure_pa``."""
    return (SEA_LEVEL_K / LAPSE_K_M) * (1.0 - (p_pa / SEA_LEVEL_PA) ** (1.0 / _EXP))


def density_kg_m3(alt_amsl_m: float) -> float:
    return pressure_pa(alt_amsl_m) / (R_AIR * temperature_k(alt_amsl_m))
