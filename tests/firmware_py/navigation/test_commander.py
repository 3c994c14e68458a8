"""The Commander on a perfect-tracking vehicle: arming, modes, commands, the tick and the navigator step."""
import math

import pytest

from firmware_py.navigation.modes import NavState, Outcome
from tests.firmware_py.navigation.helpers import ORIGIN, ll, make, inspection


def test_modes_reposition_and_speed_commands():
    cmd, sim = make(inspection(2, alt=4.0), tau_s=0.2)
    m = sim.log
    assert cmd.set_mode(NavState.LOITER).outcome is Outcome.ACCEPTED      # on the ground: taken, no change
    assert cmd.rtl().outcome is Outcome.DENIED
    cmd.arm()
    assert cmd.landed_state() == 1 and cmd.home_geodetic == pytest.approx(ORIGIN)
    assert cmd.set_mode(NavState.TAKEOFF).outcome is Outcome.ACCEPTED
    assert cmd.landed_state() == 3
    assert sim.run(30, until=lambda: cmd.nav is NavState.LOITER)
    lat, lon = ll(10.0, -10.0)
    assert cmd.reposition(lat, lon, ORIGIN[2] + 6.0, math.radians(45.0)).outcome is Outcome.ACCEPTED
    sim.run(20)
    assert math.dist(sim.pos, (10.0, -10.0, -6.0)) < 0.05 and abs(math.degrees(sim.yaw) - 45.0) < 0.5
    cmd.reposition(math.nan, math.nan, ORIGIN[2] + 3.0, math.nan)          # altitude only
    sim.run(20)
    assert math.dist(sim.pos, (10.0, -10.0, -3.0)) < 0.05
    cmd.change_speed(1.0)
    assert cmd.set_mode(NavState.MISSION).outcome is Outcome.ACCEPTED and cmd.nav is NavState.MISSION
    sim.run(5)
    assert max(math.hypot(*r.vel_ned_m_s[:2]) for _, r in sim.refs[-400:]) <= 1.0 + 1e-6
    assert cmd.set_mode(NavState.POSCTL).outcome is Outcome.ACCEPTED and cmd.nav is NavState.POSCTL
    assert m.mission_state == 4
    assert cmd.set_mission_current(2).outcome is Outcome.ACCEPTED and m.current == 2
    assert cmd.set_mission_current(9).outcome is Outcome.DENIED
    cmd.change_speed(math.nan)
    assert cmd.mission_start().outcome is Outcome.ACCEPTED
    assert sim.run(100, until=lambda: m.mission_state == 5) and m.reached[-1] == 2
    assert cmd.set_mode(NavState.LAND).outcome is Outcome.ACCEPTED and cmd.landed_state() == 4
    assert sim.run(100, until=lambda: not cmd.armed)

def test_commander_works_without_a_mission_service():
    cmd, sim = make()
    cmd.arm()
    assert cmd.mission_start().outcome is Outcome.DENIED
    cmd.takeoff(2.0)
    assert sim.run(30, until=lambda: cmd.nav is NavState.LOITER)
    cmd.land()
    assert sim.run(30, until=lambda: not cmd.armed)

def test_a_mode_chosen_on_the_ground_is_kept_and_shown_until_take_off():
    cmd, sim = make()
    assert cmd.mode is NavState.LOITER                      # PX4 shows AUTO.LOITER when landed
    assert cmd.set_mode(NavState.POSCTL).outcome is Outcome.ACCEPTED
    sim.run(1.0)
    assert cmd.nav is NavState.IDLE and cmd.mode is NavState.POSCTL
    assert cmd.arm().outcome is Outcome.ACCEPTED and cmd.mode is NavState.POSCTL
    assert cmd.takeoff(3.0).outcome is Outcome.ACCEPTED and cmd.mode is NavState.TAKEOFF
    assert sim.run(30, until=lambda: cmd.nav is not NavState.TAKEOFF)
    assert cmd.mode is NavState.POSCTL                      # the take-off ends in the chosen mode

def test_mission_mode_on_the_ground_needs_a_mission_and_starts_it_at_arming():
    cmd, sim = make(())
    assert cmd.set_mode(NavState.MISSION).outcome is Outcome.DENIED
    assert "Mission mode denied: no mission" in sim.texts
    cmd, sim = make(inspection(2))
    m = sim.log
    assert cmd.set_mode(NavState.MISSION).outcome is Outcome.ACCEPTED
    assert cmd.mode is NavState.MISSION and not cmd.armed
    assert cmd.arm().outcome is Outcome.ACCEPTED
    assert cmd.nav is NavState.MISSION and m.mission_state == 3
    assert sim.run(200, until=lambda: m.mission_state == 5) and m.reached == [0, 1, 2]

