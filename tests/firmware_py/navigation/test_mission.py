"""The mission executor (navigation/mission.py, mission_commands.py) flying items on a perfect-tracking vehicle."""
import math

import pytest

from firmware_py.navigation.modes import NavState, Outcome
from quadsitl_common.rotations import wrap_pi as wrap
from tests.firmware_py.navigation.helpers import (ORIGIN, item, ll, make, inspection, fly_mission, WP,
    LOITER_UNLIM, LOITER_TIME, RTL, LAND, TAKEOFF, JUMP, SPEED, LAND_START, DELAY, LOITER_TO_ALT, SERVO,
    ROI_LOCATION, ROI_NONE)


def test_a_waypoint_mission_reaches_every_item_in_order_then_loiters_complete():
    m, cmd, sim = fly_mission(inspection())
    assert m.mission_state == 3 and m.mission_mode == 1
    assert sim.run(200, until=lambda: m.mission_state == 5)
    assert m.reached == [0, 1, 2, 3, 4, 5]
    assert cmd.nav is NavState.LOITER and m.mission_mode == 2
    assert "Mission finished, loitering" in sim.texts
    n, e, d = sim.pos
    assert math.hypot(n - 100.0, e - 10.0) < 2.0 and abs(-d - 10.0) < 0.8
    assert cmd.landed_state() == 2

def test_a_waypoint_hold_time_is_waited_before_the_item_counts_as_reached():
    items = [item(0, TAKEOFF, z=3.0), item(1, WP, *ll(10.0, 0.0), z=3.0, p1=4.0), item(2, WP, *ll(0.0, 0.0), z=3.0)]
    m, cmd, sim = fly_mission(items)
    assert sim.run(100, until=lambda: math.hypot(sim.pos[0] - 10.0, sim.pos[1]) < 2.0)
    t_in = sim.t_us
    assert sim.run(100, until=lambda: 1 in m.reached)
    assert sim.t_us - t_in >= 4_000_000

def test_do_jump_repeats_its_target_the_given_number_of_times():
    items = [item(0, TAKEOFF, z=3.0), item(1, WP, *ll(5.0, 0.0), z=3.0), item(2, WP, *ll(0.0, 0.0), z=3.0),
             item(3, JUMP, frame=2, p1=1.0, p2=2.0), item(4, WP, *ll(0.0, 5.0), z=3.0)]
    m, cmd, sim = fly_mission(items)
    assert sim.run(300, until=lambda: m.mission_state == 5)
    assert m.reached == [0, 1, 2, 1, 2, 1, 2, 3, 4]

def test_do_change_speed_limits_the_cruise_speed():
    items = [item(0, TAKEOFF, z=3.0), item(1, SPEED, frame=2, p1=1.0, p2=1.5, p3=-1.0),
             item(2, WP, *ll(30.0, 0.0), z=3.0)]
    m, cmd, sim = fly_mission(items)
    assert sim.run(200, until=lambda: m.mission_state == 5)
    assert m.reached == [0, 1, 2]
    horizontal = [math.hypot(*r.vel_ned_m_s[:2]) for _, r in sim.refs]
    assert 1.45 < max(horizontal) <= 1.5 + 1e-6

def test_local_ned_and_amsl_frames_put_the_waypoints_where_they_say():
    items = [item(0, TAKEOFF, z=3.0), item(1, WP, 8.0, -6.0, -4.0, frame=1, p1=1.0),
             item(2, WP, *ll(-5.0, 5.0), z=ORIGIN[2] + 6.0, frame=5, p1=1.0)]
    m, cmd, sim = fly_mission(items, tau_s=0.0)
    assert sim.run(100, until=lambda: m.reached == [0, 1])
    assert math.dist(sim.pos, (8.0, -6.0, -4.0)) < 0.6
    assert sim.run(100, until=lambda: m.reached == [0, 1, 2])
    assert math.dist(sim.pos, (-5.0, 5.0, -6.0)) < 0.6

def test_a_land_item_lands_at_its_position_and_disarms():
    items = [item(0, TAKEOFF, z=4.0), item(1, LAND, *ll(6.0, 3.0), z=0.0)]
    m, cmd, sim = fly_mission(items)
    seen = set()
    assert sim.run(200, until=lambda: seen.add(cmd.landed_state()) or not cmd.armed)
    assert m.reached == [0, 1] and m.mission_state == 5
    assert math.hypot(sim.pos[0] - 6.0, sim.pos[1] - 3.0) < 0.1
    assert {3, 2, 4} <= seen and cmd.landed_state() == 1

