"""A joystick flying the commander (perfect-tracking vehicle): POSCTL and ALTCTL by stick, arming
by stick, the RC-loss failsafe, the stick maths as PX4's."""
import math

import pytest

from quadsitl_common.rotations import wrap_pi

from firmware_py.navigation.manual import Sticks, expo_deadzone, stick_setpoint
from firmware_py.navigation.modes import NavState, Outcome
from tests.firmware_py.navigation.helpers import NAV_EVERY, FakeParams, airborne, make, speed

CENTRE = Sticks(0.0, 0.0, 0.5, 0.0)
ARM = Sticks(0.0, 0.0, 0.0, 1.0)            # throttle low, yaw right
DISARM = Sticks(0.0, 0.0, 0.0, -1.0)
FORWARD = Sticks(1.0, 0.0, 0.5, 0.0)


def joystick(cmd, sim, seconds, sticks, until=None):
    """Fly ``seconds`` with ``sticks`` sent at 50 Hz (a MANUAL_CONTROL every 20 ms)."""
    for i in range(round(seconds / 0.0025)):
        if i % NAV_EVERY == 0 and sticks is not None:
            cmd.manual_control(sticks, sim.t_us)
        sim.step()
        if until is not None and until():
            return True
    return False


def posctl(alt_m=5.0, **params):
    cmd, sim = airborne(alt_m, **params)
    joystick(cmd, sim, 0.2, CENTRE)
    assert cmd.set_mode(NavState.POSCTL).outcome is Outcome.ACCEPTED
    joystick(cmd, sim, 1.0, CENTRE)
    return cmd, sim


# ---------------------------------------------------------------------------------------- maths
def test_expo_deadzone_is_px4s():
    assert expo_deadzone(0.05, 0.6, 0.1) == 0.0
    assert expo_deadzone(1.0, 0.6, 0.1) == pytest.approx(1.0)
    assert expo_deadzone(-2.0, 0.6, 0.1) == pytest.approx(-1.0)            # clamped
    x = (0.55 - 0.1) / 0.9
    assert expo_deadzone(0.55, 0.6, 0.1) == pytest.approx(0.4 * x + 0.6 * x ** 3)


def test_sticks_are_in_the_heading_frame_and_scaled_by_the_px4_limits():
    p = FakeParams()
    vel, rate = stick_setpoint(Sticks(1.0, 0.0, 1.0, 1.0), math.radians(90.0), p)
    assert vel == pytest.approx((0.0, p.get("MPC_XY_VEL_MAX"), -p.get("MPC_Z_VEL_MAX_UP")), abs=1e-9)
    assert rate == pytest.approx(math.radians(p.get("MC_YAWRATE_MAX")))
    vel, _ = stick_setpoint(Sticks(0.0, 1.0, 0.0, 0.0), 0.0, p)             # right, full down
    assert vel == pytest.approx((0.0, p.get("MPC_XY_VEL_MAX"), p.get("MPC_Z_VEL_MAX_DN")), abs=1e-9)
    vel, _ = stick_setpoint(Sticks(1.0, 1.0, 0.5, 0.0), 0.0, p)             # diagonal: not faster
    assert math.hypot(vel[0], vel[1]) == pytest.approx(p.get("MPC_XY_VEL_MAX"))
    vel, _ = stick_setpoint(Sticks(1.0, 0.0, 0.5, 0.0), 0.0, FakeParams(MPC_VEL_MANUAL=2.0))
    assert vel[0] == pytest.approx(2.0)


# ---------------------------------------------------------------------------------------- POSCTL
def test_forward_stick_flies_north_at_the_speed_limit_then_centred_it_brakes_and_holds():
    cmd, sim = posctl()
    n0 = sim.pos[0]
    joystick(cmd, sim, 3.0, FORWARD)
    vmax = cmd.params.get("MPC_XY_VEL_MAX")
    top = max(speed(r.vel_ned_m_s) for _, r in sim.refs[-400:])
    assert 0.85 * vmax < top <= vmax + 1e-6
    assert sim.pos[0] - n0 > 5.0 and abs(sim.pos[1]) < 0.05      # 1.8 s at MPC_ACC_HOR, then 0.9 vmax
    stick_off = sim.pos[0]
    joystick(cmd, sim, 4.0, CENTRE)
    acc = cmd.params.get("MPC_ACC_HOR")
    # braked at once at MPC_ACC_HOR (and behind the reference's 0.5 s smoothing): no run-away target
    assert sim.pos[0] - stick_off < top ** 2 / (2 * acc) + 0.5 * top + 0.3
    held = tuple(sim.pos)
    joystick(cmd, sim, 3.0, CENTRE)
    assert math.dist(held, sim.pos) < 0.02 and cmd.nav is NavState.POSCTL
    assert abs(sim.pos[2] + 5.0) < 0.05                                 # altitude held throughout


