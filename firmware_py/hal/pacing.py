"""Real-time tick pacing for ``--realtime``: start every loop tick on time, and say how late it was.

``time.sleep`` alone wakes late by the kernel's timer slack plus scheduling delay (tens of
microseconds on an idle machine, milliseconds on a busy one), and a schedule of the form
"sleep one period after the last tick" adds each tick's lateness to the next one, so the loop
drifts. ``TickPacer`` keeps an absolute schedule (tick n starts at anchor + n * period, so
nothing accumulates), sleeps until ``spin_s`` before the deadline and busy-waits the rest
(issue 10: p99 lateness <= 0.5 ms; the busy-wait is what buys it, and ``spin_time_s`` /
``spin_fraction`` say what it costs in CPU). After a stall longer than a few periods it
re-anchors at the present rather than running a burst of back-to-back ticks to catch up
(a burst would feed the controller ticks with almost no elapsed time), and counts that.

The clock and sleep are injected so tests run on a fake clock. This is a HAL module: the
firmware logic never sees time, only the tick.
"""
from __future__ import annotations

import math
import time
from collections import deque
from typing import Callable

DEFAULT_SPIN_S = 0.0008     # covers a typical idle-machine sleep overshoot (~0.1-0.3 ms) with margin


class TickPacer:
    """Absolute-schedule tick pacer with sleep-then-spin waiting and lateness statistics.

    Parameters
    ----------
    period_s : the tick period (1 / loop rate).
    clock : a monotonic clock in seconds (``time.perf_counter``).
    sleep : a sleep in seconds (``time.sleep``).
    spin_s : how long before the deadline to stop sleeping and busy-wait; 0 sleeps only.
    late_threshold_s : a tick starting later than this counts in ``late_count`` (issue 10's 0.5 ms).
    reanchor_after_periods : when a tick would start more than this many periods late,
        the schedule restarts from now instead of catching up (counted in ``reanchors``).
    window : how many recent ticks the percentiles are taken over (bounded memory).
    """

    def __init__(self, period_s: float, *, clock: Callable[[], float] = time.perf_counter,
                 sleep: Callable[[float], None] = time.sleep, spin_s: float = DEFAULT_SPIN_S,
                 late_threshold_s: float = 0.0005, reanchor_after_periods: float = 4.0,
                 window: int = 4096):
        if not period_s > 0 or spin_s < 0 or window < 1:
            raise ValueError("period_s must be > 0, spin_s >= 0 and window >= 1")
        self.period_s = period_s
        self.spin_s = spin_s
        self.late_threshold_s = late_threshold_s
        self.reanchor_after_s = reanchor_after_periods * period_s
        self._clock = clock
        self._sleep = sleep
        self._anchor: float | None = None      # start of tick 0 of the current schedule
        self._n = 0                            # ticks since the anchor
        self._started: float | None = None     # first wait(), for spin_fraction
        self._lateness_s: deque[float] = deque(maxlen=window)
        self.ticks = 0              # ticks paced (the anchoring first call excluded)
        self.late_count = 0         # ticks started later than late_threshold_s
        self.overruns = 0           # ticks started more than one period late
        self.reanchors = 0          # schedule restarts after falling far behind
        self.spin_time_s = 0.0      # wall time spent busy-waiting (CPU burned on purpose)

    def wait(self) -> float:
        """Block until the next tick start; return how late it starts, in seconds (>= 0)."""
        clock = self._clock
        now = clock()
        if self._anchor is None:              # the first tick starts the schedule
            self._anchor = self._started = now
            return 0.0
        self._n += 1
        deadline = self._anchor + self._n * self.period_s   # product, not a running sum: no drift
        if now - deadline > self.reanchor_after_s:
            self.reanchors += 1
            self._anchor, self._n = now, 0
            return self._record(now - deadline)
        if deadline - now > self.spin_s:
            self._sleep(deadline - now - self.spin_s)
            now = clock()
        if now < deadline:
            spin_from = now
            while now < deadline:
                now = clock()
            self.spin_time_s += now - spin_from
        return self._record(now - deadline)

    def _record(self, late_s: float) -> float:
        late_s = max(late_s, 0.0)
        self.ticks += 1
        self._lateness_s.append(late_s)
        if late_s > self.late_threshold_s:
            self.late_count += 1
        if late_s > self.period_s:
            self.overruns += 1
        return late_s

    def lateness_percentiles_us(self) -> tuple[float, float, float]:
        """(p50, p99, max) lateness in microseconds over the window (nearest rank); zeros if empty."""
        data = sorted(self._lateness_s)
        if not data:
            return 0.0, 0.0, 0.0

        def rank(p: float) -> float:
            return data[max(math.ceil(p / 100.0 * len(data)) - 1, 0)] * 1e6

        return rank(50), rank(99), data[-1] * 1e6

    @property
    def spin_fraction(self) -> float:
        """Share of the wall time since the first tick spent busy-waiting (~ CPU cost of spinning)."""
        if self._started is None:
            return 0.0
        elapsed = self._clock() - self._started
        return self.spin_time_s / elapsed if elapsed > 0 else 0.0
