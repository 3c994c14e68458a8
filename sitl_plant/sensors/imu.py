"""Gyroscope and accelerometer: truth + bias (random walk) + white noise, FRD axes."""
from __future__ import annotations

import math


class ImuAxis3:
    """Three axes of one inertial sensor."""

    def __init__(self, noise_std: float, bias_walk_per_sqrt_s: float, noise):
        self.noise_std = noise_std
        self.bias_walk = bias_walk_per_sqrt_s
        self.bias = [0.0, 0.0, 0.0]
        self._noise = noise

    def sample(self, truth, dt_s: float) -> tuple[float, float, float]:
        g = self._noise.gauss
        b = self.bias
        if self.bias_walk > 0.0:
            s = self.bias_walk * math.sqrt(dt_s)
            b[0] += s * g(); b[1] += s * g(); b[2] += s * g()
        n = self.noise_std
        if n > 0.0:
            return (truth[0] + b[0] + n * g(), truth[1] + b[1] + n * g(), truth[2] + b[2] + n * g())
        return (truth[0] + b[0], truth[1] + b[1], truth[2] + b[2])
