"""AUTO.FOLLOW_TARGET (navigation/follow.py) on the perfect-tracking vehicle: the vehicle flies
FLW_TGT_DST from the target at FLW_TGT_FA from its course and FLW_TGT_HT up, facing it; a target
silent for 3 s leaves it holding; bad fixes are ignored with a reason."""
import math

import pytest

from firmware_py.navigation.follow import TARGET_STALE_S, TargetFix, reference_lead_s
from firmware_py.navigation.modes import NavState, Outcome
from tests.firmware_py.navigation.helpers import ORIGIN, airborne, ll, make

ALT0 = ORIGIN[2]


class Walker:
    """A target walking from (n0, e0) at (vn, ve) m/s, its fix sent at 5 Hz."""

    def __init__(self, cmd, sim, n0=10.0, e0=0.0, vn=0.0, ve=1.5, with_vel=True):
        self.cmd, self.sim = cmd, sim
        self.n0, self.e0, self.vn, self.ve, self.with_vel = n0, e0, vn, ve, with_vel
        self.t0_us, self.reasons = sim.t_us, []

    def where(self):
        t = (self.sim.t_us - self.t0_us) * 1e-6
        return self.n0 + self.vn * t, self.e0 + self.ve * t

    def send(self):
        lat, lon = ll(*self.where())
        vel = (self.vn, self.ve, 0.0) if self.with_vel else None
        self.reasons.append(self.cmd.follow.input(TargetFix(lat, lon, ALT0, vel), self.sim.t_us,
                                                  self.cmd.est, self.cmd.params))

    def walk(self, seconds):
        for _ in range(round(seconds * 5)):
            self.send()
            self.sim.run(0.2)


def following(**params):
    cmd, sim = airborne(5.0, **params)
    w = Walker(cmd, sim)
    w.send()
    assert cmd.set_mode(NavState.FOLLOW).outcome is Outcome.ACCEPTED
    return cmd, sim, w


def test_the_vehicle_follows_8_m_behind_8_m_up_facing_the_target():
    cmd, sim, w = following()
    assert cmd.nav is NavState.FOLLOW
    w.walk(40.0)                                  # east at 1.5 m/s
    assert all(r is None for r in w.reasons)
    tn, te = w.where()
    pos = sim.pos
    # PX4's defaults: FLW_TGT_DST 8 m, FLW_TGT_FA 180 (behind: west of a target walking east), FLW_TGT_HT 8 m
    assert pos[0] == pytest.approx(tn, abs=0.3)
    assert pos[1] == pytest.approx(te - 8.0, abs=0.3)
    assert -pos[2] == pytest.approx(8.0, abs=0.05)
    assert math.hypot(*sim.vel[:2]) == pytest.approx(1.5, abs=0.05)
    assert sim.yaw == pytest.approx(math.atan2(te - pos[1], tn - pos[0]), abs=math.radians(3))
    assert "Following target" in sim.texts


@pytest.mark.parametrize("angle, dn, de", [(90.0, -8.0, 0.0), (0.0, 0.0, 8.0), (-90.0, 8.0, 0.0)])
def test_the_follow_angle_is_clockwise_from_the_target_course(angle, dn, de):
    # walking east: 90 deg (right of its course) is south, 0 in front is east, -90 (left) north
    cmd, sim, w = following(FLW_TGT_FA=angle)
    w.walk(40.0)
    tn, te = w.where()
    assert (sim.pos[0] - tn, sim.pos[1] - te) == pytest.approx((dn, de), abs=0.35)


def test_distance_and_height_parameters_and_velocity_from_the_fixes():
    cmd, sim = airborne(5.0, FLW_TGT_DST=4.0, FLW_TGT_HT=12.0)
    w = Walker(cmd, sim, vn=1.0, ve=0.0, with_vel=False)        # a phone that sends no velocity
    w.send()
    cmd.set_mode(NavState.FOLLOW)
    w.walk(40.0)
    tn, te = w.where()
    assert (sim.pos[0] - tn, sim.pos[1] - te) == pytest.approx((-4.0, 0.0), abs=0.35)
    assert -sim.pos[2] == pytest.approx(12.0, abs=0.05)


def test_a_target_standing_still_is_watched_from_where_the_vehicle_is():
    cmd, sim = airborne(5.0)                   # at home
    w = Walker(cmd, sim, n0=0.0, e0=20.0, vn=0.0, ve=0.0)  # 20 m east, not moving
    w.send()
    cmd.set_mode(NavState.FOLLOW)
    w.walk(20.0)
    assert (sim.pos[0], sim.pos[1]) == pytest.approx((0.0, 12.0), abs=0.05)    # 8 m west of it
    assert sim.yaw == pytest.approx(math.pi / 2, abs=math.radians(2))          # facing east


