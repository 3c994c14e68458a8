"""Return to launch (navigation/rtl.py): climb, return, land."""
import math

from firmware_py.navigation.modes import NavState, Outcome
from firmware_py.navigation.reference import ReferenceGenerator
from firmware_py.navigation.rtl import RTL_BELOW_FENCE_M, ReturnToLaunch
from tests.firmware_py.navigation.helpers import FakeParams, inspection, fly_mission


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


def test_the_return_altitude_stays_under_a_vertical_geofence_and_never_descends():
    ref = ReferenceGenerator(FakeParams())
    rtl = ReturnToLaunch()
    ref.reset((5.0, 5.0, -3.0), 0.0)
    rtl.start(None, ref, (0.0, 0.0, 0.0), FakeParams(RTL_RETURN_ALT=30.0, GF_MAX_VER_DIST=10.0))
    assert ref.target_ned == (5.0, 5.0, -(10.0 - RTL_BELOW_FENCE_M)) and rtl.phase == "climb"
    ref.reset((5.0, 5.0, -40.0), 0.0)
    rtl.start(None, ref, (0.0, 0.0, 0.0), FakeParams(RTL_RETURN_ALT=30.0))
    assert ref.target_ned == (5.0, 5.0, -40.0)                     # above it already: stays
