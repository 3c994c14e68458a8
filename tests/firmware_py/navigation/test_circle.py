"""ORBIT, seed 000's test circle: the reference, refusals, exits, the verb and the PX4 mode."""
import math

import pytest

from firmware_py.command_schedule import parse_schedule
from firmware_py.gcs import px4_modes
from firmware_py.navigation.modes import NavState, Outcome
from tests.firmware_py.navigation.helpers import DT_US, airborne, fly_mission, inspection, make

R, T, RISE = 3.0, 18.85, 1.0
W = 2.0 * math.pi / T


def circling(**params):
    """Loitering at 5 m, then the circle commanded: (commander, sim, centre, yaw)."""
    cmd, sim = airborne(5.0, **params)
    sim.run(1.0)
    centre, yaw = cmd.ref.tracker.pos, cmd.ref.yaw.yaw
    assert cmd.circle(R, T, RISE).outcome is Outcome.ACCEPTED
    assert cmd.nav is NavState.ORBIT and cmd.mode is NavState.ORBIT
    return cmd, sim, centre, yaw


@pytest.mark.parametrize("fraction", [0.0, 0.25, 0.5])
def test_the_reference_is_the_seeds_circle_rise_above_where_it_held(fraction):
    cmd, sim, (cn, ce, cd), yaw = circling()
    ticks = round(fraction * T * 1e6 / DT_US)
    for _ in range(ticks + 1):              # the first tick in ORBIT is t = 0
        ref = sim.step()
    t = ticks * DT_US * 1e-6
    c, s = math.cos(W * t), math.sin(W * t)
    assert ref.pos_ned_m == pytest.approx((cn + R * c, ce + R * s, cd - RISE), abs=1e-9)
    assert ref.vel_ned_m_s == pytest.approx((-R * W * s, R * W * c, 0.0), abs=1e-9)
    assert ref.accel_ned_m_s2 == pytest.approx((-R * W * W * c, -R * W * W * s, 0.0), abs=1e-9)
    assert ref.yaw_rad == pytest.approx(yaw) and ref.yaw_rate_rad_s == 0.0     # heading held


def test_the_seeds_numbers_1_m_s_along_3_m_and_one_metre_up():
    cmd, sim, (cn, ce, cd), _ = circling()
    sim.run(T)
    speeds = [math.hypot(*r.vel_ned_m_s[:2]) for _, r in sim.refs[-100:]]
    assert speeds == pytest.approx([1.0] * 100, abs=1e-3)
    assert all(r.pos_ned_m[2] == pytest.approx(cd - 1.0) for _, r in sim.refs[-100:])
    assert cmd.nav is NavState.ORBIT                                         # runs until another command


def test_default_arguments_are_the_seeds_circle():
    cmd, sim = airborne(5.0)
    centre = cmd.ref.tracker.pos
    assert cmd.circle().outcome is Outcome.ACCEPTED
    ref = sim.step()
    assert ref.pos_ned_m == pytest.approx((centre[0] + 3.0, centre[1], centre[2] - 1.0))
    assert math.hypot(*ref.vel_ned_m_s[:2]) == pytest.approx(3.0 * 2 * math.pi / 18.85)


def test_refused_on_the_ground_and_while_landing_returning_or_taking_off():
    cmd, sim = make()
    r = cmd.circle()
    assert r.outcome is Outcome.DENIED and r.reason == "circle: take off first"
    cmd.arm()
    assert cmd.circle().outcome is Outcome.DENIED
    cmd.takeoff(3.0)
    assert "TAKEOFF" in cmd.circle().reason
    assert sim.run(30, until=lambda: cmd.nav is NavState.LOITER)
    cmd.rtl()
    assert cmd.circle().outcome is Outcome.DENIED and "RTL" in cmd.circle().reason
    cmd.land()
    assert cmd.circle().outcome is Outcome.DENIED and cmd.nav is NavState.LAND


@pytest.mark.parametrize("args, word", [((0.0, T, 1.0), "radius"), ((101.0, T, 1.0), "radius"),
                                        ((math.nan, T, 1.0), "radius"), ((3.0, 1.9, 1.0), "period"),
                                        ((3.0, math.inf, 1.0), "period"), ((3.0, T, 21.0), "rise"),
                                        ((3.0, T, -21.0), "rise"), ((3.0, T, math.nan), "rise")])
