"""DO_ORBIT as PX4's FlightTaskOrbit, CONDITION_YAW, DO_CHANGE_ALTITUDE, DO_SET_HOME and the
take-off altitude rule, on the perfect-tracking vehicle (the reference is what is checked)."""
import math

import pytest

from firmware_py.navigation.modes import NavState, Outcome
from quadsitl_common.geodesy import ned_to_geodetic
from quadsitl_common.rotations import wrap_pi
from tests.firmware_py.navigation.helpers import ORIGIN, airborne, item, ll, make, fly_mission, TAKEOFF

NAN = math.nan
ALT0 = ORIGIN[2]


def orbiting(radius=5.0, velocity=1.0, yaw=0.0, centre_ne=(10.0, 0.0), alt=5.0, **params):
    cmd, sim = airborne(5.0, **params)
    lat, lon = ll(*centre_ne) if centre_ne is not None else (NAN, NAN)
    r = cmd.orbit(radius, velocity, yaw, lat, lon, ALT0 + alt if alt is not None else NAN)
    assert r.outcome is Outcome.ACCEPTED, r.reason
    return cmd, sim


def distances(sim, centre_ne, last_s):
    n = round(last_s / 0.0025)
    return [math.hypot(r.pos_ned_m[0] - centre_ne[0], r.pos_ned_m[1] - centre_ne[1]) for _, r in sim.refs[-n:]]


def test_orbit_flies_to_the_circle_then_around_it_at_the_radius_and_speed():
    cmd, sim = orbiting()
    assert cmd.nav is NavState.ORBIT
    sim.run(20.0)                                   # 5 m out to the circle, then around
    o = cmd._circle
    assert o.phase == "orbit"
    sim.run(2 * math.pi * 5.0 / 1.0)                # one lap at 1 m/s
    assert distances(sim, (10.0, 0.0), 30.0) == pytest.approx([5.0] * 12000, abs=1e-6)
    speeds = [math.hypot(*r.vel_ned_m_s[:2]) for _, r in sim.refs[-400:]]
    assert speeds == pytest.approx([1.0] * 400, abs=1e-6)
    assert all(r.pos_ned_m[2] == pytest.approx(-5.0) for _, r in sim.refs[-400:])
    assert o.laps(sim.t_us) > 1.0


def test_the_approach_has_no_step_in_position_velocity_or_acceleration():
    cmd, sim = orbiting()
    sim.run(60.0)
    refs = [r for _, r in sim.refs]
    for a, b in zip(refs, refs[1:]):
        assert math.dist(a.pos_ned_m, b.pos_ned_m) < 0.02            # < 8 m/s over a tick
        assert math.dist(a.vel_ned_m_s, b.vel_ned_m_s) < 0.02         # < 8 m/s^2 over a tick
        assert math.dist(a.accel_ned_m_s2, b.accel_ned_m_s2) < 0.05   # no acceleration step
    assert max(math.hypot(*r.accel_ned_m_s2[:2]) for r in refs) <= 2.0 + 1e-6   # MPC_ACC_HOR


def test_positive_radius_is_clockwise_negative_counter_clockwise():
    for radius, sign in ((5.0, 1.0), (-5.0, -1.0)):
        cmd, sim = orbiting(radius=radius)
        sim.run(40.0)
        r = sim.refs[-1][1]
        dn, de = r.pos_ned_m[0] - 10.0, r.pos_ned_m[1]
        cross = dn * r.vel_ned_m_s[1] - de * r.vel_ned_m_s[0]     # > 0: north -> east, clockwise from above
        assert math.copysign(1.0, cross) == sign


def test_yaw_front_to_centre_and_tangent():
    cmd, sim = orbiting(yaw=0.0)
    sim.run(40.0)
    r = sim.refs[-1][1]
    assert r.yaw_rad == pytest.approx(math.atan2(0.0 - r.pos_ned_m[1], 10.0 - r.pos_ned_m[0]), abs=1e-6)
    cmd, sim = orbiting(yaw=3.0)
    sim.run(40.0)
    r = sim.refs[-1][1]
    assert r.yaw_rad == pytest.approx(math.atan2(r.vel_ned_m_s[1], r.vel_ned_m_s[0]), abs=1e-3)


def test_hold_initial_heading():
    cmd, sim = airborne(5.0)
    yaw0 = cmd.ref.yaw.yaw
    assert cmd.orbit(5.0, 1.0, 1.0, *ll(10.0, 0.0), ALT0 + 5.0).outcome is Outcome.ACCEPTED
    sim.run(40.0)
    assert {round(r.yaw_rad, 6) for _, r in sim.refs[-4000:]} == {round(yaw0, 6)}


