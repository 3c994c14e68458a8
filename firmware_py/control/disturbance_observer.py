"""Constant-disturbance observer of seed 000 sec. 5.1.4 (after Franklin [27]), one per NED axis.

Model per axis: y'' = a + d, d' = 0, with y the estimated position, a the acceleration the
law knows it applies (thrust at the present attitude, gravity, the airframe's drag at the
estimated velocity) and d the unknown constant. The observer of (y, y', d) is the plant
observer augmented by an integrator on the output estimation error (the extra eigenvalue):
    y^' = v^ + l1 r,   v^' = a + d^ + l2 r,   d^' = l3 r,   r = y - y^,
with (s + w)^3 = s^3 + l1 s^2 + l2 s + l3: a triple pole at -w (l1 = 3w, l2 = 3w^2, l3 = w^3).
Sampled as predict (the applied acceleration over the last dt) then correct (gains dt L on
the new position); at the 400 Hz loop w dt < 0.01, so its poles are those of the continuous
observer to a fraction of a percent. The estimate is clamped to +-``limit_m_s2``; the law subtracts it.
"""
from __future__ import annotations

import math


class DisturbanceObserver:
    """Three NED axes; ``update(pos, vel, accel_applied, dt) -> d_hat`` (m/s^2 each)."""

    def __init__(self, omega_rad_s: float, limit_m_s2: float = 3.0) -> None:
        if not (math.isfinite(omega_rad_s) and omega_rad_s > 0.0):
            raise ValueError(f"observer poles must be positive and finite, got {omega_rad_s!r}")
        if not (math.isfinite(limit_m_s2) and limit_m_s2 > 0.0):
            raise ValueError(f"observer limit must be positive, got {limit_m_s2!r}")
        w = omega_rad_s
        self.omega_rad_s = w
        self.l1, self.l2, self.l3 = 3.0 * w, 3.0 * w * w, w ** 3
        self.limit_m_s2 = limit_m_s2
        self.reset()

    def reset(self) -> None:
        self.started = False
        self.y = [0.0, 0.0, 0.0]
        self.v = [0.0, 0.0, 0.0]
        self.d = [0.0, 0.0, 0.0]

    @property
    def estimate(self) -> tuple[float, float, float]:
        d = self.d
        return d[0], d[1], d[2]

    def update(self, pos, vel, accel, dt: float) -> tuple[float, float, float]:
        """One step: ``accel`` is what was applied over the last dt; pos/vel the new estimate
        (vel only seeds the observer on its first call)."""
        if not self.started:
            self.started = True
            self.y = [pos[0], pos[1], pos[2]]
            self.v = [vel[0], vel[1], vel[2]]
            return self.estimate
        l1, l2, l3, lim = self.l1, self.l2, self.l3, self.limit_m_s2
        y, v, d = self.y, self.v, self.d
        half = 0.5 * dt * dt
        for j in range(3):
            aj = accel[j] + d[j]                      # predict over the last dt ...
            yp = y[j] + dt * v[j] + half * aj
            vp = v[j] + dt * aj
            r = pos[j] - yp                           # ... and correct with the new estimate
            y[j] = yp + dt * l1 * r
            v[j] = vp + dt * l2 * r
            dj = d[j] + dt * l3 * r
            d[j] = -lim if dj < -lim else lim if dj > lim else dj
        return d[0], d[1], d[2]
