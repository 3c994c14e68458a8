"""The uploaded geofence and rally points (navigation/geofence.py), their breach failsafe
(failsafe.py), the feasibility check against them (feasibility.py) and RTL to a rally point (rtl.py)."""
import math

import pytest

from firmware_py.navigation import geofence as gf
from firmware_py.navigation.failsafe import Action, FailsafeMonitor
from firmware_py.navigation.feasibility import mission_infeasible
from firmware_py.navigation.modes import NavState
from firmware_py.navigation.rtl import ReturnToLaunch
from firmware_py.navigation.reference import ReferenceGenerator
from firmware_py.messages import StateEstimate
from tests.firmware_py.navigation.helpers import (ORIGIN, TAKEOFF, WP, FakeParams, airborne, item, ll)

POLY_IN, POLY_EX = gf.CMD_FENCE_POLYGON_INCLUSION, gf.CMD_FENCE_POLYGON_EXCLUSION
CIRC_IN, CIRC_EX = gf.CMD_FENCE_CIRCLE_INCLUSION, gf.CMD_FENCE_CIRCLE_EXCLUSION


def polygon(seq0, command, corners_ne):
    return [item(seq0 + i, command, *ll(n, e), frame=0, p1=len(corners_ne), p4=0.0)
            for i, (n, e) in enumerate(corners_ne)]


def square(seq0, command, half_m, centre=(0.0, 0.0)):
    cn, ce = centre
    return polygon(seq0, command, [(cn - half_m, ce - half_m), (cn + half_m, ce - half_m),
                                   (cn + half_m, ce + half_m), (cn - half_m, ce + half_m)])


def circle(seq, command, radius_m, centre=(0.0, 0.0)):
    return item(seq, command, *ll(*centre), frame=0, p1=radius_m, p4=0.0)


def est_at(n, e, d=-5.0, t_us=0):
    return StateEstimate(t_us, (n, e, d), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0),
                         (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), ORIGIN, True)


def test_inside_an_inclusion_polygon_outside_an_exclusion_circle_is_no_breach():
    fence = gf.Geofence.from_items(square(0, POLY_IN, 50.0) + [circle(4, CIRC_EX, 5.0, (20.0, 20.0))])
    assert fence.loaded and [z.kind for z in fence.zones] == ["inclusion polygon", "exclusion circle"]
    assert fence.breach(0.0, 0.0, ORIGIN) is None
    assert fence.breach(49.0, -49.0, ORIGIN) is None
    assert fence.breach(51.0, 0.0, ORIGIN) == "outside every inclusion zone"
    assert fence.breach(22.0, 18.0, ORIGIN) == "inside the exclusion circle of fence item 4"


def test_two_inclusion_zones_are_a_union_and_no_fence_never_breaches():
    fence = gf.Geofence.from_items([circle(0, CIRC_IN, 10.0), circle(1, CIRC_IN, 10.0, (30.0, 0.0))])
    assert fence.breach(35.0, 0.0, ORIGIN) is None and fence.breach(5.0, 0.0, ORIGIN) is None
    assert fence.breach(20.0, 0.0, ORIGIN) == "outside every inclusion zone"
    assert gf.Geofence().breach(1e6, 1e6, ORIGIN) is None and not gf.Geofence().loaded


def test_a_leg_through_an_exclusion_zone_breaches_though_both_ends_are_clear():
    fence = gf.Geofence.from_items(square(0, POLY_EX, 5.0, (20.0, 0.0)))
    assert fence.breach(0.0, 0.0, ORIGIN) is None and fence.breach(40.0, 0.0, ORIGIN) is None
    assert "crosses the exclusion polygon of fence item 0" in fence.leg_breach((0.0, 0.0), (40.0, 0.0), ORIGIN)
    assert fence.leg_breach((0.0, 10.0), (40.0, 10.0), ORIGIN) is None
    ring = gf.Geofence.from_items([circle(0, CIRC_EX, 3.0, (20.0, 2.0))])
    assert ring.leg_breach((0.0, 0.0), (40.0, 0.0), ORIGIN) is not None
    assert ring.leg_breach((0.0, -2.0), (40.0, -2.0), ORIGIN) is None