def test_loiter_unlimited_stays_on_its_item_and_loiter_time_waits():
    items = [item(0, TAKEOFF, z=3.0), item(1, LOITER_TIME, *ll(5.0, 0.0), z=3.0, p1=3.0),
             item(2, LOITER_UNLIM, *ll(0.0, 5.0), z=3.0)]
    m, cmd, sim = fly_mission(items)
    sim.run(120)
    assert m.reached == [0, 1] and m.current == 2 and m.mission_state == 3
    assert cmd.nav is NavState.MISSION and math.hypot(sim.pos[0], sim.pos[1] - 5.0) < 0.1

def test_mission_start_on_the_ground_without_a_takeoff_item_climbs_first():
    items = [item(0, WP, *ll(10.0, 0.0), z=4.0)]
    m, cmd, sim = fly_mission(items, MIS_TAKEOFF_ALT=2.5)
    assert cmd.landed_state() == 3
    assert sim.run(10, until=lambda: cmd.landed_state() == 2)
    assert abs(sim.pos[0]) < 0.01                   # straight up first
    assert sim.run(100, until=lambda: m.reached == [0])

def test_rtl_item_returns_and_reports_the_item_reached_at_touchdown():
    m, cmd, sim = fly_mission(inspection(2, alt=4.0) + [item(3, RTL, frame=2)], RTL_RETURN_ALT=6.0)
    assert sim.run(300, until=lambda: not cmd.armed)
    assert m.reached == [0, 1, 2, 3] and m.mission_state == 5

def test_a_new_mission_while_flying_one_restarts_at_its_current_item():
    m, cmd, sim = fly_mission(inspection(3, alt=4.0))
    sim.run(10)
    m.replace([item(0, WP, *ll(0.0, -10.0), z=4.0)])
    assert sim.run(100, until=lambda: m.mission_state == 5)
    assert math.hypot(sim.pos[0], sim.pos[1] + 10.0) < 2.0

def test_flies_the_mission_the_real_mission_service_hands_over_and_keeps_its_state():
    from firmware_py.gcs.missions import MissionService
    from firmware_py.storage.mission_store import LoadReport

    class MemoryStore:
        board, capacity = "pixhawk", 100

        def __init__(self, items):
            self.items = tuple(items)

        def load(self):
            return LoadReport(self.items, "ok")

        def save(self, items):
            self.items = tuple(items)

    cmd, sim = make(tau_s=0.3)
    service = MissionService(MemoryStore(inspection(2, alt=3.0)), cmd, system_id=1)
    assert len(cmd.mission.items) == 3                  # the stored mission, handed over at boot
    cmd.arm()
    assert cmd.mission_start().outcome is Outcome.ACCEPTED
    assert cmd.mission.state == 3 and cmd.mission.mode == 1
    assert sim.run(100, until=lambda: cmd.mission.state == 5)
    assert service.current == 2 and cmd.mission.mode == 2
    assert not hasattr(service, "on_current_set") and not hasattr(service, "mission_state")   # one way

def test_do_land_start_jumps_to_the_marker_and_lands_there():
    items = inspection(3) + [item(4, LAND_START), item(5, LAND, *ll(0.0, 20.0), z=0.0)]
    m, cmd, sim = fly_mission(items)
    assert sim.run(120, until=lambda: 2 in m.reached)
    assert cmd.land_start().outcome is Outcome.ACCEPTED
    assert m.current in (4, 5) and cmd.nav is NavState.MISSION
    assert sim.run(200, until=lambda: not cmd.armed)
    assert 3 not in m.reached and math.hypot(sim.pos[0], sim.pos[1] - 20.0) < 0.5

def test_do_land_start_without_a_marker_is_denied():
    m, cmd, sim = fly_mission(inspection(2))
    sim.run(5)
    r = cmd.land_start()
    assert r.outcome is Outcome.DENIED and "no DO_LAND_START" in r.reason

