"""OFFBOARD as a companion computer flies it: PX4's entry rule (setpoints streaming first), the
reference each setpoint kind becomes (consistent pos/vel, within the limits), the exit on loss."""
import math

import pytest

from firmware_py.navigation.modes import NavState, Outcome
from firmware_py.navigation.offboard import Setpoint
from tests.firmware_py.navigation.helpers import make


def stream(cmd, sim, seconds, **fields):
    """Send the same setpoint at 20 Hz for ``seconds`` while the vehicle flies."""
    for _ in range(round(seconds * 20)):
        cmd.offboard.receive(Setpoint(sim.t_us, **fields))
        sim.run(0.05)


def airborne(**params):
    cmd, sim = make(tau_s=0.1, **params)
    cmd.arm()
    cmd.takeoff(5.0)
    assert sim.run(30, until=lambda: cmd.nav is NavState.LOITER)
    return cmd, sim


def test_offboard_is_denied_until_setpoints_stream_and_after_they_stop():
    cmd, sim = airborne()
    assert cmd.set_mode(NavState.OFFBOARD).outcome is Outcome.DENIED
    assert "no setpoints within COM_OF_LOSS_T 1 s" in sim.texts[-1]
    cmd.offboard.receive(Setpoint(sim.t_us, pos_ned_m=(0.0, 0.0, -5.0)))
    sim.run(1.2)                                           # older than COM_OF_LOSS_T
    assert cmd.set_mode(NavState.OFFBOARD).outcome is Outcome.DENIED
    stream(cmd, sim, 0.2, pos_ned_m=(0.0, 0.0, -5.0))
    assert cmd.set_mode(NavState.OFFBOARD).outcome is Outcome.ACCEPTED and cmd.nav is NavState.OFFBOARD


def test_offboard_from_the_ground_lifts_off_to_the_position_setpoint_like_mavsdk_examples():
    cmd, sim = make(tau_s=0.1)
    cmd.arm()
    stream(cmd, sim, 0.1, pos_ned_m=(0.0, 0.0, 0.0), yaw_rad=0.0)
    assert cmd.set_mode(NavState.OFFBOARD).outcome is Outcome.ACCEPTED
    stream(cmd, sim, 12, pos_ned_m=(0.0, 0.0, -5.0), yaw_rad=0.0)
    assert sim.pos[2] == pytest.approx(-5.0, abs=0.05)
    stream(cmd, sim, 12, pos_ned_m=(5.0, 0.0, -5.0), yaw_rad=math.pi / 2)
    assert math.dist(sim.pos, (5.0, 0.0, -5.0)) < 0.05 and sim.yaw == pytest.approx(math.pi / 2, abs=0.02)
    vmax = cmd.params.get("MPC_XY_VEL_MAX")
    assert max(math.hypot(*r.vel_ned_m_s[:2]) for _, r in sim.refs) <= vmax


def test_a_velocity_setpoint_is_flown_with_the_position_integrated_from_it():
    cmd, sim = airborne()
    start = tuple(sim.pos)
    stream(cmd, sim, 0.1, vel_ned_m_s=(1.0, 0.0, 0.0))
    cmd.set_mode(NavState.OFFBOARD)
    stream(cmd, sim, 5, vel_ned_m_s=(1.0, 0.0, 0.0))
    t, ref = sim.refs[-1]
    assert ref.vel_ned_m_s == pytest.approx((1.0, 0.0, 0.0), abs=1e-3)
    assert ref.accel_ned_m_s2 == pytest.approx((0.0, 0.0, 0.0), abs=1e-3)
    assert ref.pos_ned_m[2] == pytest.approx(-5.0, abs=1e-6)              # vz 0: the altitude held
    # pos and vel agree: the position moves by the integral of the velocity, every tick
    for (t0, r0), (t1, r1) in zip(sim.refs[-400:], sim.refs[-399:]):
        assert (r1.pos_ned_m[0] - r0.pos_ned_m[0]) == pytest.approx(r1.vel_ned_m_s[0] * (t1 - t0), abs=1e-9)
    # the acceleration asked never exceeds MPC_ACC_HOR (no step to 1 m/s)
    assert max(abs(r.accel_ned_m_s2[0]) for _, r in sim.refs) <= cmd.params.get("MPC_ACC_HOR") + 1e-6
    assert sim.pos[0] - start[0] == pytest.approx(5.0 - 0.75, abs=0.3)     # 5 s at 1 m/s, less the lag


def test_velocity_is_clipped_to_the_limits_and_a_yaw_rate_turns_the_heading():
    cmd, sim = airborne()
    stream(cmd, sim, 0.1, vel_ned_m_s=(30.0, 0.0, 0.0), yaw_rate_rad_s=0.3)
    cmd.set_mode(NavState.OFFBOARD)
    yaw0 = sim.yaw
    stream(cmd, sim, 4, vel_ned_m_s=(30.0, 0.0, -10.0), yaw_rate_rad_s=0.3)
    ref = sim.refs[-1][1]
    assert math.hypot(*ref.vel_ned_m_s[:2]) <= cmd.params.get("MPC_XY_VEL_MAX")
    assert -ref.vel_ned_m_s[2] == pytest.approx(cmd.params.get("MPC_Z_VEL_MAX_UP"), abs=0.01)
    assert ref.yaw_rate_rad_s == pytest.approx(0.3, abs=0.01)
    assert sim.yaw - yaw0 == pytest.approx(0.3 * 4 - 0.3 * 0.5, abs=0.25)