def test_a_leg_that_leaves_a_concave_inclusion_zone_breaches():
    u_shape = polygon(0, POLY_IN, [(0, -5), (30, -5), (30, 5), (5, 5), (5, 25), (30, 25), (30, 35), (0, 35)])
    fence = gf.Geofence.from_items(u_shape)
    assert fence.breach(20.0, 0.0, ORIGIN) is None and fence.breach(20.0, 30.0, ORIGIN) is None
    assert fence.leg_breach((20.0, 0.0), (20.0, 30.0), ORIGIN) == "outside every inclusion zone"
    assert fence.leg_breach((2.0, 0.0), (2.0, 30.0), ORIGIN) is None


@pytest.mark.parametrize("items, seq, words", [
    (square(0, POLY_IN, 5.0)[:3], 0, "polygon of 4 vertices but 3 items left"),
    (polygon(0, POLY_IN, [(0, 0), (1, 0)]), 0, "polygon of 2 vertices"),
    (square(0, POLY_IN, 5.0)[:2] + square(0, POLY_EX, 5.0)[2:], 2, "has command 5002"),
    ([circle(0, CIRC_IN, 0.0)], 0, "circle radius 0 m"),
    ([circle(0, CIRC_IN, math.nan)], 0, "circle radius nan"),
    ([item(0, WP, 1.0, 2.0, frame=0)], 0, "command 16 is not a fence item"),
])
def test_a_fence_that_makes_no_zones_is_refused_naming_the_item(items, seq, words):
    with pytest.raises(gf.FenceError) as err:
        gf.Geofence.from_items(items)
    assert err.value.seq == seq and words in str(err.value)


def test_a_breach_of_the_uploaded_fence_calls_gf_action_once_until_back_inside():
    mon = FailsafeMonitor()
    mon.fence = gf.Geofence.from_items([circle(0, CIRC_IN, 20.0)])
    params = FakeParams(GF_ACTION=2)
    assert mon.check(est_at(10.0, 0.0), params, (0.0, 0.0, 0.0)) == []
    out = mon.check(est_at(25.0, 0.0), params, (0.0, 0.0, 0.0))
    assert [f.action for f in out] == [Action.HOLD]
    assert out[0].text == "Failsafe: geofence breached (outside every inclusion zone), holding"
    assert mon.fence_breach == "outside every inclusion zone"
    assert mon.check(est_at(26.0, 0.0), params, (0.0, 0.0, 0.0)) == []
    assert mon.check(est_at(5.0, 0.0), params, (0.0, 0.0, 0.0)) == [] and mon.fence_breach is None
    assert [f.action for f in mon.check(est_at(0.0, 30.0), params, (0.0, 0.0, 0.0))] == [Action.HOLD]
    assert mon.check(est_at(0.0, 40.0), FakeParams(GF_ACTION=0), (0.0, 0.0, 0.0)) == []


def test_the_commander_holds_at_a_breach_of_an_uploaded_exclusion_zone():
    cmd, sim = airborne(5.0, GF_ACTION=2)
    cmd.failsafes.fence = gf.Geofence.from_items([circle(0, CIRC_EX, 5.0, (30.0, 0.0))])
    cmd.reposition(*ll(60.0, 0.0), ORIGIN[2] + 5.0, math.nan)
    assert sim.run(60, until=lambda: cmd.nav is NavState.LOITER and cmd.failsafe)
    assert any("geofence breached (inside the exclusion circle of fence item 0)" in t for t in sim.texts)
    assert sim.pos[0] < 30.0


MISSION = [item(0, TAKEOFF, z=5.0), item(1, WP, *ll(40.0, 0.0), z=5.0), item(2, WP, *ll(40.0, 40.0), z=5.0)]