def test_a_waypoint_without_yaw_is_faced_like_px4_does():
    items = [item(0, TAKEOFF, z=5.0), item(1, WP, *ll(0.0, 30.0), z=5.0), item(2, WP, *ll(30.0, 30.0), z=5.0)]
    m, cmd, sim = fly_mission(items)
    assert sim.run(200, until=lambda: 0 in m.reached)
    sim.run(3.0)
    assert math.degrees(cmd.ref.yaw_sp) == pytest.approx(90.0, abs=0.5)        # flying east, facing east
    assert sim.run(200, until=lambda: 1 in m.reached)
    sim.run(5.0)                                     # a 90 deg turn at MC_YAWRATE_MAX
    assert math.degrees(cmd.ref.yaw_sp) == pytest.approx(0.0, abs=0.5)         # then north
    assert math.degrees(sim.yaw) == pytest.approx(0.0, abs=1.0)

def test_nav_delay_holds_where_it_is_for_its_seconds():
    items = [item(0, TAKEOFF, z=4.0), item(1, DELAY, frame=2, p1=6.0), item(2, WP, *ll(10.0, 0.0), z=4.0)]
    m, cmd, sim = fly_mission(items)
    assert sim.run(60, until=lambda: m.reached == [0])
    t0, start = sim.t_us, list(sim.pos)
    assert sim.run(60, until=lambda: 1 in m.reached)
    assert (sim.t_us - t0) * 1e-6 == pytest.approx(6.0, abs=0.05)
    assert math.dist(sim.pos[:2], start[:2]) < 0.05               # stayed (it may finish the climb)
    assert sim.run(60, until=lambda: 2 in m.reached)

def test_loiter_to_alt_is_reached_at_its_altitude_and_servo_items_are_skipped_saying_so():
    items = [item(0, TAKEOFF, z=3.0), item(1, SERVO, frame=2, p1=5.0, p2=1500.0),
             item(2, LOITER_TO_ALT, *ll(8.0, 0.0), z=7.0)]
    m, cmd, sim = fly_mission(items)
    assert sim.run(120, until=lambda: 2 in m.reached)
    assert m.reached == [0, 1, 2] and -sim.pos[2] == pytest.approx(7.0, abs=0.8)
    assert any("servo 5 is no output here" in t for t in sim.texts)

def test_a_region_of_interest_is_faced_while_flying_until_roi_none():
    roi = ll(0.0, 30.0)                                            # 30 m east of home
    items = [item(0, TAKEOFF, z=5.0), item(1, ROI_LOCATION, *roi, z=0.0, frame=6),
             item(2, WP, *ll(20.0, 0.0), z=5.0), item(3, ROI_NONE, frame=2),
             item(4, WP, *ll(40.0, 0.0), z=5.0)]
    m, cmd, sim = fly_mission(items)
    assert sim.run(120, until=lambda: 2 in m.reached)
    bearing = math.atan2(30.0 - sim.pos[1], 0.0 - sim.pos[0])     # from (20, 0) to (0, 30)
    assert abs(wrap(sim.yaw - bearing)) < math.radians(5)
    assert sim.run(120, until=lambda: 4 in m.reached)
    assert abs(wrap(sim.yaw - 0.0)) < math.radians(5)             # the last leg faces its waypoint again

def test_set_mission_current_with_reset_restarts_the_jump_counters():
    items = inspection(2) + [item(3, JUMP, p1=1.0, p2=1.0)]
    m, cmd, sim = fly_mission(items)
    assert sim.run(300, until=lambda: m.reached.count(3) == 1)      # item 1 flown twice (one jump), done
    assert m.reached.count(1) == 2
    for reset, times in ((False, 1), (True, 2)):                   # from item 1 again
        m.reached.clear()
        assert cmd.set_mission_current(1, reset=reset).outcome is Outcome.ACCEPTED
        assert cmd.mission_start().outcome is Outcome.ACCEPTED
        assert sim.run(300, until=lambda: 3 in m.reached)
        assert m.reached.count(1) == times                         # the jump runs again only after a reset


def test_the_mission_is_navigations_and_the_service_only_reads_its_progress():
    cmd, sim = make(inspection(1, alt=3.0))
    m = cmd.mission
    assert (m.current, m.state, m.mode, m.reached_serial) == (0, 2, 2, 0)
    assert cmd.set_mission_current(1).outcome is Outcome.ACCEPTED and m.current == 1
    assert cmd.set_mission_current(5).outcome is Outcome.DENIED and m.current == 1
