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
        b = self.bias
        n, walk = self.noise_std, self.bias_walk
        if walk > 0.0 and n > 0.0:
            # the usual case, every period: the six deviates in one draw, in the order of the
            # general case below (bias walk x, y, z, then white noise x, y, z)
            w0, w1, w2, e0, e1, e2 = self._noise.normals(6)
            s = walk * math.sqrt(dt_s)
            b0 = b[0] = b[0] + s * w0
            b1 = b[1] = b[1] + s * w1
            b2 = b[2] = b[2] + s * w2
            return truth[0] + b0 + n * e0, truth[1] + b1 + n * e1, truth[2] + b2 + n * e2
        g = self._noise.gauss
        if walk > 0.0:
            s = walk * math.sqrt(dt_s)
            b[0] += s * g(); b[1] += s * g(); b[2] += s * g()
        if n > 0.0:
            return (truth[0] + b[0] + n * g(), truth[1] + b[1] + n * g(), truth[2] + b[2] + n * g())
        return (truth[0] + b[0], truth[1] + b[1], truth[2] + b[2])
