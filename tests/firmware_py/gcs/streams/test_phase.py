"""Streams sampled at fixed vehicle times: multiples of the interval on the firmware clock, so a
request's arrival tick (wall-clock timing) does not move the samples of a lockstep run."""
import pytest

from firmware_py.gcs.streams.rates import default_intervals
from firmware_py.gcs.streams.service import next_multiple
from quadsitl_common.mavlink_udp import mavlink as M
from tests.firmware_py.gcs.fakes import TICK_US, Bench, of_type


def sent_at(b, name, ticks, dt_us=TICK_US):
    """The firmware times [us] at which ``name`` went out on link 0 over ``ticks`` ticks."""
    times = []
    for _ in range(ticks):
        if of_type(b.tick(dt_us), name):
            times.append(b.clock.t_us)
    return times


def test_next_multiple_is_strictly_after_unless_inclusive():
    assert next_multiple(0, 50_000) == 50_000 and next_multiple(0, 50_000, inclusive=True) == 0
    assert next_multiple(49_999, 50_000) == 50_000 and next_multiple(50_000, 50_000) == 100_000
    assert next_multiple(50_000, 50_000, inclusive=True) == 50_000


@pytest.mark.parametrize("late_ticks", [1, 3, 7])
def test_a_set_message_interval_arriving_at_another_tick_gives_the_same_sample_times(late_ticks):
    early, late = Bench(), Bench()
    for b in (early, late):
        b.gcs.links[0].intervals_us = {}
    early.tick(1_000_300)                              # an odd boot time: not on any grid
    late.tick(1_000_300)
    sent_at(late, "ATTITUDE", late_ticks)
    early.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, 20_000)
    late.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, 20_000)
    a = sent_at(early, "ATTITUDE", 400 - late_ticks)
    b = sent_at(late, "ATTITUDE", 400 - 2 * late_ticks)
    assert late.clock.t_us == early.clock.t_us
    start = max(a[0], b[0])
    assert [t for t in a if t >= start] == [t for t in b if t >= start]
    assert len(b) == pytest.approx(50 * (400 - 2 * late_ticks) / 400, abs=1)
    # on the 20 ms grid of the firmware clock: the first tick at or after each multiple (2.5 ms ticks, odd boot)
    assert all(t % 20_000 < TICK_US for t in a)


def test_default_streams_are_on_their_grid_after_the_first_sample():
    b = Bench(streams=True)
    b.tick(1_000_300)
    times = sent_at(b, "ATTITUDE", 400)
    assert len(times) == pytest.approx(20, abs=1)
    assert all(t % default_intervals()["ATTITUDE"] < TICK_US for t in times[1:])


def test_restoring_the_default_rate_is_on_its_grid_too():
    b = Bench()
    b.gcs.links[0].intervals_us = dict(default_intervals())
    b.tick(1_000_300)
    b.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, -1)
    sent_at(b, "ATTITUDE", 5)
    b.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, 0)
    times = sent_at(b, "ATTITUDE", 400)
    assert len(times) == pytest.approx(20, abs=1) and all(t % 50_000 < TICK_US for t in times)


def test_no_burst_after_a_pause_and_back_on_the_grid():
    b = Bench()
    b.gcs.links[0].intervals_us = {"ATTITUDE": 20_000}
    sent_at(b, "ATTITUDE", 40)
    assert len(of_type(b.tick(1_000_000), "ATTITUDE")) == 1         # a 1 s pause: one sample, not 50
    times = sent_at(b, "ATTITUDE", 80)
    assert len(times) == pytest.approx(10, abs=1) and all(t % 20_000 < TICK_US for t in times)
