"""Mission feasibility (navigation/feasibility.py): what is refused before it is flown."""
from firmware_py.navigation.feasibility import mission_infeasible
from firmware_py.navigation.modes import NavState, Outcome
from tests.firmware_py.navigation.helpers import (item, ll, make, inspection, fly_mission, WP, TAKEOFF,
    FakeParams)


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


def test_feasibility_is_a_function_of_the_mission_the_estimate_home_and_the_parameters():
    cmd, sim = make()
    est, items = sim.estimate(), [item(0, TAKEOFF, z=5.0), item(1, WP, *ll(20.0, 0.0), z=-3.0)]
    why = mission_infeasible(items, est, None, (0.0, 0.0, 0.0), FakeParams(), flying=False)
    assert why == "Mission rejected: item 1 is 3.0 m below home"
    assert mission_infeasible(items, None, None, (0.0, 0.0, 0.0), FakeParams(), flying=False) is None   # no fix yet
