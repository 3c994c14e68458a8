"""Landing (navigation/land.py): touchdown, and leaving a landing."""
import pytest

from firmware_py.messages import StateEstimate
from firmware_py.navigation.land import LANDED_TIME_S, MAX_LAND_REF_BELOW_M, Landing
from firmware_py.navigation.modes import NavState
from firmware_py.navigation.reference import ReferenceGenerator
from tests.firmware_py.navigation.helpers import FakeParams, airborne


def test_takeoff_during_a_landing_climbs_again():
    cmd, sim = airborne(4.0)
    cmd.land()
    sim.run(2)
    assert cmd.landed_state() == 4
    cmd.takeoff(4.0)
    assert sim.run(30, until=lambda: cmd.nav is NavState.LOITER)
    assert abs(sim.pos[2] + 4.0) < 0.05 and cmd.armed


def test_touchdown_is_detected_landed_time_after_the_vehicle_settles():
    cmd, sim = airborne(2.0)
    cmd.land()
    settled = []
    assert sim.run(30, until=lambda: (settled or (sim.pos[2] > -0.3 and abs(sim.vel[2]) < 0.15
                                                  and settled.append(sim.t_us))) and not cmd.armed)
    assert (sim.t_us - settled[0]) * 1e-6 == pytest.approx(1.0, abs=0.03)     # one navigator period


def test_a_landing_on_its_own_moves_over_the_spot_then_descends_and_says_touchdown():
    ref = ReferenceGenerator(FakeParams())
    ref.reset((0.0, 0.0, -5.0), 0.0)
    land = Landing()
    land.start((10.0, 0.0), ref, home_d=0.0)
    assert ref.target_ned == (10.0, 0.0, -5.0) and not land.descending(ref.tracker.pre_pos)   # over it first
    assert land.target((10.0, 0.0, -5.0), 0.0) == ((10.0, 0.0, MAX_LAND_REF_BELOW_M), True)
    ref.reset((10.0, 0.0, 0.0), 0.0)
    on_ground = StateEstimate(0, (10.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0),
                              (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), None, True)
    steps = [land.step(on_ground, ref, 0.0, 0.02) for _ in range(round(LANDED_TIME_S / 0.02))]
    assert not any(steps[:-1]) and steps[-1]