def test_bad_arguments_are_refused_naming_the_argument(args, word):
    cmd, _ = airborne(3.0)
    r = cmd.circle(*args)
    assert r.outcome is Outcome.DENIED and word in r.reason and cmd.nav is NavState.LOITER


def test_a_negative_rise_circles_below():
    cmd, sim = airborne(5.0)
    centre_d = cmd.ref.tracker.pos[2]
    assert cmd.circle(2.0, 10.0, -1.0).outcome is Outcome.ACCEPTED
    assert sim.step().pos_ned_m[2] == pytest.approx(centre_d + 1.0)            # 1 m down


def test_a_circle_from_a_mission_pauses_it():
    cmd, sim = fly_mission(inspection(3, alt=4.0))[1:]
    assert sim.run(60, until=lambda: cmd.mission.current == 2)
    assert cmd.circle().outcome is Outcome.ACCEPTED and cmd.nav is NavState.ORBIT
    assert cmd.mission.state == 4                              # MISSION_STATE_PAUSED
    sim.run(3.0)
    assert cmd.mission_start().outcome is Outcome.ACCEPTED and cmd.nav is NavState.MISSION


@pytest.mark.parametrize("leave", ["hold", "posctl", "land", "rtl"])
def test_leaving_the_circle_continues_from_the_reference_without_a_jump(leave):
    cmd, sim, _, _ = circling()
    sim.run(0.3 * T)
    last = sim.step()
    {"hold": cmd.hold, "posctl": lambda: cmd.set_mode(NavState.POSCTL), "land": cmd.land, "rtl": cmd.rtl}[leave]()
    assert cmd.nav is not NavState.ORBIT
    nxt = sim.step()
    dt = DT_US * 1e-6
    # one tick on: the position moves by the velocity (1 m/s: 2.5 mm), the velocity barely changes
    assert math.dist(nxt.pos_ned_m, last.pos_ned_m) < 1.5 * 1.0 * dt
    assert math.dist(nxt.vel_ned_m_s, last.vel_ned_m_s) < 0.05
    sim.run(0.5)
    acc = max(math.sqrt(sum(a * a for a in r.accel_ned_m_s2)) for _, r in sim.refs[-200:])
    assert acc <= cmd.params.get("MPC_ACC_HOR") + 1e-6                       # braked, not yanked


def test_failsafes_act_in_orbit_as_in_loiter():
    cmd, sim, _, _ = circling(COM_DL_LOSS_T=2.0, NAV_DLL_ACT=2)
    cmd.gcs_heartbeat(sim.t_us)
    sim.run(0.5)
    cmd.gcs_heartbeat(sim.t_us)                               # a GCS was connected...
    assert sim.run(5.0, until=lambda: cmd.nav is not NavState.ORBIT)   # the GCS went quiet
    assert cmd.nav is NavState.RTL and "link" in cmd.failsafe.lower()
    cmd, sim, _, _ = circling(GF_MAX_HOR_DIST=2.0, GF_ACTION=2)         # the circle leaves the fence
    assert sim.run(5.0, until=lambda: cmd.nav is not NavState.ORBIT)
    assert cmd.nav is NavState.LOITER and cmd.failsafe == "geofence breached"


def test_heartbeat_reports_posctl_orbit_and_do_set_mode_cannot_enter_it():
    assert px4_modes.of_nav(NavState.ORBIT) == ("POSCTL", "ORBIT")
    assert px4_modes.custom_mode("POSCTL", "ORBIT") == (3 << 16) | (1 << 24)
    assert px4_modes.decode(px4_modes.custom_mode(*px4_modes.of_nav(NavState.ORBIT))) == (3, 1)
    assert px4_modes.nav_state(3, 1) is None                 # PX4 enters Orbit by DO_ORBIT
    assert px4_modes.nav_state(3, 0) is NavState.POSCTL


def test_the_circle_verb_parses_and_refuses_bad_args():
    (c,) = parse_schedule("12:circle 3 18.85 1")
    assert (c.time_us, c.verb, c.args) == (12_000_000, "circle", (3.0, 18.85, 1.0))
    assert parse_schedule("5:circle")[0].args == ()
    with pytest.raises(ValueError, match="at most 3"):
        parse_schedule("5:circle 3 18.85 1 2")
    with pytest.raises(ValueError, match="numbers"):
        parse_schedule("5:circle three")
