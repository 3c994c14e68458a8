"""Firmware side of Velosa 2011 eq. 6.62: ESC command voltage -> pulse width.

    T_on = 1000 us            for V <= 1 V
    T_on = 250 V + 750 us     for 1 < V <= 5 V      (V clamped to [0, 5] first)

then clamped to [PWM_MIN, PWM_MAX] (parameters); while disarmed every output is
PWM_DISARMED (1000 us: the ESC reads 1 V, below every motor's dead zone). The
plant's ESC model (sitl_plant.motor.pwm_us_to_voltage) inverts the same mapping.
The seed's text also mentions an Arduino map() of [0, 5] V onto [1000, 2000] us;
eq. 6.62 is what is implemented (control_spec.md A9).
"""
from __future__ import annotations

import math
from typing import Sequence

V_MIN, V_MAX = 0.0, 5.0
PWM_DISARMED_US = 1000.0


def volts_to_pulse_us(voltage_v: float) -> float:
    """Eq. 6.62 alone (no parameter clamp); a non-finite voltage reads as 0 V."""
    if not math.isfinite(voltage_v):
        return 1000.0
    v = min(max(voltage_v, V_MIN), V_MAX)
    return 1000.0 if v <= 1.0 else 250.0 * v + 750.0


class PwmMapper:
    """Volts -> pulse widths for the four motors, with the PWM_MIN/PWM_MAX/PWM_DISARMED limits."""

    def __init__(self, pwm_min_us: float = 1000.0, pwm_max_us: float = 2000.0,
                 pwm_disarmed_us: float = PWM_DISARMED_US):
        if not (math.isfinite(pwm_min_us) and math.isfinite(pwm_max_us)
                and math.isfinite(pwm_disarmed_us)):
            raise ValueError("PWM limits must be finite")
        if pwm_min_us > pwm_max_us:
            raise ValueError(f"PWM_MIN {pwm_min_us} us is above PWM_MAX {pwm_max_us} us")
        self.pwm_min_us = float(pwm_min_us)
        self.pwm_max_us = float(pwm_max_us)
        self.pwm_disarmed_us = float(pwm_disarmed_us)

    def __call__(self, volts: Sequence[float], armed: bool) -> tuple[float, ...]:
        if not armed:
            return (self.pwm_disarmed_us,) * len(volts)
        lo, hi = self.pwm_min_us, self.pwm_max_us
        out = []
        for v in volts:
            p = volts_to_pulse_us(v)
            out.append(lo if p < lo else hi if p > hi else p)
        return tuple(out)
