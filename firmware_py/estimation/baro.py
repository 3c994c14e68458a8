"""Barometer channel of the estimator: the down axis from ISA pressure height.

z is relative to the start (z = 0): the reference height is the mean of the samples while
the attitude settles at the start, and after a gap z continues from its current value.
Gain ``nav_baro.M``, designed at the barometer period.
"""
from __future__ import annotations

from .design import pressure_altitude_m
from .gains import TickGains
from .nav import NavState


class BaroChannel:
    def __init__(self, gains: TickGains):
        self._m_baro = gains.m_baro
        self._timeout_us = gains.baro_timeout_us
        self.ref_m: float | None = None     # pressure height of z = 0 [m]
        self._ref_n = 0                     # samples averaged into ref_m (0: done settling)
        self.last_us: int | None = None

    def fresh(self, t_us: int) -> bool:
        return self.last_us is not None and t_us - self.last_us <= self._timeout_us

    def update(self, p_pa: float, t_us: int, attitude_valid: bool, nav: NavState, corr: list) -> None:
        """Correct the down channel with one pressure sample [Pa]; ``corr`` as in DelayLine."""
        h = pressure_altitude_m(p_pa)
        if self.ref_m is None or not self.fresh(t_us):
            # first sample, or back after a gap: z continues from its current value
            self.ref_m = h + nav.pd
            self._ref_n = 1
        elif self._ref_n and not attitude_valid:
            # still settling at the start (z = 0): its height is the mean of the samples so
            # far, since one sample would put its own noise into every later z
            n = self._ref_n + 1
            self.ref_m += (h - self.ref_m) / n
            self._ref_n = n
        else:
            self._ref_n = 0
        self.last_us = t_us
        z = -(h - self.ref_m)
        e = z - nav.pd
        k0, k1, k2 = self._m_baro
        nav.pd += k0 * e
        nav.vd += k1 * e
        nav.bd += k2 * e
        corr[2] += k0 * e
        corr[5] += k1 * e