def test_a_mission_is_refused_when_an_item_or_a_leg_enters_an_exclusion_zone():
    here = est_at(0.0, 0.0, 0.0)
    args = (here, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), FakeParams(), False)
    assert mission_infeasible(MISSION, *args, gf.Geofence.from_items([circle(0, CIRC_EX, 3.0, (20.0, 20.0))])) \
        is None
    why = mission_infeasible(MISSION, *args, gf.Geofence.from_items([circle(0, CIRC_EX, 3.0, (40.0, 20.0))]))
    assert why == ("Mission rejected: geofence violation, the leg to item 2 crosses the exclusion circle "
                   "of fence item 0")
    why = mission_infeasible(MISSION, *args, gf.Geofence.from_items(square(0, POLY_IN, 30.0)))
    assert why.startswith("Mission rejected: geofence violation, the leg to item 1")
    assert mission_infeasible(MISSION, *args, gf.Geofence.from_items(square(0, POLY_IN, 50.0))) is None


def rally(seq, n, e, alt=10.0):
    lat, lon = ll(n, e)
    return gf.RallyPoint(seq, lat, lon, alt, True)


def test_rtl_goes_to_the_nearest_rally_point_when_it_is_nearer_than_home_as_px4_rtl_type_0():
    rtl = ReturnToLaunch()
    rtl.rally = (rally(0, 100.0, 0.0), rally(1, 60.0, 60.0), rally(2, 5.0, 0.0))
    rtl.choose_destination(est_at(80.0, 0.0), (0.0, 0.0, 0.0))
    assert rtl.destination == "rally point 0" and rtl.dest_ne == pytest.approx((100.0, 0.0), abs=1e-6)
    rtl.choose_destination(est_at(50.0, 50.0), (0.0, 0.0, 0.0))
    assert rtl.destination == "rally point 1"
    rtl.choose_destination(est_at(20.0, -20.0), (0.0, 0.0, 0.0))
    assert rtl.destination == "home" and rtl.dest_ne is None        # the near-home point is home
    rtl.choose_destination(est_at(51.0, 0.0), (0.0, 0.0, 0.0))      # 49 m to go, 51 home: < 2 m gain
    assert rtl.destination == "home"


def test_rtl_flies_to_the_rally_point_at_the_return_altitude():
    ref = ReferenceGenerator(FakeParams())
    rtl = ReturnToLaunch()
    rtl.rally = (rally(0, 100.0, 0.0),)
    ref.reset((80.0, 0.0, -5.0), 0.0)
    rtl.start(est_at(80.0, 0.0), ref, (0.0, 0.0, 0.0), FakeParams(RTL_RETURN_ALT=15.0))
    assert rtl.phase == "climb" and rtl.alt_d == -15.0
    rtl.phase = "return"
    rtl.step(est_at(80.0, 0.0, -15.0), ref, (0.0, 0.0, 0.0), 2.0)
    assert ref.target_ned == pytest.approx((100.0, 0.0, -15.0), abs=1e-6)
    assert rtl.step(est_at(100.0, 0.5, -15.0), ref, (0.0, 0.0, 0.0), 2.0) is False   # pre-ref not there yet


def test_the_commander_refuses_to_start_a_mission_through_an_uploaded_exclusion_zone():
    cmd, sim = airborne(5.0)
    cmd.failsafes.fence = gf.Geofence.from_items([circle(0, CIRC_EX, 3.0, (40.0, 20.0))])
    cmd.load_mission([item(0, WP, *ll(40.0, 0.0), z=5.0), item(1, WP, *ll(40.0, 40.0), z=5.0)])
    assert "geofence violation, the leg to item 1 crosses the exclusion circle" in cmd.mission_infeasible()
    assert cmd.mission_start().outcome.name == "DENIED"


def test_the_commander_returns_to_the_rally_point_and_lands_there_not_at_home():
    cmd, sim = airborne(5.0, RTL_RETURN_ALT=8.0)
    cmd.rtl_room.rally = (rally(0, 60.0, 0.0),)
    cmd.reposition(*ll(50.0, 0.0), ORIGIN[2] + 5.0, math.nan)
    assert sim.run(60, until=lambda: abs(sim.pos[0] - 50.0) < 0.5)
    cmd.rtl()
    assert sim.run(120, until=lambda: not cmd.armed)
    assert any("RTL: landing at rally point 0" in t for t in sim.texts)
    assert sim.pos[0] == pytest.approx(60.0, abs=1.0) and abs(sim.pos[1]) < 1.0