def test_nan_centre_is_here_nan_altitude_the_present_one_nan_radius_px4s_1_m():
    cmd, sim = airborne(4.0)
    here = cmd.ref.stop_point()
    assert cmd.orbit(NAN, NAN, NAN, NAN, NAN, NAN).outcome is Outcome.ACCEPTED
    sim.run(30.0)
    o = cmd._circle
    assert o.centre_ne == pytest.approx(here[:2]) and o.down_m == pytest.approx(here[2])
    assert (o.radius_m, o.speed_m_s, o.clockwise) == (1.0, 1.0, True)
    # a second DO_ORBIT with NaN keeps the running orbit's values
    assert cmd.orbit(3.0, NAN, NAN, NAN, NAN, NAN).outcome is Outcome.ACCEPTED
    assert (cmd._circle.radius_m, cmd._circle.speed_m_s) == (3.0, 1.0)


def test_velocity_limited_by_the_centripetal_acceleration_and_said():
    cmd, sim = airborne(5.0)
    r = cmd.orbit(2.0, 8.0, 1.0, *ll(10.0, 0.0), ALT0 + 5.0)
    assert r.outcome is Outcome.ACCEPTED
    assert cmd._circle.speed_m_s == pytest.approx(math.sqrt(2.0 * 2.0))       # v^2 / r = MPC_ACC_HOR
    assert any("Orbit velocity limited to 2.00 m/s" in t for t in sim.texts)


@pytest.mark.parametrize("args, words", [
    ((0.5, 1.0, 0.0), "radius 0.5 m outside 1..100 m"),
    ((500.0, 1.0, 0.0), "radius 500 m outside"),
    ((5.0, math.inf, 0.0), "velocity inf"),
    ((5.0, 1.0, 7.0), "yaw behaviour 7 not 0..4"),
    ((5.0, 1.0, 0.5), "yaw behaviour 0.5"),
])
def test_bad_orbit_parameters_are_refused_and_nothing_changes(args, words):
    cmd, sim = airborne(5.0)
    target = cmd.ref.target_ned
    r = cmd.orbit(*args, *ll(10.0, 0.0), ALT0 + 5.0)
    assert r.outcome is Outcome.DENIED and words in r.reason
    assert cmd.nav is NavState.LOITER and cmd.ref.target_ned == target


def test_orbit_below_home_far_away_or_on_the_ground_is_refused():
    cmd, sim = airborne(5.0)
    assert "below home" in cmd.orbit(5.0, 1.0, 0.0, *ll(10.0, 0.0), 5.0).reason        # AMSL meant relative
    assert "km away" in cmd.orbit(5.0, 1.0, 0.0, *ll(50_000.0, 0.0), ALT0 + 5.0).reason
    assert "both latitude and longitude" in cmd.orbit(5.0, 1.0, 0.0, ll(1, 1)[0], NAN, NAN).reason
    cmd, sim = make()
    assert cmd.orbit(5.0, 1.0, 0.0, NAN, NAN, NAN).reason == "Orbit denied: take off first"


def test_leaving_the_orbit_holds_without_a_jump():
    cmd, sim = orbiting()
    sim.run(30.0)
    last = sim.refs[-1][1]
    assert cmd.hold().outcome is Outcome.ACCEPTED
    nxt = sim.step()
    assert math.dist(last.pos_ned_m, nxt.pos_ned_m) < 0.01
    assert math.dist(last.vel_ned_m_s, nxt.vel_ned_m_s) < 0.05
    sim.run(10.0)
    assert math.hypot(*sim.refs[-1][1].vel_ned_m_s) < 0.01 and cmd.nav is NavState.LOITER


def test_the_seeds_circle_verb_keeps_its_step():
    cmd, sim = airborne(5.0)
    centre = cmd.ref.tracker.pos
    assert cmd.circle().outcome is Outcome.ACCEPTED
    assert sim.step().pos_ned_m == pytest.approx((centre[0] + 3.0, centre[1], centre[2] - 1.0))


# ---------------------------------------------------------------------- take-off, altitude, yaw, home
def test_takeoff_altitude_below_home_uses_mis_takeoff_alt_and_says_so():
    cmd, sim = make()
    cmd.arm()
    r = cmd.takeoff(5.0 - ALT0)                     # MAVProxy's "takeoff 5": param7 5 m AMSL
    assert r.outcome is Outcome.ACCEPTED and r.reason == "Takeoff to 2.5 m"
    assert "Using minimum takeoff altitude: 2.50 m (asked -1167.0 m above home)" in sim.texts
    assert sim.run(30, until=lambda: cmd.nav is NavState.LOITER)
    assert sim.pos[2] == pytest.approx(-2.5, abs=0.02)


