"""The navigator (Commander) on a perfect-tracking vehicle: missions, modes, RTL and failsafes."""
import math

import pytest

from firmware_py.navigation.commander import NavState, Outcome
from quadsitl_common.rotations import wrap_pi as wrap
from tests.firmware_py.navigation.helpers import ORIGIN, item, ll, make

WP, LOITER_UNLIM, LOITER_TIME, RTL, LAND, TAKEOFF, JUMP, SPEED = 16, 17, 19, 20, 21, 22, 177, 178


def inspection(n=5, alt=5.0):
    """Take-off, then n waypoints 20 m apart zig-zagging 10 m east-west."""
    return [item(0, TAKEOFF, z=alt)] + [item(i, WP, *ll(20.0 * i, 10.0 * (i % 2)), z=alt + i)
                                        for i in range(1, n + 1)]


def speed(v):
    return math.sqrt(sum(x * x for x in v))


def fly_mission(items, seconds=300.0, tau_s=0.3, **params):
    cmd, sim = make(items, tau_s=tau_s, **params)
    m = sim.log
    assert cmd.arm().outcome is Outcome.ACCEPTED
    assert cmd.mission_start().outcome is Outcome.ACCEPTED
    return m, cmd, sim


def test_hold_is_an_alias_of_loiter():
    assert NavState.HOLD is NavState.LOITER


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


def test_the_reference_respects_speed_acceleration_and_yaw_rate_limits():
    items = inspection()
    items[2] = item(2, WP, *ll(40.0, 0.0), z=7.0, p4=90.0)
    items[4] = item(4, WP, *ll(80.0, 0.0), z=9.0, p4=-170.0)
    items[5] = item(5, WP, *ll(100.0, 10.0), z=10.0, p4=-170.0)     # NaN would face the waypoint
    m, cmd, sim = fly_mission(items)
    assert sim.run(200, until=lambda: m.mission_state == 5)
    p = cmd.params.values
    assert max(speed(r.vel_ned_m_s) for _, r in sim.refs) <= 0.9 * p["MPC_XY_VEL_MAX"] + 1e-6
    assert max(speed(r.accel_ned_m_s2) for _, r in sim.refs) <= p["MPC_ACC_HOR"] + 1e-6
    assert max(-r.vel_ned_m_s[2] for _, r in sim.refs) <= p["MPC_Z_VEL_MAX_UP"] + 1e-6
    assert max(abs(r.yaw_rate_rad_s) for _, r in sim.refs) <= math.radians(p["MC_YAWRATE_MAX"]) + 1e-6
    # the acceleration is continuous: no step bigger than the filter's jerk bound allows per tick
    acc = [r.accel_ned_m_s2 for _, r in sim.refs]
    assert max(speed([a - b for a, b in zip(x, y)]) for x, y in zip(acc, acc[1:])) < 0.05
    assert abs(math.degrees(sim.yaw) - -170.0) < 1.0


def test_the_path_between_two_waypoints_is_a_straight_line():
    items = [item(0, WP, *ll(0.0, 0.0), z=5.0, p1=2.0), item(1, WP, *ll(30.0, 40.0), z=5.0)]
    m, cmd, sim = fly_mission(items, tau_s=0.0)
    assert sim.run(200, until=lambda: m.reached == [0, 1])
    # distance of every reference point from the line (0,0) -> (30,40) once the first item is done
    legs = [r.pos_ned_m for _, r in sim.refs if math.hypot(*r.pos_ned_m[:2]) > 0.5]
    worst = max(abs(40.0 * n - 30.0 * e) / 50.0 for n, e, _ in legs)
    assert worst < 0.05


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


def test_rtl_climbs_to_the_return_altitude_flies_home_lands_and_disarms():
    m, cmd, sim = fly_mission(inspection(2, alt=4.0), RTL_RETURN_ALT=12.0)
    assert sim.run(100, until=lambda: m.mission_state == 5)
    assert cmd.rtl().outcome is Outcome.ACCEPTED and cmd.nav is NavState.RTL
    assert m.mission_mode == 2
    top = [0.0]
    assert sim.run(300, until=lambda: top.__setitem__(0, min(top[0], sim.pos[2])) or not cmd.armed)
    assert abs(-top[0] - 12.0) < 0.3
    assert math.hypot(sim.pos[0], sim.pos[1]) < 0.1 and sim.pos[2] == 0.0
    assert cmd.nav is NavState.IDLE and "Landing detected" in sim.texts


