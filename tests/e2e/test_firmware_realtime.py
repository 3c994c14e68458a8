"""Real-time mode: the firmware on its own wall-clock timer, the plant paced to the wall clock."""
import re

from tests.e2e.sitl_run import Sitl


def test_a_deliberately_slow_task_is_counted_as_overrun_in_real_time_mode(tmp_path):
    run = Sitl(tmp_path, speed="1", plant_args=["--no-lockstep", "--duration", "3"],
               firmware_args=["--wipe", "--realtime", "--debug-slow-task-us", "3000"])
    run.procs.plant.wait(timeout=60)
    run.stop()
    log = run.log_text()
    m = re.search(r"debug_slow (\d+)/(\d+) \((\d+)\)", log)
    assert m, log
    assert int(m.group(2)) >= 3000                         # it really ran 3 ms
    ticks = int(re.search(r"after (\d+) ticks", log).group(1))
    assert ticks > 600                                     # ~400 Hz on the wall clock for ~2-3 s
    assert int(m.group(3)) >= ticks // 40 - 2              # every 10 Hz run of the slow task overran


def test_real_time_mode_reports_how_late_its_ticks_started(tmp_path):
    run = Sitl(tmp_path, speed="1", plant_args=["--no-lockstep", "--duration", "2"],
               firmware_args=["--wipe", "--realtime"])
    run.procs.plant.wait(timeout=60)
    run.stop()
    log = run.log_text()
    m = re.search(r"tick start lateness p50/p99/max (\d+)/(\d+)/(\d+) us, (\d+) late > 0.5 ms", log)
    assert m, log[-1500:]
    p50, p99, worst = (int(g) for g in m.groups()[:3])
    assert p50 <= p99 <= worst                              # the figures themselves are for `make bench`
