"""Wind: constant + scheduled steps + optional turbulence, and scheduled disturbance steps.

The wind velocity (NED, m/s) acts through the body's linear drag. Seed 000
(sec. 5.1.6, 5.2.2) tests its controllers against a persistent step of 0.5 m/s^2
in x; that is a ``DisturbanceStep``: an acceleration [m/s^2, NED] switched on at
a time and kept, applied as the force m a so the accelerometer feels it.

Turbulence is a first-order Gauss-Markov process per axis, the low-order
(Dryden-like) shape with correlation time L/V; it is drawn from the plant's one
seeded noise source so runs repeat exactly.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field


@dataclass(frozen=True)
class Step:
    time_s: float
    vector: tuple[float, float, float]


def parse_steps(text: str, what: str) -> list[Step]:
    """Parse ``"T:X,Y,Z;T:X,Y,Z"``."""
    steps = []
    for part in filter(None, (p.strip() for p in text.split(";"))):
        t, sep, vec = part.partition(":")
        try:
            values = tuple(float(v) for v in vec.split(","))
            if not sep or len(values) != 3:
                raise ValueError
            steps.append(Step(float(t), values))  # type: ignore[arg-type]
        except ValueError:
            raise ValueError(f"bad {what} step {part!r}: expected TIME_S:N,E,D") from None
        if not all(math.isfinite(v) for v in (steps[-1].time_s, *values)):
            raise ValueError(f"bad {what} step {part!r}: values must be finite")
    return sorted(steps, key=lambda s: s.time_s)


_NONE = (0.0, 0.0, 0.0)       # _sum_until of no steps


def _sum_until(steps: list[Step], t: float) -> tuple[float, float, float]:
    n = e = d = 0.0
    for s in steps:
        if s.time_s > t:
            break
        n += s.vector[0]; e += s.vector[1]; d += s.vector[2]
    return n, e, d


@dataclass
class Wind:
    constant_ned_m_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    steps: list[Step] = field(default_factory=list)              # wind velocity steps [m/s]
    disturbance_steps: list[Step] = field(default_factory=list)  # acceleration steps [m/s^2]
    turbulence_sigma_m_s: float = 0.0
    turbulence_tau_s: float = 2.0
    _gust: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])

    def update(self, t_s: float, dt_s: float, noise) -> None:
        """Advance the turbulence state by dt (noise: the plant's seeded source)."""
        if self.turbulence_sigma_m_s > 0.0:
            a = math.exp(-dt_s / self.turbulence_tau_s)
            b = self.turbulence_sigma_m_s * math.sqrt(1.0 - a * a)
            g = self._gust
            for i in range(3):
                g[i] = a * g[i] + b * noise.gauss()

    def advance(self, t_s: float, dt_s: float, noise):
        """``update``, then (``velocity_ned_m_s``, ``disturbance_accel_ned_m_s2``) at t: the
        plant's one call per period."""
        if self.turbulence_sigma_m_s > 0.0:
            self.update(t_s, dt_s, noise)
        return self.velocity_ned_m_s(t_s), self.disturbance_accel_ned_m_s2(t_s)

    def velocity_ned_m_s(self, t_s: float) -> tuple[float, float, float]:
        sn, se, sd = _sum_until(self.steps, t_s) if self.steps else _NONE
        cn, ce, cd = self.constant_ned_m_s
        gn, ge, gd = self._gust
        return cn + sn + gn, ce + se + ge, cd + sd + gd

    def disturbance_accel_ned_m_s2(self, t_s: float) -> tuple[float, float, float]:
        return _sum_until(self.disturbance_steps, t_s) if self.disturbance_steps else _NONE
