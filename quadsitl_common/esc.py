"""Seed 001 eq. 6.62, the ESC input voltage <-> pulse width mapping, for both ends of the wire.

    T_on = 1000 us            for V <= 1 V
    T_on = 250 V + 750 us     for 1 < V <= 5 V      (V clamped to [0, 5] first)

The firmware maps its controller's volts to pulses with ``volts_to_pulse_us``; the plant's ESC
reads the pulse back with ``pulse_us_to_volts`` (1000 us reads as 1 V: below every motor's
dead zone, so the motor is stopped).
"""
from __future__ import annotations

import math

V_MIN, V_MAX = 0.0, 5.0              # the ESC's input range in the seed
PULSE_MIN_US, PULSE_MAX_US = 1000.0, 2000.0


def volts_to_pulse_us(voltage_v: float) -> float:
    """Eq. 6.62; a non-finite voltage reads as 0 V."""
    if not math.isfinite(voltage_v):
        return PULSE_MIN_US
    v = V_MIN if voltage_v < V_MIN else V_MAX if voltage_v > V_MAX else voltage_v
    return PULSE_MIN_US if v <= 1.0 else 250.0 * v + 750.0


def pulse_us_to_volts(pulse_us: float) -> float:
    """ESC side of eq. 6.62: pulse width -> control voltage in [1, 5]."""
    # clamp without min/max calls: the plant runs this four times a period
    p = PULSE_MIN_US if not pulse_us > PULSE_MIN_US else pulse_us
    if p > PULSE_MAX_US:
        p = PULSE_MAX_US
    return (p - 750.0) / 250.0
