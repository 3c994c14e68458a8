"""One axis of a linear compensator in plain floats, and the sample clock of the control laws.

A compensator C(s) of seed 000 sec. 5.1 (PD, lead, PID) is flown in its *rate form*
(``design.seed000.Compensator.rate_form``): each first-order lag of its partial fractions,
c / (s + p) acting on e, is written (c / p) e - (c / p) [s / (s + p)] e, and s e = e' is taken
from the measured rate, so
    u = P e + I x_I + Kd e' + sum_i g_i x_i,   x_i' = -p_i x_i + e',   x_I' = e,
    e = r - y,   e' = r' - y'  (the reference's rate minus the measured rate).
That is C(s) exactly, nothing noisy is differentiated (K(s + z) of the PD is Kd e'), and when the
caller clamps a large error e the rate terms still damp (a far set point gives a cruise, not an
acceleration without end). Each lag is discretised exactly for an input held over the sample
(x+ = a x + b e', a = exp(-p dt), b = (1 - a) / p), the integrator by x_I+ = x_I + dt e; the
output uses the state before the update, so the discrete loop is the one that
``design.seed000.cascade_problem`` checks. The coefficients are recomputed only when dt changes.

Integrator: conditional integration (the caller says when its error was clamped) and a clamp
on its contribution I x_I to ``int_limit`` in output units (m/s^2, rad/s^2), so a slow zero
such as PID-opt's 0.092 rad/s cannot wind up without bound.
"""
from __future__ import annotations

import math


def lag_coeffs(pole: float, dt: float) -> tuple[float, float]:
    """(a, b) of x+ = a x + b e for x' = -pole x + e with e held over dt (exact)."""
    a = math.exp(-pole * dt)
    return a, (1.0 - a) / pole


class SampleClock:
    """dt from the sample timestamps, clamped to [0, max_s]; ``nominal_s`` after a reset."""

    def __init__(self, nominal_s: float, max_s: float) -> None:
        self.nominal_s = nominal_s
        self.max_s = max_s
        self.prev_us: int | None = None

    def reset(self) -> None:
        self.prev_us = None

    def dt_s(self, time_us: int) -> float:
        if self.prev_us is None:
            dt = self.nominal_s
        else:
            dt = (time_us - self.prev_us) * 1e-6
            dt = 0.0 if dt < 0.0 else self.max_s if dt > self.max_s else dt
        self.prev_us = time_us
        return dt


class SisoSection:
    """One axis of C(s): ``update(e, de, dt, integrate) -> u`` (see the module docstring)."""

    def __init__(self, form, int_limit: float) -> None:
        self.proportional = form.proportional
        self.derivative = form.derivative
        self.c_int = form.integral
        self.poles = tuple(p for p, _ in form.lags)
        self.gains = tuple(g for _, g in form.lags)
        # the bound on x_I that keeps |I x_I| <= int_limit
        self.x_int_limit = int_limit / abs(self.c_int) if self.c_int else 0.0
        self._dt = -1.0
        self._ab: tuple[tuple[float, float], ...] = ()
        self.reset()

    def reset(self) -> None:
        self.x = [0.0] * len(self.poles)
        self.x_int = 0.0

    def update(self, e: float, de: float, dt: float, integrate: bool = True) -> float:
        if dt != self._dt:
            self._dt = dt
            self._ab = tuple(lag_coeffs(p, dt) for p in self.poles)
        u = self.proportional * e + self.derivative * de + self.c_int * self.x_int
        x = self.x
        gains = self.gains
        for i, (a, b) in enumerate(self._ab):
            u += gains[i] * x[i]
            x[i] = a * x[i] + b * de
        if integrate and self.c_int:
            xi = self.x_int + e * dt
            lim = self.x_int_limit
            self.x_int = -lim if xi < -lim else lim if xi > lim else xi
        return u

    @property
    def integral_output(self) -> float:
        """The integrator's present contribution I x_I (output units)."""
        return self.c_int * self.x_int
