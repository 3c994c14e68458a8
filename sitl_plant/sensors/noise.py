"""The plant's single seeded noise source.

Normal deviates are drawn from numpy's PCG64 in blocks and handed out one at a
time: the same seed and the same sequence of requests give the same samples.
"""
from __future__ import annotations

import numpy as np

_BLOCK = 8192


class NoiseSource:
    def __init__(self, seed: int):
        self._rng = np.random.Generator(np.random.PCG64(seed))
        self._buf: list[float] = []
        self._i = 0

    def gauss(self) -> float:
        """One standard normal deviate."""
        i = self._i
        if i >= len(self._buf):
            self._buf = self._rng.standard_normal(_BLOCK).tolist()
            i = 0
        self._i = i + 1
        return self._buf[i]

    def normals(self, k: int) -> list[float]:
        """The next ``k`` deviates, the ones ``k`` calls of ``gauss`` would give."""
        i = self._i
        j = i + k
        if j <= len(self._buf):
            self._i = j
            return self._buf[i:j]
        return [self.gauss() for _ in range(k)]
