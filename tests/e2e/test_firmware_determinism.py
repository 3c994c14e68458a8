"""Lockstep determinism: the same seed and inputs give the same trajectory, at any speed."""
import numpy as np
import pytest

from sitl_plant import truth_log
from tests.e2e.sitl_run import Sitl

SCHEDULE = "2.5:arm;3:takeoff 2;9:land"


def flight(tmp_path, name, speed, duration):
    d = tmp_path / name
    d.mkdir()
    run = Sitl(d, speed=speed, seed=4, plant_args=["--duration", str(duration)],
               firmware_args=["--wipe", "--commands", SCHEDULE])
    run.procs.plant.wait(timeout=300)
    run.stop()
    return truth_log.load(run.truth_path), run.log_text()


def test_two_runs_with_the_same_seed_give_identical_truth_logs(tmp_path):
    a, log_a = flight(tmp_path, "a", "max", 12)
    b, _ = flight(tmp_path, "b", "max", 12)
    assert "scheduled takeoff: accepted" in log_a
    assert a["d_m"].min() < -1.5                 # it really flew
    for col in a:
        assert np.array_equal(a[col], b[col]), col


@pytest.mark.slow
def test_speed_max_equals_speed_1_for_the_first_5_s(tmp_path):
    fast, _ = flight(tmp_path, "fast", "max", 5)
    slow, _ = flight(tmp_path, "slow", "1", 5)
    assert len(fast["time_s"]) == len(slow["time_s"]) == 2001
    assert fast["d_m"].min() < -0.5
    for col in fast:
        assert np.array_equal(fast[col], slow[col]), col
