"""The loop table: rates, order, overruns."""
import time

import pytest

from firmware_py.hal.sitl import MonotonicTimer
from firmware_py.scheduler import Scheduler, SchedulerError, Task


def test_rates_that_do_not_divide_the_loop_rate_are_refused_at_start_up():
    with pytest.raises(SchedulerError, match="rate 7 Hz does not divide the loop rate 400 Hz"):
        Scheduler(400, [Task(lambda: None, 7, 100, name="odd")], timer=MonotonicTimer())
    with pytest.raises(SchedulerError, match="does not divide"):
        Scheduler(400, [Task(lambda: None, 800, 100, name="too_fast")], timer=MonotonicTimer())


def test_fast_tasks_run_every_tick_in_data_flow_order_and_slow_ones_at_their_rate():
    log = []
    tasks = [Task(lambda: log.append("sensors"), 400, 100, name="sensors"),
             Task(lambda: log.append("estimator"), 400, 100, name="estimator"),
             Task(lambda: log.append("telemetry"), 50, 100, priority=5, name="telemetry"),
             Task(lambda: log.append("heartbeat"), 1, 100, priority=1, name="heartbeat"),
             Task(lambda: log.append("pwm"), 400, 100, name="pwm")]
    s = Scheduler(400, tasks, timer=MonotonicTimer())
    for _ in range(400):
        s.tick()
    assert log[:5] == ["sensors", "estimator", "pwm", "heartbeat", "telemetry"]
    assert log.count("sensors") == 400 and log.count("telemetry") == 50 and log.count("heartbeat") == 1


def test_a_deliberately_slow_task_is_counted_as_overrun():
    def slow():
        time.sleep(0.003)          # real time: 3 ms in a 2.5 ms tick
    s = Scheduler(400, [Task(lambda: None, 400, 100, name="fast"), Task(slow, 100, 1000, name="slow")],
                  timer=MonotonicTimer())
    for _ in range(40):
        s.tick()
    assert s.stats["slow"].overruns == 10
    assert s.stats["fast"].overruns == 0
    assert s.load > 0.0


def test_the_navigator_runs_at_50_hz_or_the_fastest_slower_rate_that_divides_the_loop():
    from firmware_py.vehicle import navigator_rate_hz
    assert [navigator_rate_hz(r) for r in (400, 1000, 250, 120, 50, 30)] == [50, 50, 50, 40, 50, 30]