def test_no_fix_for_3_s_holds_and_fixes_again_resume():
    cmd, sim, w = following()
    w.walk(10.0)
    sim.run(TARGET_STALE_S - 0.3)
    assert not any("Follow target lost" in t for t in sim.texts)
    sim.run(0.6)
    assert any("Follow target lost" in t for t in sim.texts)
    sim.run(3.0)                                 # the reference stops where it could
    here = list(sim.pos)
    sim.run(5.0)
    assert math.dist(here, sim.pos) < 1e-3 and cmd.nav is NavState.FOLLOW
    w.walk(15.0)
    tn, te = w.where()
    assert (sim.pos[0] - tn, sim.pos[1] - te) == pytest.approx((0.0, -8.0), abs=0.35)
    assert sim.texts.count("Following target") == 2


def test_follow_is_denied_on_the_ground_and_entered_without_a_target_holds():
    cmd, sim = make()
    r = cmd.set_mode(NavState.FOLLOW)
    assert r.outcome is Outcome.DENIED and "take off" in r.reason
    cmd, sim = airborne(5.0)
    assert cmd.set_mode(NavState.FOLLOW).outcome is Outcome.ACCEPTED
    here = list(sim.pos)
    sim.run(5.0)
    assert math.dist(here, sim.pos) < 0.05 and cmd.nav is NavState.FOLLOW


def test_a_far_fix_is_ignored_with_a_reason_and_does_not_move_the_vehicle():
    cmd, sim = airborne(5.0)
    cmd.set_mode(NavState.FOLLOW)
    lat, lon = ll(5000.0, 0.0)
    why = cmd.follow.input(TargetFix(lat, lon, ALT0, (0.0, 0.0, 0.0)), sim.t_us, cmd.est, cmd.params)
    assert why == "target 5.0 km away (> 1 km)"
    here = list(sim.pos)
    sim.run(5.0)
    assert math.dist(here, sim.pos) < 0.05


def test_without_a_global_position_a_fix_is_ignored():
    cmd, sim = make()
    assert cmd.follow.input(TargetFix(*ll(1.0, 1.0), ALT0, None), 0, None, cmd.params) == "no global position yet"


def test_3d_tracking_flies_above_the_target_altitude():
    cmd, sim = airborne(5.0, FLW_TGT_ALT_M=2)
    w = Walker(cmd, sim, ve=1.0)
    w.send()
    cmd.set_mode(NavState.FOLLOW)
    for _ in range(100):                        # the target 3 m above home (a hill)
        lat, lon = ll(*w.where())
        cmd.follow.input(TargetFix(lat, lon, ALT0 + 3.0, (0.0, 1.0, 0.0)), sim.t_us, cmd.est, cmd.params)
        sim.run(0.2)
    assert -sim.pos[2] == pytest.approx(11.0, abs=0.05)


def test_a_target_turning_back_swings_the_vehicle_round_it_at_flw_tgt_max_vel():
    cmd, sim, w = following()
    w.walk(20.0)                               # east: the vehicle 8 m west of the target
    w.n0, w.e0 = w.where()
    w.t0_us, w.ve = sim.t_us, -1.5             # turns back west: the vehicle must end up east of it
    closest, bearings = [], [cmd.follow.bearing_rad]
    for _ in range(150):
        w.send()
        sim.run(0.2)
        tn, te = w.where()
        closest.append(math.hypot(sim.pos[0] - tn, sim.pos[1] - te))
        bearings.append(cmd.follow.bearing_rad)
    tn, te = w.where()
    assert (sim.pos[0] - tn, sim.pos[1] - te) == pytest.approx((0.0, 8.0), abs=0.35)
    assert min(closest) > 3.5                  # round the target (braking from 1.5 m/s), never through it
    # half a turn on the 8 m circle at FLW_TGT_MAX_VEL 5 m/s: pi * 8 / 5 = 5 s, not at once
    steps = [abs(math.remainder(b - a, 2 * math.pi)) for a, b in zip(bearings, bearings[1:])]
    assert max(steps) == pytest.approx(5.0 / 8.0 * 0.2, rel=0.05)
    assert sum(steps) == pytest.approx(math.pi, abs=0.05)


def test_flw_tgt_rs_smooths_noisy_fixes():
    import random
    spread = {}
    for rs in (0.0, 0.8):
        cmd, sim = airborne(5.0, FLW_TGT_RS=rs)
        rnd = random.Random(3)
        cmd.set_mode(NavState.FOLLOW)
        goals = []
        for k in range(100):                   # a still target, its fixes 1 m noisy
            lat, lon = ll(20.0 + rnd.gauss(0, 1.0), rnd.gauss(0, 1.0))
            cmd.follow.input(TargetFix(lat, lon, ALT0, (0.0, 0.0, 0.0)), sim.t_us, cmd.est, cmd.params)
            sim.run(0.2)
            goals.append(cmd.follow.pos_ne)
        n = [g[0] for g in goals[20:]]
        spread[rs] = max(n) - min(n)
    assert spread[0.8] < 0.5 * spread[0.0]


def test_the_lead_is_the_references_own_lag():
    # pre-reference v / 2a plus the filter's 2 / w (w = 4 rad/s): at 2 m/s and 2 m/s^2, 0.5 + 0.5 s
    assert reference_lead_s(2.0, 2.0) == pytest.approx(1.0)