def test_rtl_item_returns_and_reports_the_item_reached_at_touchdown():
    m, cmd, sim = fly_mission(inspection(2, alt=4.0) + [item(3, RTL, frame=2)], RTL_RETURN_ALT=6.0)
    assert sim.run(300, until=lambda: not cmd.armed)
    assert m.reached == [0, 1, 2, 3] and m.mission_state == 5


def test_link_loss_starts_rtl_after_com_dl_loss_t_only_once_a_gcs_was_seen():
    m, cmd, sim = fly_mission(inspection(1, alt=3.0), COM_DL_LOSS_T=5)
    sim.run(20)
    assert cmd.nav is not NavState.RTL              # no GCS ever: no link-loss failsafe
    cmd.gcs_heartbeat(sim.t_us)
    sim.run(6)
    assert cmd.nav is not NavState.RTL              # one heartbeat is not a connected GCS
    cmd.gcs_heartbeat(sim.t_us - 1_000_000)
    cmd.gcs_heartbeat(sim.t_us)
    sim.run(4.9)
    assert cmd.nav is not NavState.RTL and cmd.failsafe is None
    sim.run(0.2)
    assert cmd.nav is NavState.RTL and cmd.failsafe == "GCS link lost"
    assert any("GCS link lost" in t for t in sim.texts)
    cmd.gcs_heartbeat(sim.t_us)
    assert cmd.failsafe is None and cmd.nav is NavState.RTL   # PX4 keeps returning


def test_link_loss_on_the_ground_does_nothing():
    cmd, sim = make((), COM_DL_LOSS_T=5)
    cmd.gcs_heartbeat(0)
    cmd.arm()
    sim.run(10)
    assert cmd.nav is NavState.IDLE and cmd.failsafe is None


def test_low_battery_returns_and_critical_battery_lands():
    m, cmd, sim = fly_mission(inspection(3, alt=4.0))
    sim.run(15)
    cmd.battery(0.14)
    sim.run(1.0)
    assert cmd.nav is NavState.MISSION              # debounced
    sim.run(1.5)
    assert cmd.nav is NavState.RTL and "battery low" in cmd.failsafe
    assert m.mission_state == 4                     # paused
    cmd.battery(0.06)
    sim.run(2.5)
    assert cmd.nav is NavState.LAND and "battery critical" in cmd.failsafe
    assert sim.run(100, until=lambda: not cmd.armed)


def test_low_battery_blocks_arming():
    cmd, sim = make()
    cmd.battery(0.1)
    assert cmd.arm().outcome is Outcome.DENIED


@pytest.mark.parametrize("param, value", [("GF_MAX_HOR_DIST", 30.0), ("GF_MAX_VER_DIST", 7.0)])
def test_a_geofence_breach_returns_to_launch(param, value):
    m, cmd, sim = fly_mission(inspection(5, alt=5.0), RTL_RETURN_ALT=20.0)
    cmd.params.values[param] = value             # closed in flight (a mission crossing it is refused at the start)
    assert sim.run(200, until=lambda: cmd.nav is NavState.RTL)
    assert cmd.failsafe == "geofence breached"
    assert sim.run(300, until=lambda: not cmd.armed)
    if param == "GF_MAX_VER_DIST":                  # RTL stays under the fence's ceiling
        assert max(-r.pos_ned_m[2] for _, r in sim.refs) < value + 0.5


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


def test_a_new_mission_while_flying_one_restarts_at_its_current_item():
    m, cmd, sim = fly_mission(inspection(3, alt=4.0))
    sim.run(10)
    m.replace([item(0, WP, *ll(0.0, -10.0), z=4.0)])
    assert sim.run(100, until=lambda: m.mission_state == 5)
    assert math.hypot(sim.pos[0], sim.pos[1] + 10.0) < 2.0


def test_commander_works_without_a_mission_service():
    cmd, sim = make()
    cmd.arm()
    assert cmd.mission_start().outcome is Outcome.DENIED
    cmd.takeoff(2.0)
    assert sim.run(30, until=lambda: cmd.nav is NavState.LOITER)
    cmd.land()
    assert sim.run(30, until=lambda: not cmd.armed)


def test_takeoff_during_a_landing_climbs_again():
    cmd, sim = make()
    cmd.arm()
    cmd.takeoff(4.0)
    assert sim.run(30, until=lambda: cmd.nav is NavState.LOITER)
    cmd.land()
    sim.run(2)
    assert cmd.landed_state() == 4
    cmd.takeoff(4.0)
    assert sim.run(30, until=lambda: cmd.nav is NavState.LOITER)
    assert abs(sim.pos[2] + 4.0) < 0.05 and cmd.armed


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


CAM_TRIGG_DIST, LAND_START = 206, 189


