"""ISMC cascade of seed 000 (eq. 5.82-5.95) in NED: signs, integrators, limits and faults."""
import math

import pytest

from firmware_py.control.common import sat, sgn
from firmware_py.control.ismc import Ismc
from firmware_py.messages import Reference, StateEstimate
from firmware_py.model import DEFAULT_MODEL
from quadsitl_common.rotations import wrap_pi
from tests.firmware_py.control.estimates import REF, est

HOVER = DEFAULT_MODEL.hover_volts()
WEIGHT_N = DEFAULT_MODEL.mass_kg * DEFAULT_MODEL.g


@pytest.fixture
def ctrl():
    return Ismc(DEFAULT_MODEL, armed=True)


def run(ctrl, e, ref=REF, ticks=400, dt_us=2500):
    out = None
    for k in range(ticks):
        out = ctrl.update(StateEstimate(e.time_us + k * dt_us, e.pos_ned_m, e.vel_ned_m_s, e.euler_rad,
                                        e.rates_frd_rad_s, e.vel_body_m_s, e.accel_ned_m_s2, None, True),
                          ref)
    return out


def test_switching_functions():
    assert (sgn(-2.0), sgn(0.0), sgn(3.0)) == (-1, 0, 1)
    assert (sat(-5.0), sat(0.25), sat(7.0)) == (-1.0, 0.25, 1.0)
    assert wrap_pi(math.radians(358.0)) == pytest.approx(math.radians(-2.0))
    with pytest.raises(ValueError):
        Ismc(DEFAULT_MODEL, switching="sigmoid")


def test_at_the_reference_it_outputs_the_hover_volts(ctrl):
    out = ctrl.update(est(), REF)
    assert out.volts_v == pytest.approx(HOVER, abs=1e-9)
    assert ctrl.thrust_n == pytest.approx(WEIGHT_N)


def test_below_the_reference_thrust_exceeds_the_weight_ned_sign(ctrl):
    ctrl.update(est(pos=(0.0, 0.0, -1.8)), REF)            # 20 cm low (D is down)
    assert ctrl.thrust_n > WEIGHT_N
    ctrl.reset()
    ctrl.update(est(pos=(0.0, 0.0, -2.2)), REF)            # 20 cm high
    assert ctrl.thrust_n < WEIGHT_N
    ctrl.reset()
    ctrl.update(est(vel=(0.0, 0.0, 0.5)), REF)             # sinking
    assert ctrl.thrust_n > WEIGHT_N


def test_reference_north_asks_nose_down_and_east_asks_roll_right(ctrl):
    ctrl.update(est(), Reference((0.5, 0.0, -2.0)))
    phi_d, theta_d, _ = ctrl.desired_euler
    assert theta_d < 0.0 and phi_d == pytest.approx(0.0)
    ctrl.reset()
    ctrl.update(est(), Reference((0.0, 0.5, -2.0)))
    phi_d, theta_d, _ = ctrl.desired_euler
    assert phi_d > 0.0 and theta_d == pytest.approx(0.0, abs=1e-12)


def test_desired_attitude_is_rotated_by_yaw(ctrl):
    # facing east, reference to the north = to the vehicle's left: roll left, no pitch
    ctrl.update(est(euler=(0.0, 0.0, math.pi / 2)), Reference((0.5, 0.0, -2.0), yaw_rad=math.pi / 2))
    phi_d, theta_d, _ = ctrl.desired_euler
    assert phi_d < 0.0 and theta_d == pytest.approx(0.0, abs=1e-9)


def test_pitch_error_gives_the_pitch_torque_of_eq_3_46(ctrl):
    v1, v2, v3, v4 = ctrl.update(est(euler=(0.0, 0.1, 0.0)), REF).volts_v    # nose too high
    assert ctrl.torque_nm[1] < 0.0 and v3 > v1 and v2 == pytest.approx(v4)
    ctrl.reset()
    v1, v2, v3, v4 = ctrl.update(est(euler=(0.1, 0.0, 0.0)), REF).volts_v    # right wing low
    assert ctrl.torque_nm[0] < 0.0 and v2 > v4
    ctrl.reset()
    v1, v2, v3, v4 = ctrl.update(est(euler=(0.0, 0.0, 0.05)), REF).volts_v   # yawed right
    assert ctrl.torque_nm[2] < 0.0 and v1 + v3 > v2 + v4


def test_tilt_is_limited(ctrl):
    ctrl.update(est(), Reference((50.0, 50.0, -2.0), accel_ned_m_s2=(30.0, 30.0, 0.0)))
    phi_d, theta_d, _ = ctrl.desired_euler
    tilt = math.acos(math.cos(phi_d) * math.cos(theta_d))
    assert tilt == pytest.approx(ctrl.tilt.max_tilt_rad, rel=1e-6)


