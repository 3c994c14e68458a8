"""FOLLOW_TARGET reaches the follow room as PX4 reads it (lat/lon degE7, alt AMSL, vel NED), bad
fixes never do (each refusal counted and said once), and AUTO.FOLLOW_TARGET is PX4's main 4 sub 8
both ways (DO_SET_MODE in, HEARTBEAT out)."""
import math

import pytest

from firmware_py.gcs import px4_modes
from firmware_py.navigation.modes import NavState
from quadsitl_common.mavlink_udp import mavlink as M
from tests.firmware_py.gcs.fakes import Bench, of_type

NAN = math.nan


class FollowRecorder:
    def __init__(self, answer=None):
        self.fixes, self.answer = [], answer

    def input(self, fix, now_us, est, params):
        self.fixes.append((fix, now_us, est))
        return self.answer


@pytest.fixture
def b():
    bench = Bench()
    bench.commander.follow, bench.commander.est, bench.commander.params = FollowRecorder(), "the estimate", "params"
    return bench


def follow(b, lat=-157939000, lon=-478828000, alt=1180.0, vel=(1.0, -0.5, 0.0), caps=3):
    b.send(b.client.follow_target_encode(123, caps, lat, lon, alt, list(vel), [0.0] * 3, [1.0, 0, 0, 0],
                                         [0.0] * 3, [0.0] * 3, 0))
    return b.tick()


def texts(b, out):
    return [t.text for t in of_type(out, "STATUSTEXT")] + [t.text for t in of_type(b.tick(), "STATUSTEXT")]


def test_a_fix_is_read_as_px4_reads_it(b):
    follow(b)
    (fix, now, est), = b.commander.follow.fixes
    assert (fix.lat_deg, fix.lon_deg, fix.alt_amsl_m) == pytest.approx((-15.7939, -47.8828, 1180.0))
    assert fix.vel_ned_m_s == (1.0, -0.5, 0.0)
    assert now == b.clock.t_us and est == "the estimate"
    assert b.gcs.bad == {}


def test_nan_altitude_is_unknown_and_nan_velocity_is_not_sent(b):
    follow(b, alt=NAN, vel=(NAN, NAN, NAN), caps=1)
    (fix, _, _), = b.commander.follow.fixes
    assert math.isnan(fix.alt_amsl_m) and fix.vel_ned_m_s is None


@pytest.mark.parametrize("fields, why", [
    (dict(lat=910000000), "lat/lon out of range"), (dict(lon=-1810000000), "lat/lon out of range"),
    (dict(lat=0, lon=0), "without a position (0, 0)"), (dict(alt=math.inf), "alt not finite"),
    (dict(vel=(math.inf, 0.0, 0.0)), "vel not finite"), (dict(vel=(40.0, 40.0, 0.0)), "speed > 50 m/s")])
def test_a_bad_fix_is_ignored_with_the_reason_said_once(b, fields, why):
    out = follow(b, **fields)
    assert b.commander.follow.fixes == []
    assert any(why in t for t in texts(b, out))
    follow(b, **fields)
    assert sum(b.gcs.bad.values()) == 2 and b.commander.follow.fixes == []


def test_the_follow_rooms_refusal_is_counted_with_its_reason(b):
    b.commander.follow.answer = "target 5.0 km away (> 1 km)"
    out = follow(b)
    assert any("FOLLOW_TARGET: target 5.0 km away" in t for t in texts(b, out))
    assert list(b.gcs.bad) == ["FOLLOW_TARGET: target 5.0 km away (> 1 km)"]


def test_auto_follow_target_is_main_4_sub_8_both_ways(b):
    assert px4_modes.custom_mode("AUTO", "FOLLOW_TARGET") == (4 << 16) | (8 << 24)
    assert px4_modes.nav_state(4, 8) is NavState.FOLLOW
    assert px4_modes.of_nav(NavState.FOLLOW) == ("AUTO", "FOLLOW_TARGET")
    b.command(M.MAV_CMD_DO_SET_MODE, 1, 4, 8)
    assert b.commander.calls == [("set_mode", NavState.FOLLOW)]
