"""TickPacer on a fake clock: absolute schedule, spin, re-anchoring, statistics."""
import pytest

from firmware_py.hal.pacing import TickPacer

PERIOD = 0.0025                      # 400 Hz


class FakeTime:
    """A clock that moves only when read (``read_step``, so busy-waits end) or slept on.

    ``oversleep`` is how late every sleep wakes (a float, or a list consumed one per sleep).
    """

    def __init__(self, read_step=1e-6, oversleep=0.0):
        self.t = 100.0
        self.read_step = read_step
        self.oversleep = oversleep
        self.sleeps = []

    def clock(self):
        self.t += self.read_step
        return self.t

    def sleep(self, d):
        assert d > 0
        self.sleeps.append(d)
        extra = self.oversleep.pop(0) if isinstance(self.oversleep, list) else self.oversleep
        self.t += d + extra

    def work(self, s):
        self.t += s


def pacer(ft, **kw):
    return TickPacer(PERIOD, clock=ft.clock, sleep=ft.sleep, **kw)


def test_first_wait_starts_the_schedule_without_sleeping():
    ft = FakeTime()
    p = pacer(ft)
    assert p.wait() == 0.0
    assert ft.sleeps == [] and p.ticks == 0


def test_tick_starts_follow_an_absolute_schedule_whatever_the_work_takes():
    ft = FakeTime(read_step=2e-6)
    p = pacer(ft)
    p.wait()
    t0 = ft.t
    for n in range(1, 200):
        ft.work((n % 7) * 0.0003)        # 0 .. 1.8 ms of work per tick
        late = p.wait()
        assert ft.t - t0 == pytest.approx(n * PERIOD, abs=1e-5)
        assert 0.0 <= late <= 4e-6


def test_no_drift_over_ten_thousand_ticks_when_every_sleep_wakes_late():
    ft = FakeTime(oversleep=1e-4)        # every sleep 100 us late, no spin to absorb it
    p = pacer(ft, spin_s=0.0)
    p.wait()
    t0 = ft.t
    for _ in range(10_000):
        ft.work(0.001)
        p.wait()
    # a relative schedule would be 10,000 x 100 us = 1 s behind; the absolute one is 100 us
    assert ft.t - t0 - 10_000 * PERIOD == pytest.approx(1e-4, abs=1e-5)
    assert p.lateness_percentiles_us()[1] == pytest.approx(100.0, abs=10.0)


def test_spin_absorbs_sleep_lateness_shorter_than_spin_s_and_counts_its_cost():
    ft = FakeTime(read_step=5e-6, oversleep=3e-4)
    p = pacer(ft, spin_s=0.0008)
    p.wait()
    for _ in range(100):
        assert p.wait() <= 5e-6
    assert p.late_count == 0
    # each tick spins the 0.8 ms left after the sleep minus the 0.3 ms it woke late
    assert p.spin_time_s == pytest.approx(100 * 0.0005, rel=0.05)
    assert p.spin_fraction == pytest.approx(0.0005 / PERIOD, rel=0.05)


def test_a_short_stall_is_caught_up_on_the_same_schedule():
    ft = FakeTime()
    p = pacer(ft, reanchor_after_periods=4)
    p.wait()
    t0 = ft.t
    ft.work(3.5 * PERIOD)
    lates = [p.wait() for _ in range(4)]
    assert lates[0] == pytest.approx(2.5 * PERIOD, abs=1e-5)
    assert lates[1] == pytest.approx(1.5 * PERIOD, abs=1e-5)
    assert lates[2] == pytest.approx(0.5 * PERIOD, abs=1e-5)
    assert lates[3] < 1e-5 and ft.t - t0 == pytest.approx(4 * PERIOD, abs=1e-5)
    assert p.overruns == 2 and p.late_count == 3 and p.reanchors == 0


def test_a_long_stall_re_anchors_instead_of_bursting():
    ft = FakeTime()
    p = pacer(ft, reanchor_after_periods=4)
    p.wait()
    ft.work(10 * PERIOD)
    assert p.wait() == pytest.approx(9 * PERIOD, abs=1e-5)
    assert p.reanchors == 1 and p.overruns == 1
    restart = ft.t
    n_sleeps = len(ft.sleeps)
    assert p.wait() < 1e-5                       # the next tick waits a full period: no burst
    assert len(ft.sleeps) == n_sleeps + 1
    assert ft.t - restart == pytest.approx(PERIOD, abs=1e-5)


def test_percentiles_use_nearest_rank_over_the_window():
    ft = FakeTime(read_step=0.0, oversleep=[k * 1e-6 for k in range(1, 101)])   # 1 .. 100 us late
    p = pacer(ft, spin_s=0.0)
    p.wait()
    for _ in range(100):
        p.wait()
    p50, p99, mx = p.lateness_percentiles_us()
    assert (p50, p99, mx) == (pytest.approx(50.0, abs=1e-3), pytest.approx(99.0, abs=1e-3),
                              pytest.approx(100.0, abs=1e-3))
    assert p.late_count == 0 and p.ticks == 100


def test_the_window_is_bounded_and_forgets_old_ticks():
    ft = FakeTime(read_step=0.0, oversleep=[4e-4] * 50 + [1e-5] * 200)
    p = pacer(ft, spin_s=0.0, window=100)
    p.wait()
    for _ in range(250):
        p.wait()
    assert p.lateness_percentiles_us()[2] == pytest.approx(10.0, abs=1e-3)
    assert len(p._lateness_s) == 100
    assert p.ticks == 250 and p.late_count == 0          # 400 us is late only above 500 us


def test_late_ticks_are_counted_above_the_threshold():
    ft = FakeTime(read_step=0.0, oversleep=[6e-4, 1e-4, 2.6e-3])
    p = pacer(ft, spin_s=0.0)
    p.wait()
    for _ in range(4):
        p.wait()
    assert p.late_count == 2 and p.overruns == 1


def test_empty_statistics_are_zero():
    p = TickPacer(PERIOD)
    assert p.lateness_percentiles_us() == (0.0, 0.0, 0.0) and p.spin_fraction == 0.0


@pytest.mark.parametrize("kw", [dict(period_s=0.0), dict(period_s=PERIOD, spin_s=-1.0),
                                dict(period_s=PERIOD, window=0)])
def test_bad_settings_are_refused(kw):
    with pytest.raises(ValueError):
        TickPacer(**kw)