def test_forward_is_where_the_vehicle_faces():
    cmd, sim = posctl()
    assert cmd.condition_yaw(90.0, 0.0, 1.0, 0.0).outcome is Outcome.ACCEPTED
    joystick(cmd, sim, 4.0, CENTRE)
    e0, n0 = sim.pos[1], sim.pos[0]
    joystick(cmd, sim, 2.0, FORWARD)
    assert sim.pos[1] - e0 > 2.0 and abs(sim.pos[0] - n0) < 0.1


def test_throttle_climbs_and_descends_within_the_limits_never_below_home():
    cmd, sim = posctl()
    d0 = sim.pos[2]
    joystick(cmd, sim, 2.0, Sticks(0.0, 0.0, 1.0, 0.0))
    assert d0 - sim.pos[2] > 1.5
    assert max(-r.vel_ned_m_s[2] for _, r in sim.refs[-800:]) <= cmd.params.get("MPC_Z_VEL_MAX_UP") + 1e-6
    joystick(cmd, sim, 15.0, Sticks(0.0, 0.0, 0.0, 0.0))
    assert max(r.vel_ned_m_s[2] for _, r in sim.refs[-6000:]) <= cmd.params.get("MPC_Z_VEL_MAX_DN") + 1e-6
    assert cmd.ref.target_ned[2] <= cmd.home_ned[2] + 1e-9 and cmd.armed   # stops at home height


def test_yaw_stick_turns_at_mc_yawrate_max_and_stops_when_centred():
    cmd, sim = posctl()
    y0 = sim.yaw
    joystick(cmd, sim, 3.0, Sticks(0.0, 0.0, 0.5, 1.0))
    rate = max(r.yaw_rate_rad_s for _, r in sim.refs[-400:])
    assert rate == pytest.approx(math.radians(cmd.params.get("MC_YAWRATE_MAX")), rel=0.05)
    released = sim.yaw
    joystick(cmd, sim, 2.0, CENTRE)
    stopped = sim.yaw
    joystick(cmd, sim, 2.0, CENTRE)
    # braking at the yaw reference's 60 deg/s^2 behind its 0.5 s smoothing: about 60 deg, then still
    assert abs(math.degrees(wrap_pi(stopped - released))) < 70.0 and abs(math.degrees(wrap_pi(sim.yaw - stopped))) < 1.0
    assert abs(math.degrees(wrap_pi(sim.yaw - y0))) > 90.0


def test_sticks_inside_the_deadzone_hold_the_position():
    cmd, sim = posctl()
    held = tuple(sim.pos)
    joystick(cmd, sim, 3.0, Sticks(0.08, -0.08, 0.54, 0.05))
    assert math.dist(held, sim.pos) < 0.01


# ---------------------------------------------------------------------------------------- arming by stick
def test_first_joystick_input_selects_position_mode_and_the_stick_gesture_arms_after_the_hysteresis():
    cmd, sim = make()
    joystick(cmd, sim, 0.1, CENTRE)
    assert cmd.mode is NavState.POSCTL                  # PX4: joystick and no mode change yet
    joystick(cmd, sim, 0.8, ARM)
    assert not cmd.armed                                # COM_RC_ARM_HYST 1 s
    assert joystick(cmd, sim, 0.5, ARM, until=lambda: cmd.armed)
    assert "Armed" in sim.texts
    joystick(cmd, sim, 0.3, CENTRE)
    assert joystick(cmd, sim, 1.5, DISARM, until=lambda: not cmd.armed)
    assert "Disarmed" in sim.texts


def test_stick_arming_needs_a_manual_mode_and_passes_the_prearm_checks():
    cmd, sim = make()
    joystick(cmd, sim, 0.1, CENTRE)
    cmd.set_mode(NavState.LOITER)                       # Hold chosen on the ground
    joystick(cmd, sim, 1.5, ARM)
    assert not cmd.armed and "Not arming! Switch to a manual mode first" in sim.texts
    cmd.set_mode(NavState.POSCTL)
    cmd.controller_problem = lambda: "Preflight Fail: gain table unstable"
    joystick(cmd, sim, 0.1, CENTRE)
    joystick(cmd, sim, 1.5, ARM)
    assert not cmd.armed and "Preflight Fail: gain table unstable" in sim.texts


def test_disarm_gesture_does_nothing_in_the_air():
    cmd, sim = posctl()
    joystick(cmd, sim, 2.0, Sticks(0.0, 0.0, 0.0, -1.0))
    assert cmd.armed and cmd.flying