def test_camera_trigger_distance_takes_a_photo_every_so_many_metres_of_the_path():
    items = [item(0, TAKEOFF, z=5.0), item(1, CAM_TRIGG_DIST, p1=10.0),
             item(2, WP, *ll(100.0, 0.0), z=5.0), item(3, CAM_TRIGG_DIST, p1=0.0),
             item(4, WP, *ll(100.0, 50.0), z=5.0)]
    m, cmd, sim = fly_mission(items)
    assert sim.run(200, until=lambda: m.mission_state == 5)
    photos = len(cmd.camera_triggers)
    assert 10 <= photos <= 12            # first one at the start, then every 10 m of 100 m; none on the last leg
    assert cmd.camera.trigger_dist_m == 0.0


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


def test_ready_for_takeoff_is_said_once_when_the_prearm_checks_first_pass():
    cmd, sim = make()
    sim.run(1.0)
    assert sim.texts.count("Ready for takeoff!") == 1


@pytest.mark.parametrize("action, nav", [(0, NavState.MISSION), (1, NavState.LOITER), (3, NavState.LAND)])
def test_nav_dll_act_chooses_what_link_loss_does(action, nav):
    m, cmd, sim = fly_mission(inspection(3, alt=3.0), COM_DL_LOSS_T=5, NAV_DLL_ACT=action)
    cmd.gcs_heartbeat(sim.t_us - 1_000_000)
    cmd.gcs_heartbeat(sim.t_us)
    sim.run(6)
    assert cmd.nav is nav
    assert (cmd.failsafe == "GCS link lost") == (action != 0)


def test_gf_action_warning_only_keeps_flying_the_mission():
    m, cmd, sim = fly_mission(inspection(5, alt=5.0), GF_MAX_HOR_DIST=30.0, GF_ACTION=1)
    assert sim.run(200, until=lambda: any("geofence breached (warning only)" in t for t in sim.texts))
    assert cmd.nav is NavState.MISSION and cmd.failsafe is None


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


def test_a_first_waypoint_beyond_mis_dist_1wp_is_refused_on_the_ground_with_the_distance():
    """Lat and lon swapped (a common GeoJSON slip) put the path thousands of km away: PX4's
    MIS_DIST_1WP check refuses to start it, and says how far it is."""
    far = [item(0, TAKEOFF, z=5.0), item(1, WP, *ll(1200.0, 0.0), z=5.0), item(2, WP, *ll(1210.0, 0.0), z=5.0)]
    cmd, sim = make(far)
    assert cmd.arm().outcome is Outcome.ACCEPTED
    got = cmd.mission_start()
    assert got.outcome is Outcome.DENIED
    assert got.reason == "Mission rejected: first waypoint too far away: 1200 m, 900 max"
    assert cmd.set_mode(NavState.MISSION).outcome is Outcome.DENIED
    assert not cmd.flying                                         # nothing moved
    # the limit is a parameter; 0 turns the check off, as in PX4
    cmd2, _ = make(far, MIS_DIST_1WP=0.0)
    assert cmd2.arm().outcome is Outcome.ACCEPTED
    assert cmd2.mission_start().outcome is Outcome.ACCEPTED


def test_a_mission_item_below_home_is_refused_and_an_upload_of_one_is_announced():
    cmd, sim = make(inspection(2))
    m = sim.log
    m.replace([item(0, TAKEOFF, z=5.0), item(1, WP, *ll(20.0, 0.0), z=-50.0)])
    assert sim.texts[-1] == "Mission rejected: item 1 is 50.0 m below home"   # said at upload
    assert cmd.arm().outcome is Outcome.ACCEPTED
    assert cmd.mission_start().reason == "Mission rejected: item 1 is 50.0 m below home"
    # AMSL frames are measured against home's altitude (ORIGIN at 1172 m)
    m.replace([item(0, WP, *ll(20.0, 0.0), z=1170.0, frame=5)])
    assert cmd.mission_start().reason == "Mission rejected: item 0 is 2.0 m below home"
    m.replace(inspection(2))
    assert cmd.mission_start().outcome is Outcome.ACCEPTED


def test_a_long_mission_resumed_far_from_its_first_waypoint_is_not_refused():
    path = [item(0, TAKEOFF, z=5.0)] + [item(i, WP, *ll(300.0 * i, 0.0), z=5.0) for i in range(1, 5)]
    m, cmd, sim = fly_mission(path, MIS_DIST_1WP=900.0)
    assert sim.run(600.0, until=lambda: len(m.reached) >= 4)
    assert cmd.hold().outcome is Outcome.ACCEPTED
    assert cmd.mission_start(1).outcome is Outcome.ACCEPTED        # 900 m back to item 1: flying, allowed