def test_takeoff_above_1000_m_is_refused():
    cmd, sim = make()
    cmd.arm()
    r = cmd.takeoff(5000.0)
    assert r.outcome is Outcome.DENIED and "beyond 1000 m" in r.reason


def test_change_altitude_keeps_the_position_and_refuses_below_home():
    cmd, sim = airborne(5.0)
    n, e, _ = cmd.ref.target_ned
    assert cmd.change_altitude(ALT0 + 8.0).outcome is Outcome.ACCEPTED
    sim.run(15.0)
    assert sim.pos == pytest.approx([n, e, -8.0], abs=0.02)
    r = cmd.change_altitude(8.0)                    # AMSL 8 m: 1164 m below home
    assert r.outcome is Outcome.DENIED and "below home" in r.reason
    assert cmd.change_altitude(NAN).outcome is Outcome.DENIED


@pytest.mark.parametrize("angle, direction, relative, expect_deg", [
    (90.0, 0.0, 0.0, 90.0), (270.0, 1.0, 0.0, -90.0), (30.0, 1.0, 1.0, 30.0), (30.0, -1.0, 1.0, -30.0)])
def test_condition_yaw_absolute_and_relative(angle, direction, relative, expect_deg):
    cmd, sim = airborne(5.0)
    target = cmd.ref.target_ned
    yaw0 = cmd.ref.yaw_sp
    assert cmd.condition_yaw(angle, 0.0, direction, relative).outcome is Outcome.ACCEPTED
    sim.run(10.0)
    expect = wrap_pi(math.radians(expect_deg) + (yaw0 if relative else 0.0))
    assert sim.yaw == pytest.approx(expect, abs=1e-3)
    assert cmd.ref.target_ned == target


@pytest.mark.parametrize("args", [(400.0, 0, 0, 0), (NAN, 0, 0, 0), (90.0, -5.0, 0, 0), (90.0, 0, 2.0, 0),
                                  (90.0, 0, 0, 3.0), (90.0, math.inf, 0, 0)])
def test_condition_yaw_bad_input_is_refused(args):
    cmd, sim = airborne(5.0)
    r = cmd.condition_yaw(*args)
    assert r.outcome is Outcome.DENIED and r.reason.startswith("Yaw denied")


def test_condition_yaw_as_a_mission_item_turns_in_place_then_goes_on():
    items = [item(0, TAKEOFF, z=5.0), item(1, 115, frame=2, p1=90.0, p3=1.0, p4=0.0),
             item(2, 16, *ll(0.0, 0.0), z=5.0)]
    log, cmd, sim = fly_mission(items, tau_s=0.0)
    assert sim.run(60, until=lambda: 1 in log.reached)
    assert sim.yaw == pytest.approx(math.pi / 2, abs=math.radians(2.0))
    assert math.hypot(sim.pos[0], sim.pos[1]) < 0.05


def test_set_home_here_moves_rtl_there():
    cmd, sim = airborne(5.0)
    cmd.reposition(*ll(20.0, 0.0), ALT0 + 5.0, NAN)
    sim.run(20.0)
    assert cmd.set_home(True, NAN, NAN, NAN).outcome is Outcome.ACCEPTED
    assert cmd.home_ned[:2] == pytest.approx((20.0, 0.0), abs=0.05)
    lat, lon, _ = cmd.home_geodetic
    assert (lat, lon) == pytest.approx(ll(20.0, 0.0), abs=1e-6)
    cmd.reposition(*ll(0.0, 0.0), NAN, NAN)
    sim.run(20.0)
    cmd.rtl()
    sim.run(60.0, until=lambda: not cmd.armed)
    assert not cmd.armed and sim.pos[:2] == pytest.approx([20.0, 0.0], abs=0.1)


def test_set_home_to_a_point_is_kept_at_arming():
    cmd, sim = make()
    lat, lon = ll(3.0, 4.0)
    assert cmd.set_home(False, lat, lon, NAN).outcome is Outcome.ACCEPTED
    cmd.arm()
    assert cmd.home_ned[:2] == pytest.approx((3.0, 4.0), abs=1e-6)
    assert ned_to_geodetic(*cmd.home_ned, ORIGIN)[:2] == pytest.approx((lat, lon))


@pytest.mark.parametrize("lat, lon", [(NAN, 0.0), (95.0, 0.0), (0.0, 200.0), (math.inf, 1.0)])
def test_set_home_bad_position_refused(lat, lon):
    cmd, sim = make()
    r = cmd.set_home(False, lat, lon, NAN)
    assert r.outcome is Outcome.DENIED and cmd.home_ned is None
