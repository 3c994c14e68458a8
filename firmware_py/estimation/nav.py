"""Navigation state of the estimator (NED position, velocity, specific-force bias) and the
GPS latency line that lets a fix of ``gps_delay_s`` ago correct the current state.

The line keeps, per tick, the state minus the sum of the corrections applied so far; adding
the current sum back gives the state of that tick with every later correction applied, so a
delayed fix is compared with what the estimate of its instant has become.
"""
from __future__ import annotations

from dataclasses import dataclass

_ZERO6 = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


@dataclass(slots=True)
class NavState:
    pn: float = 0.0             # position NED [m] from the origin (before it: from the start)
    pe: float = 0.0
    pd: float = 0.0
    vn: float = 0.0             # velocity NED [m/s]
    ve: float = 0.0
    vd: float = 0.0
    bn: float = 0.0             # specific-force bias NED [m/s^2]
    be: float = 0.0
    bd: float = 0.0
    a_kin: tuple[float, float, float] = (0.0, 0.0, 0.0)   # estimated kinematic accel, NED


class DelayLine:
    """Ring buffer of (pos, vel) minus the corrections so far, ``delay_ticks`` + 1 long.

    ``corr`` is the running sum of the corrections [pn, pe, pd, vn, ve, vd]: every update
    that moves the navigation state adds what it moved here too."""

    def __init__(self, delay_ticks: int):
        self.delay_ticks = delay_ticks
        self._hist = [_ZERO6] * (delay_ticks + 1)
        self._len = 0
        self._tick = 0
        self.corr = [0.0] * 6

    def delayed(self, nav: NavState) -> tuple[float, ...]:
        """(pos, vel) NED of gps_delay_s ago, with every correction since then applied."""
        n = len(self._hist)
        back = min(self.delay_ticks, self._len)
        if back == 0:
            return (nav.pn, nav.pe, nav.pd, nav.vn, nav.ve, nav.vd)
        h = self._hist[(self._tick - back) % n]
        c = self.corr
        return tuple(h[i] + c[i] for i in range(6))

    def push(self, nav: NavState) -> None:
        """This tick's entry (state minus corrections so far)."""
        c = self.corr
        n = len(self._hist)
        self._hist[self._tick % n] = (nav.pn - c[0], nav.pe - c[1], nav.pd - c[2],
                                      nav.vn - c[3], nav.ve - c[4], nav.vd - c[5])
        self._tick += 1
        if self._len < n:
            self._len += 1