def test_integrators_grow_with_a_steady_error_and_are_clamped(ctrl):
    run(ctrl, est(pos=(0.2, 0.0, -2.0)), ticks=400)          # 1 s at 400 Hz
    assert ctrl.int_pos[0] == pytest.approx(0.2, rel=1e-6)    # int(e) = 0.2 m x 1 s
    run(ctrl, est(pos=(0.2, 0.0, -2.0), time_us=1_000_000), ticks=40000)
    assert ctrl.int_pos[0] == pytest.approx(ctrl.pos.int_limit)
    assert max(abs(v) for v in ctrl.int_att) <= ctrl.att.int_limit


def test_integrators_reset_while_disarmed(ctrl):
    run(ctrl, est(pos=(0.2, -0.1, -1.9), euler=(0.05, 0.0, 0.05)))
    assert all(v != 0.0 for v in ctrl.int_pos) and all(v != 0.0 for v in ctrl.int_att)
    ctrl.armed = False
    assert ctrl.int_pos == [0.0, 0.0, 0.0] and ctrl.int_att == [0.0, 0.0, 0.0]
    out = run(ctrl, est(pos=(0.2, -0.1, -1.9)), ticks=10)
    assert out.volts_v == (0.0, 0.0, 0.0, 0.0)
    assert ctrl.int_pos == [0.0, 0.0, 0.0]
    ctrl.armed = True
    ctrl.update(est(pos=(0.2, -0.1, -1.9)), REF)
    assert abs(ctrl.int_pos[0]) <= 0.2 * ctrl.clock.nominal_s + 1e-12     # one tick's worth


def test_explicit_reset_zeroes_the_integrators(ctrl):
    run(ctrl, est(pos=(0.2, 0.0, -2.0)))
    ctrl.reset()
    assert ctrl.int_pos == [0.0, 0.0, 0.0] and ctrl.int_att == [0.0, 0.0, 0.0]


def test_no_integration_outside_the_error_limit(ctrl):
    run(ctrl, est(pos=(20.0, 0.0, -2.0)))                     # far waypoint: cruise, no wind-up
    assert ctrl.int_pos[0] == 0.0 and ctrl.int_pos[1] == 0.0


def test_repeated_timestamp_does_not_integrate(ctrl):
    e = est(pos=(0.2, 0.0, -2.0), time_us=5000)
    ctrl.update(e, REF)
    first = ctrl.int_pos[0]
    for _ in range(10):
        ctrl.update(e, REF)
    assert ctrl.int_pos[0] == first


@pytest.mark.parametrize("field", ["pos", "euler", "rates"])
def test_non_finite_input_gives_hover_volts_flagged_and_leaves_state_alone(ctrl, field):
    run(ctrl, est(pos=(0.2, 0.0, -2.0)), ticks=40)
    before = list(ctrl.int_pos)
    bad = {field: (math.nan, 0.0, 0.0) if field != "pos" else (math.nan, 0.0, -2.0)}
    out = ctrl.update(est(time_us=10**6, **bad), REF)
    assert out.nonfinite and out.volts_v == pytest.approx(HOVER)
    assert ctrl.fault_count == 1 and ctrl.int_pos == before
    assert not ctrl.update(est(time_us=10**6 + 2500), REF).nonfinite


def test_non_finite_reference_is_caught(ctrl):
    out = ctrl.update(est(), Reference((0.0, 0.0, -2.0), yaw_rad=math.inf))
    assert out.nonfinite and ctrl.fault_count == 1


@pytest.mark.parametrize("switching", ["sgn", "sat", "tanh"])
def test_every_switching_function_gives_bounded_volts(switching):
    c = Ismc(DEFAULT_MODEL, switching=switching, armed=True)
    out = c.update(est(pos=(0.3, -0.2, -1.5), euler=(0.2, -0.1, 1.0), rates=(1.0, -1.0, 0.5)), REF)
    assert all(0.0 <= v <= 5.0 for v in out.volts_v) and not out.nonfinite


def test_filtered_desired_rate_follows_a_moving_desired_angle():
    c = Ismc(DEFAULT_MODEL, desired_rates="filtered", armed=True)
    # a reference moving north at constant acceleration-free speed makes theta_d constant;
    # a step in position makes theta_d jump, whose filtered derivative then decays
    c.update(est(time_us=0), REF)
    c.update(est(time_us=2500), Reference((0.3, 0.0, -2.0)))
    rate = c.rate_filter.rate[1]
    assert rate < 0.0                      # theta_d went negative
    for k in range(2, 200):
        c.update(est(time_us=2500 * k), Reference((0.3, 0.0, -2.0)))
    assert abs(c.rate_filter.rate[1]) < 0.01 * abs(rate)


def test_yaw_error_is_limited_and_not_integrated_outside_the_limit(ctrl):
    big = run(ctrl, est(euler=(0.0, 0.0, 1.5)), ticks=40)
    assert ctrl.int_att[2] == 0.0
    torque_big = ctrl.torque_nm[2]
    ctrl.reset()
    run(ctrl, est(euler=(0.0, 0.0, ctrl.limits.max_yaw_err_rad)), ticks=1)
    assert ctrl.torque_nm[2] == pytest.approx(torque_big)
    assert not big.saturated