DELAY, LOITER_TO_ALT, SERVO, ROI_LOCATION, ROI_NONE, IMAGE_START, IMAGE_STOP = 93, 31, 183, 195, 197, 2000, 2001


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


def test_image_capture_items_take_count_photos_interval_apart():
    items = [item(0, TAKEOFF, z=4.0), item(1, IMAGE_START, frame=2, p2=2.0, p3=5.0),
             item(2, LOITER_TIME, *ll(0.0, 0.0), z=4.0, p1=20.0)]
    m, cmd, sim = fly_mission(items)
    assert sim.run(120, until=lambda: 2 in m.reached)
    shots = cmd.camera_triggers
    assert len(shots) == 5
    assert [round((b - a) * 1e-6, 3) for a, b in zip(shots, shots[1:])] == [2.0] * 4
    cmd.start_capture(1.0, 0)                                      # until stopped
    sim.run(3.5)
    cmd.stop_capture()
    sim.run(3)
    assert len(cmd.camera_triggers) == 9                           # at 0, 1, 2, 3 s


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


def test_a_mission_crossing_the_geofence_or_a_local_item_below_home_is_refused():
    cmd, _ = make([item(0, TAKEOFF, z=5.0), item(1, WP, *ll(60.0, 0.0), z=5.0)], GF_MAX_HOR_DIST=50.0)
    assert cmd.arm().outcome is Outcome.ACCEPTED
    assert cmd.mission_start().reason == "Mission rejected: geofence violation for item 1 (50 m from home)"
    cmd2, _ = make([item(0, TAKEOFF, z=5.0), item(1, WP, *ll(10.0, 0.0), z=40.0)], GF_MAX_VER_DIST=30.0)
    assert cmd2.arm().outcome is Outcome.ACCEPTED
    assert cmd2.mission_start().reason == "Mission rejected: geofence violation for item 1 (30 m above home)"
    local = [item(0, TAKEOFF, z=5.0), item(1, WP, 10.0, 0.0, 30.0, frame=1)]   # z down: 30 m under
    cmd3, _ = make(local)
    assert cmd3.arm().outcome is Outcome.ACCEPTED
    assert cmd3.mission_start().reason == "Mission rejected: item 1 is 30.0 m below home"


def test_arming_in_mission_mode_needs_a_mission_that_can_be_flown():
    """PX4 refuses to arm in AUTO.MISSION without a valid mission; arming and then sitting on the
    ground is what it avoids."""
    cmd, sim = make([item(0, TAKEOFF, z=5.0), item(1, WP, *ll(5000.0, 0.0), z=5.0)])
    far = sim.log
    far.replace([item(0, TAKEOFF, z=5.0)])                 # a fine mission, to choose the mode with
    assert cmd.set_mode(NavState.MISSION).outcome is Outcome.ACCEPTED
    far.replace([item(0, TAKEOFF, z=5.0), item(1, WP, *ll(5000.0, 0.0), z=5.0)])
    got = cmd.arm()
    assert got.outcome is Outcome.DENIED and "first waypoint too far away: 5000 m" in got.reason
    assert not cmd.armed


def test_timed_capture_stops_at_disarm_and_a_too_short_interval_is_refused():
    m, cmd, sim = fly_mission(inspection(1, alt=3.0) + [item(2, LAND, *ll(20.0, 10.0), z=0.0)])
    assert cmd.start_capture(0.05, 0).outcome is Outcome.DENIED           # 20 photos/s: no camera
    assert cmd.start_capture(1.0, 0).outcome is Outcome.ACCEPTED
    assert sim.run(300, until=lambda: not cmd.armed)
    n = len(cmd.camera_triggers)
    sim.run(5)
    assert len(cmd.camera_triggers) == n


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
    assert r.outcome is Outcome.DENIED and "no attitude6" in r.reason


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


def test_touchdown_is_detected_landed_time_after_the_vehicle_settles():
    cmd, sim = make()
    cmd.arm()
    cmd.takeoff(2.0)
    assert sim.run(30, until=lambda: cmd.nav is NavState.LOITER)
    cmd.land()
    settled = []
    assert sim.run(30, until=lambda: (settled or (sim.pos[2] > -0.3 and abs(sim.vel[2]) < 0.15
                                                  and settled.append(sim.t_us))) and not cmd.armed)
    assert (sim.t_us - settled[0]) * 1e-6 == pytest.approx(1.0, abs=0.03)     # one navigator period
