"""Seed 000's linear cascades (sec. 5.1.4-5.1.6) on the unit bench and flying the real plant."""
import math

import numpy as np
import pytest

from firmware_py.control.design.seed000 import KINDS, design_cascade
from firmware_py.control.linear_cascade import LinearCascade
from firmware_py.messages import Reference
from firmware_py.model import DEFAULT_MODEL
from sitl_plant.environment.wind import Wind, parse_steps
from sitl_plant.plant import InitialState, Plant
from tests.firmware_py.control.estimates import REF, est

from .closed_loop import fly, hold, overshoot_fraction, schedule

HOVER = DEFAULT_MODEL.hover_volts()
WEIGHT_N = DEFAULT_MODEL.mass_kg * DEFAULT_MODEL.g
HOVER_NED = (0.0, 0.0, -2.0)
DRAG = 0.10                                       # savs linear drag, N s/m


def make(kind="pd", **kw):
    return LinearCascade(DEFAULT_MODEL, design_cascade(kind), **kw)


def hover_plant(pos=HOVER_NED, **kw):
    return Plant("savs", sensor_noise=False, motor_lag=True, initial=InitialState(pos_ned_m=pos), **kw)


@pytest.mark.parametrize("kind", KINDS)
def test_at_the_reference_it_outputs_the_hover_volts(kind):
    c = make(kind, armed=True)
    assert c.update(est(), REF).volts_v == pytest.approx(HOVER, abs=1e-9)
    assert c.thrust_n == pytest.approx(WEIGHT_N)


@pytest.mark.parametrize("kind", KINDS)
def test_signs_in_ned(kind):
    c = make(kind, armed=True)
    c.update(est(pos=(0.0, 0.0, -1.8)), REF)                  # 20 cm low (D is down)
    assert c.thrust_n > WEIGHT_N
    c.reset()
    c.update(est(), Reference((0.5, 0.0, -2.0)))              # north: nose down
    assert c.desired_euler[1] < 0.0 and c.desired_euler[0] == pytest.approx(0.0)
    c.reset()
    c.update(est(), Reference((0.0, 0.5, -2.0)))              # east: roll right
    assert c.desired_euler[0] > 0.0
    c.reset()
    c.update(est(euler=(0.0, 0.1, 0.0)), REF)                 # nose too high: pitch down torque
    assert c.torque_nm[1] < 0.0
    c.reset()
    c.update(est(euler=(0.0, 0.0, 0.05)), REF)                # yawed right: yaw left torque
    assert c.torque_nm[2] < 0.0


def test_desired_attitude_is_rotated_by_yaw():
    c = make(armed=True)
    c.update(est(euler=(0.0, 0.0, math.pi / 2)), Reference((0.5, 0.0, -2.0), yaw_rad=math.pi / 2))
    phi_d, theta_d, _ = c.desired_euler
    assert phi_d < 0.0 and theta_d == pytest.approx(0.0, abs=1e-9)


def test_pd_outer_loop_is_k_times_error_plus_rate():
    """v = K z e + K (r' - y'), the seed's 0.8 (s + 0.57) (eq. 5.39), through the exact tilt."""
    c = make("pd", armed=True)
    pos = design_cascade("pd").position
    k, z = pos.gain, pos.zeros[0]
    c.update(est(vel=(-0.2, 0.0, 0.0)), Reference((0.3, 0.0, -2.0)))
    v = k * z * 0.3 + k * 0.2
    assert c.desired_euler[1] == pytest.approx(math.atan2(-v, DEFAULT_MODEL.g), rel=1e-9)


def test_tracking_adds_the_reference_acceleration_and_drag():
    plain, track = make(armed=True), make(tracking=True, drag_n_s_m=DRAG, armed=True)
    ref = Reference((0.0, 0.0, -2.0), (1.0, 0.0, 0.0), (0.5, 0.0, 0.0))
    e = est(vel=(1.0, 0.0, 0.0))
    plain.update(e, ref)
    track.update(e, ref)
    v_plain = -math.tan(plain.desired_euler[1]) * DEFAULT_MODEL.g
    v_track = -math.tan(track.desired_euler[1]) * DEFAULT_MODEL.g
    assert v_track - v_plain == pytest.approx(0.5 + DRAG / DEFAULT_MODEL.mass_kg * 1.0, rel=1e-9)


def test_disarmed_gives_zero_volts_and_resets():
    c = make("pid", armed=True)
    for k in range(100):
        c.update(est(pos=(0.2, 0.0, -2.0), time_us=2500 * k), REF)
    assert c.pos[0].x_int != 0.0
    c.armed = False
    assert c.pos[0].x_int == 0.0 and c.pos[0].x == [0.0]
    assert c.update(est(pos=(0.2, 0.0, -2.0)), REF).volts_v == (0.0, 0.0, 0.0, 0.0)


