"""One axis of a linear compensator in plain floats, and the sample clock of the control laws.

A compensator C(s) of seed 000 sec. 5.1 (PD, lead, PID) is flown in its partial fractions
(``design.seed000.Compensator.partial_fractions``):
    u = D e + Kd (r' - y') + sum_i c_i x_i + c_I x_I,
    x_i' = -p_i x_i + e   (first-order lags),   x_I' = e   (the integrator),   e = r - y.
The derivative term (PD only: K(s + z) is improper) uses the measured rate y' and the
reference's rate r', so nothing noisy is differentiated. Each lag is discretised exactly for an
input held over the sample (ZOH: x+ = a x + b e, a = exp(-p dt), b = (1 - a) / p), the
integrator by x_I+ = x_I + dt e; the output uses the state before the update, so the discrete
loop is the ZOH equivalent that ``design.seed000.cascade_problem`` checks. The coefficients are
recomputed only when dt changes (lockstep: never).

Integrator: conditional integration (the caller says when its error was clamped) and a clamp
on its contribution c_I x_I to ``int_limit`` in output units (m/s^2, rad/s^2), so a slow zero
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

    def __init__(self, fractions, int_limit: float) -> None:
        self.derivative = fractions.derivative
        self.direct = fractions.direct
        self.poles = tuple(p for p, _ in fractions.lags)
        self.residues = tuple(c for _, c in fractions.lags)
        self.c_int = fractions.integral
        # the bound on x_I that keeps |c_I x_I| <= int_limit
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
        u = self.direct * e + self.derivative * de + self.c_int * self.x_int
        x = self.x
        for i, (a, b) in enumerate(self._ab):
            u += self.residues[i] * x[i]
            x[i] = a * x[i] + b * e
        if integrate and self.c_int:
            xi = self.x_int + e * dt
            lim = self.x_int_limit
            self.x_int = -lim if xi < -lim else lim if xi > lim else xi
        return u

    @property
    def integral_output(self) -> float:
        """The integrator's present contribution c_I x_I (output units)."""
        return self.c_int * self.x_int