# ---------------------------------------------------------------------------------------- RC loss
def test_rc_loss_in_posctl_returns_and_regaining_it_is_said_the_return_goes_on():
    cmd, sim = posctl()
    joystick(cmd, sim, 0.4, None)
    assert cmd.nav is NavState.POSCTL                   # COM_RC_LOSS_T 0.5 s
    assert joystick(cmd, sim, 0.2, None, until=lambda: cmd.nav is NavState.RTL)
    assert "Failsafe: manual control lost, returning to launch" in sim.texts
    assert cmd.failsafe == "manual control lost"
    joystick(cmd, sim, 1.0, FORWARD)
    assert any(t.startswith("Manual control regained after") for t in sim.texts)
    assert cmd.nav is NavState.RTL and cmd.failsafe is None        # PX4: until a mode change
    assert cmd.set_mode(NavState.POSCTL).outcome is Outcome.ACCEPTED


@pytest.mark.parametrize("action, nav", [(1, NavState.LOITER), (3, NavState.LAND), (0, NavState.POSCTL)])
def test_nav_rcl_act_chooses_the_action(action, nav):
    cmd, sim = posctl(NAV_RCL_ACT=action)
    joystick(cmd, sim, 1.0, None)
    assert cmd.nav is nav


def test_com_rcl_except_exempts_hold_and_a_loss_on_the_ground_is_no_failsafe_later():
    cmd, sim = airborne(5.0, COM_RCL_EXCEPT=2)
    joystick(cmd, sim, 0.5, CENTRE)
    joystick(cmd, sim, 1.0, None)                        # lost in AUTO.LOITER: exempt
    assert cmd.nav is NavState.LOITER and cmd.failsafe is None
    cmd2, sim2 = make()
    joystick(cmd2, sim2, 0.2, CENTRE)
    joystick(cmd2, sim2, 1.0, None)                      # lost on the ground: said, nothing done
    assert "Manual control lost" in sim2.texts
    cmd2.arm()
    cmd2.takeoff(3.0)
    assert sim2.run(30, until=lambda: cmd2.nav is not NavState.TAKEOFF)
    assert cmd2.nav is NavState.POSCTL and cmd2.failsafe is None


def test_no_joystick_ever_no_rc_loss():
    cmd, sim = airborne(5.0)
    cmd.set_mode(NavState.POSCTL)
    sim.run(5.0)
    assert cmd.nav is NavState.POSCTL and cmd.failsafe is None


# ---------------------------------------------------------------------------------------- ALTCTL
def test_altctl_by_stick_is_refused_with_the_reason_where_the_law_cannot_hold_an_attitude():
    cmd, sim = posctl()
    r = cmd.set_mode(NavState.ALTCTL)
    assert r.outcome is Outcome.DENIED and "cannot hold an attitude" in r.reason
    assert cmd.nav is NavState.POSCTL


def test_altctl_needs_a_joystick():
    cmd, sim = airborne(5.0)
    cmd.attitude_capable = lambda: True
    r = cmd.set_mode(NavState.ALTCTL)
    assert r.outcome is Outcome.DENIED and "no manual control" in r.reason


def test_altctl_sticks_tilt_up_to_the_hold_limit_and_throttle_moves_the_altitude():
    cmd, sim = posctl()
    cmd.attitude_capable = lambda: True
    assert cmd.set_mode(NavState.ALTCTL).outcome is Outcome.ACCEPTED and cmd.nav is NavState.ALTCTL
    joystick(cmd, sim, 0.5, CENTRE)
    assert sim.refs[-1][1].attitude_rad[:2] == pytest.approx((0.0, 0.0))
    joystick(cmd, sim, 0.5, Sticks(1.0, -1.0, 0.5, 0.0))
    roll, pitch, _ = sim.refs[-1][1].attitude_rad
    assert math.hypot(roll, pitch) == pytest.approx(math.radians(30.0))     # MPC_MAN_TILT_MAX 35 -> 30
    assert pitch < 0.0 and roll < 0.0                                        # nose down, left side down
    d0 = cmd.ref.target_ned[2]
    joystick(cmd, sim, 1.0, Sticks(0.0, 0.0, 1.0, 0.0))
    assert cmd.ref.target_ned[2] < d0 - 1.0
    joystick(cmd, sim, 1.0, None)
    assert cmd.nav is NavState.RTL                                           # RC loss in ALTCTL too


def test_com_rcl_except_bits_are_px4s():
    from firmware_py.navigation.manual import RCL_EXCEPT_BITS
    assert RCL_EXCEPT_BITS == {NavState.MISSION: 1, NavState.LOITER: 2, NavState.TAKEOFF: 2, NavState.OFFBOARD: 4}