def test_altitude_with_horizontal_velocity_holds_the_altitude_setpoint():
    cmd, sim = airborne()
    stream(cmd, sim, 0.1, pos_ned_m=(None, None, -8.0), vel_ned_m_s=(0.0, 1.0, None))
    cmd.set_mode(NavState.OFFBOARD)
    stream(cmd, sim, 8, pos_ned_m=(None, None, -8.0), vel_ned_m_s=(0.0, 1.0, None))
    assert sim.pos[2] == pytest.approx(-8.0, abs=0.05) and sim.refs[-1][1].vel_ned_m_s[1] == pytest.approx(1.0)


@pytest.mark.parametrize("action, nav", [(0, NavState.POSCTL), (5, NavState.LOITER), (4, NavState.LAND),
                                         (3, NavState.RTL), (2, NavState.POSCTL)])
def test_setpoints_stopping_for_com_of_loss_t_start_com_obl_rc_act(action, nav):
    cmd, sim = airborne(COM_OBL_RC_ACT=action)
    stream(cmd, sim, 0.5, vel_ned_m_s=(1.0, 0.0, 0.0))
    cmd.set_mode(NavState.OFFBOARD)
    stream(cmd, sim, 2, vel_ned_m_s=(1.0, 0.0, 0.0))
    sim.run(0.9)
    assert cmd.nav is NavState.OFFBOARD                   # still within COM_OF_LOSS_T (1 s)
    sim.run(0.2)
    assert cmd.nav is nav and "Offboard lost" in " ".join(sim.texts)
    if nav in (NavState.POSCTL, NavState.LOITER):        # it brakes from where it was, no jump back
        x = sim.pos[0]
        sim.run(5)
        assert 0.0 < sim.pos[0] - x < 1.0 and abs(sim.refs[-1][1].vel_ned_m_s[0]) < 0.01


def test_an_attitude_setpoint_is_held_where_the_law_can_and_denied_where_it_cannot():
    cmd, sim = airborne()
    stream(cmd, sim, 0.1, attitude_rad=(0.1, 0.0, 0.0))
    assert cmd.set_mode(NavState.OFFBOARD).outcome is Outcome.DENIED    # make(): the law cannot hold one
    cmd.offboard.attitude_capable = lambda: True
    assert cmd.set_mode(NavState.OFFBOARD).outcome is Outcome.ACCEPTED
    stream(cmd, sim, 1, attitude_rad=(0.1, 0.0, 0.0))
    assert sim.refs[-1][1].attitude_rad == (0.1, 0.0, 0.0)


def test_an_attitude_thrust_is_the_collective_scaled_by_mpc_thr_hover():
    cmd, sim = airborne()
    cmd.offboard.attitude_capable = lambda: True
    stream(cmd, sim, 0.1, attitude_rad=(0.0, 0.0, 0.0), thrust=0.6)
    assert cmd.set_mode(NavState.OFFBOARD).outcome is Outcome.ACCEPTED
    stream(cmd, sim, 0.5, attitude_rad=(0.0, 0.0, 0.0), thrust=0.6)
    weight = cmd.params.get("VEH_MASS") * 9.80665
    ref = sim.refs[-1][1]
    assert ref.thrust_n == pytest.approx(0.6 / 0.5 * weight) and ref.rates_frd_rad_s is None
    cmd.params.values["MPC_THR_HOVER"] = 0.6
    stream(cmd, sim, 0.5, attitude_rad=(0.0, 0.0, 0.0), thrust=0.6)
    assert sim.refs[-1][1].thrust_n == pytest.approx(weight)
    stream(cmd, sim, 0.5, attitude_rad=(0.0, 0.0, 0.0))            # thrust ignored: altitude held
    assert sim.refs[-1][1].thrust_n is None


def test_body_rates_are_carried_and_the_held_attitude_follows_the_vehicle():
    cmd, sim = airborne()
    cmd.offboard.attitude_capable = lambda: True
    fields = dict(attitude_rad=(0.0, 0.0, 0.0), thrust=0.5, rates_frd_rad_s=(0.0, 0.0, 0.5))
    stream(cmd, sim, 0.1, **fields)
    assert cmd.set_mode(NavState.OFFBOARD).outcome is Outcome.ACCEPTED
    sim.yaw = 0.3                      # the vehicle turned: the attitude asked is the vehicle's
    stream(cmd, sim, 0.5, **fields)
    ref = sim.refs[-1][1]
    assert ref.rates_frd_rad_s == (0.0, 0.0, 0.5)
    assert ref.attitude_rad == (0.0, 0.0, 0.3)
    sim.pos[2] = -7.0                  # open-loop thrust: the vertical reference follows the vehicle
    stream(cmd, sim, 0.1, **fields)
    assert sim.refs[-1][1].pos_ned_m[2] == pytest.approx(-7.0, abs=1e-9)
