"""u = u_eq - K (x_hat - x_ref) (seed 001 eq. 6.30): signs, limits and faults."""
import math

import pytest

from firmware_py.control.lqr_design import design_hover_lqr
from firmware_py.control.state_feedback import StateFeedback
from firmware_py.messages import Reference, StateEstimate
from firmware_py.model import DEFAULT_MODEL

GAINS = design_hover_lqr(DEFAULT_MODEL)
HOVER = DEFAULT_MODEL.hover_volts()
REF = Reference((0.0, 0.0, -2.0))


def est(pos=(0.0, 0.0, -2.0), vel=(0.0, 0.0, 0.0), euler=(0.0, 0.0, 0.0), rates=(0.0, 0.0, 0.0),
        time_us=0):
    return StateEstimate(time_us, pos, vel, euler, rates, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), None, True)


@pytest.fixture
def ctrl():
    return StateFeedback(GAINS, DEFAULT_MODEL, armed=True)


def test_at_the_reference_it_outputs_the_hover_volts(ctrl):
    out = ctrl.update(est(), REF)
    assert out.volts_v == pytest.approx(HOVER)
    assert not out.saturated and not out.nonfinite


def test_north_of_the_reference_it_pitches_up_to_go_back_south(ctrl):
    v1, v2, v3, v4 = ctrl.update(est(pos=(0.3, 0.0, -2.0)), REF).volts_v
    assert v1 > v3                      # M_y = (F1 - F3) d > 0: nose up, U' = -g theta < 0
    assert v2 == pytest.approx(v4)


def test_east_of_the_reference_it_rolls_left(ctrl):
    v1, v2, v3, v4 = ctrl.update(est(pos=(0.0, 0.3, -2.0)), REF).volts_v
    assert v2 > v4                      # M_x = (F4 - F2) d < 0: roll left, V' = g phi < 0
    assert v1 == pytest.approx(v3)


def test_below_the_reference_it_adds_thrust_on_every_motor(ctrl):
    volts = ctrl.update(est(pos=(0.0, 0.0, -1.8)), REF).volts_v     # NED: 20 cm too low
    assert all(v > h for v, h in zip(volts, HOVER))


def test_yaw_error_is_corrected_with_the_reaction_torque(ctrl):
    v1, v2, v3, v4 = ctrl.update(est(euler=(0.0, 0.0, 0.2)), REF).volts_v
    assert v1 + v3 > v2 + v4            # M_z = (F2 + F4 - F1 - F3) K_MF < 0


def test_yaw_error_is_wrapped(ctrl):
    a = ctrl.update(est(euler=(0.0, 0.0, math.radians(179.0))),
                    Reference((0.0, 0.0, -2.0), yaw_rad=math.radians(-179.0))).volts_v
    b = ctrl.update(est(euler=(0.0, 0.0, math.radians(-1.0))),
                    Reference((0.0, 0.0, -2.0), yaw_rad=math.radians(1.0))).volts_v
    assert a == pytest.approx(b, abs=1e-9)   # -2 deg both times, not +358


def test_position_error_is_taken_in_the_heading_frame(ctrl):
    # facing east, 30 cm north of the reference: the way back is to the vehicle's right
    v1, v2, v3, v4 = ctrl.update(est(pos=(0.3, 0.0, -2.0), euler=(0.0, 0.0, math.pi / 2)),
                                 Reference((0.0, 0.0, -2.0), yaw_rad=math.pi / 2)).volts_v
    assert v4 > v2                      # roll right
    assert v1 == pytest.approx(v3)


def test_a_far_waypoint_asks_no_more_than_the_error_limit(ctrl):
    lim = ctrl.max_pos_err_m
    far = ctrl.update(est(pos=(100.0, 0.0, -2.0)), REF).volts_v
    edge = ctrl.update(est(pos=(lim, 0.0, -2.0)), REF).volts_v
    assert far == pytest.approx(edge)
    diag = ctrl.update(est(pos=(60.0, 80.0, -2.0)), REF)     # direction kept: 0.6 N, 0.8 E
    assert ctrl.last_error[0] == pytest.approx(0.6 * lim) and ctrl.last_error[1] == pytest.approx(0.8 * lim)
    assert not diag.saturated
    high = ctrl.update(est(pos=(0.0, 0.0, -50.0)), REF)
    assert ctrl.last_error[2] == pytest.approx(-ctrl.max_alt_err_m)
    assert all(v < h for v, h in zip(high.volts_v, HOVER))


def test_cruise_speed_with_the_error_at_its_limit_stays_inside_the_inspection_spec(ctrl):
    vh, vz = ctrl.cruise_speeds()
    assert 0.5 < vh < 4.0 and 0.5 < vz < 4.0       # seed 000 eq. 5.25: 4 m/s


def test_acceleration_reference_is_fed_forward_as_tilt_and_collective(ctrl):
    v1, v2, v3, v4 = ctrl.update(est(), Reference((0.0, 0.0, -2.0), accel_ned_m_s2=(1.0, 0.0, 0.0))).volts_v
    assert v3 > v1                      # nose down to accelerate north
    up = ctrl.update(est(), Reference((0.0, 0.0, -2.0), accel_ned_m_s2=(0.0, 0.0, -1.0))).volts_v
    assert all(v > h for v, h in zip(up, HOVER))


def test_output_is_clamped_to_the_esc_range_and_flagged(ctrl):
    out = ctrl.update(est(euler=(1.0, 0.0, 0.0), rates=(100.0, 0.0, 0.0)), REF)
    assert out.saturated
    assert all(0.0 <= v <= 5.0 for v in out.volts_v)


@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_non_finite_estimate_gives_hover_volts_and_is_counted(ctrl, bad):
    out = ctrl.update(est(pos=(bad, 0.0, -2.0)), REF)
    assert out.nonfinite and out.volts_v == pytest.approx(HOVER)
    assert ctrl.fault_count == 1
    assert not ctrl.update(est(), REF).nonfinite


def test_disarmed_outputs_zero_volts():
    c = StateFeedback(GAINS, DEFAULT_MODEL)
    assert not c.armed
    assert c.update(est(pos=(0.0, 0.0, -1.0)), REF).volts_v == (0.0, 0.0, 0.0, 0.0)


def test_refuses_an_attitude_only_entry():
    from firmware_py.control.lqr_design import design_attitude_lqr
    entry, _ = design_attitude_lqr(DEFAULT_MODEL)
    with pytest.raises(ValueError):
        StateFeedback(entry, DEFAULT_MODEL)


def test_heading_error_is_limited(ctrl):
    big = ctrl.update(est(euler=(0.0, 0.0, 2.0)), REF).volts_v
    edge = ctrl.update(est(euler=(0.0, 0.0, ctrl.max_yaw_err_rad)), REF).volts_v
    assert big == pytest.approx(edge)