@pytest.mark.parametrize("field", ["pos", "euler", "rates"])
def test_non_finite_input_gives_hover_volts_flagged(field):
    c = make("pid", observer_rad_s=1.5, armed=True)
    for k in range(40):
        c.update(est(pos=(0.2, 0.0, -2.0), time_us=2500 * k), REF)
    before = c.pos[0].x_int
    bad = {field: (math.nan, 0.0, 0.0) if field != "pos" else (math.nan, 0.0, -2.0)}
    out = c.update(est(time_us=10**6, **bad), REF)
    assert out.nonfinite and out.volts_v == pytest.approx(HOVER) and c.fault_count == 1
    assert c.pos[0].x_int == before
    assert not c.update(est(time_us=10**6 + 2500), REF).nonfinite
    assert c.update(est(), Reference((0.0, 0.0, -2.0), yaw_rad=math.inf)).nonfinite


def test_integrator_is_bounded_and_held_outside_the_error_limit():
    c = make("pid", armed=True)
    for k in range(40000):                                    # 100 s of a 0.5 m error
        c.update(est(pos=(0.5, 0.0, -2.0), time_us=2500 * k), REF)
    assert abs(c.pos[0].integral_output) == pytest.approx(2.0)
    c.reset()
    for k in range(400):
        c.update(est(pos=(20.0, 0.0, -2.0), time_us=2500 * k), REF)
    assert c.pos[0].x_int == 0.0


@pytest.mark.parametrize("kind", KINDS)
def test_hover_holds_and_a_one_metre_step_settles(kind):
    """The plant starts in the air with its rotors still: a dip of a few cm first."""
    tr = fly(make(kind), schedule((0.0, HOVER_NED), (12.0, (1.0, 0.0, -3.0))), 40.0,
             plant=hover_plant())
    assert np.abs(tr.pos[tr.window(0.0, 12.0)] - HOVER_NED).max() < 0.25
    assert np.abs(tr.pos[tr.window(10.0, 12.0)] - HOVER_NED).max() < 0.02
    assert np.linalg.norm(tr.pos[-1] - (1.0, 0.0, -3.0)) < 0.05
    assert np.degrees(np.abs(tr.euler[:, :2]).max()) < 10.0 and not tr.saturated.any()
    if kind in ("pd", "lead"):                # designed for 10 %; the PIDs' zeros overshoot more
        assert overshoot_fraction(tr.pos[tr.window(12.0), 0], 0.0, 1.0) <= 0.10


def fly_disturbed(ctrl):
    """Seed 000's disturbance: a 0.5 m/s^2 step in x, 1 s after the start."""
    wind = Wind(disturbance_steps=parse_steps("1:0.5,0,0", "d"))
    return fly(ctrl, hold(HOVER_NED), 30.0, plant=hover_plant(wind=wind))


def test_pd_keeps_the_seeds_offset_under_a_constant_disturbance_and_the_observer_removes_it():
    pd = design_cascade("pd").position
    tr = fly_disturbed(make("pd", drag_n_s_m=DRAG))
    offset = tr.pos[tr.window(20.0), 0].mean()
    assert offset == pytest.approx(0.5 / (pd.gain * pd.zeros[0]), rel=0.05)    # 1.1 m (seed: 1.09)
    ctrl = make("pd", observer_rad_s=1.5, drag_n_s_m=DRAG)
    tr = fly_disturbed(ctrl)
    assert abs(tr.pos[tr.window(20.0), 0].mean()) < 0.01
    assert ctrl.disturbance_m_s2[0] == pytest.approx(0.5, abs=0.01)


def circle_ref(radius_m=3.0, period_s=18.85):
    w = 2 * math.pi / period_s

    def ref(t):
        c, s = math.cos(w * t), math.sin(w * t)
        return Reference((radius_m * c, radius_m * s, -2.0), (-radius_m * w * s, radius_m * w * c, 0.0),
                         (-radius_m * w * w * c, -radius_m * w * w * s, 0.0))
    return ref


@pytest.mark.parametrize("kind", ["pd", "lead"])
def test_tracking_lowers_the_error_on_the_seeds_circle(kind):
    ref = circle_ref()
    amps = []
    for tracking in (False, True):
        tr = fly(make(kind, tracking=tracking, drag_n_s_m=DRAG), ref, 40.0,
                 plant=hover_plant(pos=(3.0, 0.0, -2.0)))
        w = tr.window(25.0)
        want = np.array([ref(t).pos_ned_m for t in tr.t[w]])
        amps.append(np.linalg.norm(tr.pos[w, :2] - want[:, :2], axis=1).max())
    assert amps[1] < 0.3 * amps[0] and amps[1] < 0.05


def test_dt_from_timestamps_and_a_repeated_stamp_does_not_integrate():
    c = make("pid", armed=True)
    e = est(pos=(0.2, 0.0, -2.0), time_us=5000)
    c.update(e, REF)
    first = c.pos[0].x_int
    for _ in range(10):
        c.update(e, REF)
    assert c.pos[0].x_int == first


def test_bad_options_are_refused():
    with pytest.raises(ValueError, match="drag"):
        make(drag_n_s_m=-1.0)
    with pytest.raises(ValueError, match="observer"):
        make(observer_rad_s=0.0)
    with pytest.raises(ValueError, match="max_tilt"):
        make(max_tilt_rad=math.radians(85.0))


