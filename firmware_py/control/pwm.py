"""Firmware side of Velosa 2011 eq. 6.62: ESC command voltage -> pulse width.

Eq. 6.62 itself is ``quadsitl_common.esc.volts_to_pulse_us`` (shared with the plant's ESC);
its pulse is then clamped to [PWM_MIN, PWM_MAX] (parameters); while disarmed every output is
PWM_DISARMED (1000 us: the ESC reads 1 V, below every motor's dead zone). The
plant's ESC model (quadsitl_common.esc.pulse_us_to_volts) inverts the same mapping.
The seed's text also mentions an Arduino map() of [0, 5] V onto [1000, 2000] us;
eq. 6.62 is what is implemented (control_spec.md A9).
"""
from __future__ import annotations

import math
from typing import Sequence

from quadsitl_common.esc import volts_to_pulse_us

PWM_DISARMED_US = 1000.0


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
