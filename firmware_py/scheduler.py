"""The main loop as a table (ArduPilot SCHED_TASK style).

``Task(fn, rate_hz, max_time_us, priority)``: tasks whose rate equals the loop
rate run every tick in table order (the data flow: sensors -> estimator ->
controller -> mixer -> PWM out); slower tasks run on ticks that are multiples of
loop_rate / rate_hz, which must be an integer (checked at start-up, like
Crazyflie's RATE_DO_EXECUTE). Each task's run time is measured with a wall-clock
timer given by the HAL; a run longer than max_time_us is an overrun.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable


class SchedulerError(ValueError):
    pass


@dataclass
class Task:
    fn: Callable[[], None]
    rate_hz: float
    max_time_us: int
    priority: int = 0          # lower runs first among tasks due on the same tick
    name: str = ""


@dataclass
class TaskStats:
    runs: int = 0
    total_us: int = 0
    max_us: int = 0
    overruns: int = 0

    @property
    def mean_us(self) -> float:
        return self.total_us / self.runs if self.runs else 0.0


@dataclass
class Scheduler:
    loop_rate_hz: int
    tasks: list[Task]
    timer: Callable[[], int]           # wall-clock microseconds (HAL), only for measurement
    stats: dict[str, TaskStats] = field(default_factory=dict)
    tick_count: int = 0
    load: float = 0.0                  # fraction of the tick period spent in tasks (smoothed)

    def __post_init__(self):
        if self.loop_rate_hz <= 0:
            raise SchedulerError(f"loop rate must be positive, got {self.loop_rate_hz}")
        self._divisors = []
        for i, t in enumerate(self.tasks):
            t.name = t.name or getattr(t.fn, "__name__", f"task{i}")
            div = self.loop_rate_hz / t.rate_hz if t.rate_hz > 0 else 0
            if t.rate_hz <= 0 or t.rate_hz > self.loop_rate_hz or abs(div - round(div)) > 1e-9:
                raise SchedulerError(f"task {t.name}: rate {t.rate_hz:g} Hz does not divide the "
                                     f"loop rate {self.loop_rate_hz} Hz")
            self._divisors.append(round(div))
            self.stats[t.name] = TaskStats()
        # stable order: fast tasks in table order first, then by priority
        order = sorted(range(len(self.tasks)),
                       key=lambda i: (self._divisors[i] != 1, self.tasks[i].priority, i))
        # (divisor, task, stats) in that order, so a tick looks nothing up
        self._rows = [(self._divisors[i], self.tasks[i], self.stats[self.tasks[i].name]) for i in order]
        self._period_us = 1e6 / self.loop_rate_hz

    def tick(self) -> None:
        """Run every task due on this tick."""
        n = self.tick_count
        timer = self.timer
        busy = 0
        for div, task, st in self._rows:
            if n % div:
                continue
            t0 = timer()
            task.fn()
            dt = timer() - t0
            busy += dt
            st.runs += 1
            st.total_us += dt
            if dt > st.max_us:
                st.max_us = dt
            if dt > task.max_time_us:
                st.overruns += 1
        self.load += 0.01 * (busy / self._period_us - self.load)
        self.tick_count = n + 1

    def overruns(self) -> int:
        return sum(s.overruns for s in self.stats.values())