def test_ready_for_takeoff_is_said_once_when_the_prearm_checks_first_pass():
    cmd, sim = make()
    sim.run(1.0)
    assert sim.texts.count("Ready for takeoff!") == 1

def test_attitude_hold_programs_the_attitude_and_keeps_the_altitude():
    cmd, sim = make()
    cmd.attitude_capable = lambda: True
    assert cmd.attitude_hold(0.0, -0.1, 0.0).outcome is Outcome.DENIED        # on the ground
    cmd.arm()
    cmd.takeoff(4.0)
    assert sim.run(30, until=lambda: cmd.nav is NavState.LOITER)
    r = cmd.attitude_hold(0.0, -0.1, 0.0)
    assert r.outcome is Outcome.ACCEPTED and cmd.nav is NavState.ALTCTL
    sim.run(1.0)
    ref = sim.refs[-1][1]
    assert ref.attitude_rad == pytest.approx((0.0, -0.1, 0.0))
    assert ref.pos_ned_m[2] == pytest.approx(sim.pos[2], abs=0.5)       # height of the switch
    assert cmd.attitude_hold(0.6, 0.0, 0.0).outcome is Outcome.DENIED      # above 30 deg
    assert cmd.hold().outcome is Outcome.ACCEPTED and cmd.nav is NavState.LOITER
    sim.run(0.5)
    assert sim.refs[-1][1].attitude_rad is None

def test_attitude_hold_needs_attitude_entries_in_the_gain_table():
    cmd, sim = make()
    cmd.arm()
    cmd.takeoff(4.0)
    assert sim.run(30, until=lambda: cmd.nav is NavState.LOITER)
    r = cmd.attitude_hold(0.1, 0.0, 0.0)
    assert r.outcome is Outcome.DENIED and "cannot hold an attitude" in r.reason

def test_leaving_attitude_hold_brakes_where_the_vehicle_is_not_where_it_started():
    cmd, sim = make()
    cmd.attitude_capable = lambda: True
    cmd.arm()
    cmd.takeoff(4.0)
    assert sim.run(30, until=lambda: cmd.nav is NavState.LOITER)
    start = sim.pos
    cmd.attitude_hold(0.0, -0.1, 0.0)
    sim.pos = (start[0] + 50.0, start[1], start[2])        # it drifted 50 m while tilted
    sim.run(0.1)
    assert cmd.hold().outcome is Outcome.ACCEPTED
    n, e, _ = cmd.ref.target_ned
    assert math.hypot(n - sim.pos[0], e - sim.pos[1]) < 2.0

def test_update_steps_the_reference_every_tick_and_navigate_makes_the_decisions():
    """The per-tick update only moves the reference toward the target; that the take-off is
    done (and every other decision) is navigate's, at the navigator rate."""
    cmd, sim = make()
    cmd.arm()
    cmd.takeoff(2.0)
    refs = []
    for k in range(1, 400 * 15):              # 15 s of ticks without a navigate
        sim.t_us += 2500
        refs.append(cmd.update(sim.estimate()))
    assert refs[-1].pos_ned_m[2] == pytest.approx(-2.0, abs=1e-3) and cmd.nav is NavState.TAKEOFF
    assert all(b.pos_ned_m[2] <= a.pos_ned_m[2] for a, b in zip(refs, refs[1:]))   # climbing every tick
    cmd.navigate(sim.estimate())
    assert cmd.nav is NavState.LOITER and "Takeoff complete, holding" in sim.texts

def test_a_command_between_navigator_steps_is_followed_from_the_next_tick():
    cmd, sim = make()
    cmd.arm()
    cmd.takeoff(3.0)
    assert sim.run(30, until=lambda: cmd.nav is NavState.LOITER)
    while sim.ticks % 8 != 1:                 # just after a navigate: seven ticks until the next
        sim.step()
    assert cmd.land().outcome is Outcome.ACCEPTED
    assert cmd.ref.target_ned[2] == pytest.approx(0.5)          # over the spot: down, at once
    sim.step()
    assert cmd.ref.tracker.pre_vel[2] > 0.0                      # the reference heads down on the next tick
