"""A held attitude (Reference.attitude_rad: ALTCTL, attitude offboard) flown by every law on the
real plant: the asked pitch is held, the altitude stays, the vehicle accelerates the way it
leans; the default gain table (one full12i entry, no attitude6) holds it too."""
import math

import numpy as np
import pytest

from firmware_py.control.design.seed000 import KINDS, design_cascade
from firmware_py.control.design.table import design_table
from firmware_py.control.ismc import Ismc
from firmware_py.control.linear_cascade import LinearCascade
from firmware_py.control.scheduled import ScheduledStateFeedback
from firmware_py.messages import Reference
from firmware_py.model import DEFAULT_MODEL
from sitl_plant.plant import InitialState, Plant
from tests.firmware_py.control.estimates import est

from .closed_loop import fly

DEG = math.pi / 180.0
ALT_NED = (0.0, 0.0, -5.0)
DRAG = 0.10                                     # savs linear drag, N s/m
LQI = design_table("full12", "lqi", ["hover"], DEFAULT_MODEL, dt=1 / 400)[0].entry   # boot's default
MAKERS = {
    "ismc": lambda: Ismc(DEFAULT_MODEL, drag_n_s_m=DRAG),
    "smc": lambda: Ismc(DEFAULT_MODEL, integral=False, drag_n_s_m=DRAG),
    **{k: (lambda k=k: LinearCascade(DEFAULT_MODEL, design_cascade(k), drag_n_s_m=DRAG))
       for k in KINDS},
    "lqi": lambda: ScheduledStateFeedback([LQI], DEFAULT_MODEL, dt_s=1 / 400, drag_n_s_m=DRAG),
}


def pitch_then_level(pitch_rad: float, t_on: float = 1.0, t_off: float = 3.0):
    """Hover at 5 m, hold the pitch from t_on to t_off (2 s), then level; the horizontal
    reference follows the vehicle as reference.py's attitude hold does (the laws ignore it)."""
    def ref(t: float) -> Reference:
        if t < t_on:
            return Reference(ALT_NED)
        pitch = pitch_rad if t < t_off else 0.0
        return Reference(ALT_NED, attitude_rad=(0.0, pitch, 0.0))
    return ref


@pytest.fixture(scope="module", params=sorted(MAKERS))
def flight(request):
    plant = Plant("savs", sensor_noise=False, motor_lag=True, initial=InitialState(pos_ned_m=ALT_NED))
    return request.param, fly(MAKERS[request.param](), pitch_then_level(-5.0 * DEG), 6.0, plant=plant)


def test_every_law_holds_the_asked_pitch_and_then_levels(flight):
    name, tr = flight
    held = tr.window(2.0, 3.0)                       # 1 s after the ask
    pitch = tr.euler[held, 1]
    assert np.abs(pitch + 5.0 * DEG).max() < 1.0 * DEG, name
    assert np.abs(tr.euler[held, 0]).max() < 0.5 * DEG, name
    level = tr.window(4.5)                           # 1.5 s after the level ask
    assert np.abs(tr.euler[level, 1]).max() < 1.0 * DEG, name


def test_nose_down_moves_north_at_the_held_altitude(flight):
    name, tr = flight
    at_release = tr.window(2.95, 3.0)
    # 2 s at 5 deg: about g tan(5 deg) * 2 s = 1.7 m/s less the drag
    assert tr.vel[at_release, 0].min() > 1.0, name
    assert np.abs(tr.vel[at_release, 1]).max() < 0.2, name
    assert np.abs(tr.pos[tr.window(1.0), 2] - ALT_NED[2]).max() < 0.3, name


@pytest.mark.parametrize("name", sorted(MAKERS))
def test_every_law_says_it_holds_an_attitude_and_limits_the_tilt_to_30_deg(name):
    law = MAKERS[name]()
    assert law.holds_attitude
    law.armed = True
    for _ in range(3):
        law.update(est(pos=ALT_NED), Reference(ALT_NED, attitude_rad=(0.0, -50.0 * DEG, 0.0)))
    if name == "lqi":       # the pitch error the state feedback acts on: theta - (-30 deg)
        assert law.last_error[4] == pytest.approx(30.0 * DEG)
    else:
        assert law.desired_euler[1] == pytest.approx(-30.0 * DEG)


@pytest.mark.parametrize("name", ["ismc", "pid", "lqi"])
def test_the_horizontal_integrators_are_held_at_zero_in_attitude_hold(name):
    law = MAKERS[name]()
    law.armed = True
    def off(k=0):                                   # 1 m from the position reference
        return est(pos=(1.0, 0.5, ALT_NED[2]), time_us=2500 * k)
    for k in range(200):
        law.update(off(k), Reference(ALT_NED))
    for k in range(200, 210):
        law.update(off(k), Reference(ALT_NED, attitude_rad=(0.0, 0.0, 0.0)))
    if name == "lqi":
        assert law._integral[:2] == [0.0, 0.0]
        return
    # back to the position reference: the tilt asked is a fresh law's, nothing wound up
    law.update(off(210), Reference(ALT_NED))
    fresh = MAKERS[name]()
    fresh.armed = True
    fresh.update(off(), Reference(ALT_NED))
    assert law.desired_euler[:2] == pytest.approx(fresh.desired_euler[:2], abs=1e-12)
    assert abs(law.desired_euler[1]) > 1.0 * DEG          # it does ask to fly back

def test_a_table_with_attitude6_entries_flies_them_for_a_held_attitude():
    att = design_table("attitude6", "dlqr", ["hover"], DEFAULT_MODEL, dt=1 / 400)[0].entry
    law = ScheduledStateFeedback([LQI, att], DEFAULT_MODEL, dt_s=1 / 400)
    assert law.choose(Reference(ALT_NED, attitude_rad=(0.0, 0.0, 0.0))) == 1
    assert law.choose(Reference(ALT_NED)) == 0
    assert ScheduledStateFeedback([LQI], DEFAULT_MODEL, dt_s=1 / 400).choose(
        Reference(ALT_NED, attitude_rad=(0.0, 0.0, 0.0))) == 0


# ---------------------------------------------------------------- SET_ATTITUDE_TARGET's thrust, body rates
WEIGHT_N = DEFAULT_MODEL.mass_kg * DEFAULT_MODEL.g


def level_with_thrust(thrust_n: float, rates=None, t_on: float = 1.0):
    """Hover at 5 m, then from t_on a level attitude (or body rates) with an open-loop thrust."""
    def ref(t: float) -> Reference:
        if t < t_on:
            return Reference(ALT_NED)
        return Reference(ALT_NED, attitude_rad=(0.0, 0.0, 0.0), thrust_n=thrust_n, rates_frd_rad_s=rates)
    return ref


def _plant():
    return Plant("savs", sensor_noise=False, motor_lag=True, initial=InitialState(pos_ned_m=ALT_NED))


@pytest.mark.parametrize("name", ["ismc", "pid", "lqi"])
def test_a_thrust_above_the_weight_climbs_where_the_altitude_loop_would_hold(name):
    tr = fly(MAKERS[name](), level_with_thrust(1.3 * WEIGHT_N), 3.0, plant=_plant())
    end = tr.window(2.9)
    # 0.3 g up for 2 s, less the drag and the motor lag: well above the 0.3 m the altitude loop holds
    assert (ALT_NED[2] - tr.pos[end, 2]).min() > 2.0, name
    assert tr.vel[end, 2].max() < -1.5, name
    assert np.abs(tr.euler[tr.window(1.5), :2]).max() < 1.0 * DEG, name      # level still held


@pytest.mark.parametrize("name", ["ismc", "pid", "lqi"])
def test_a_thrust_below_the_weight_sinks(name):
    tr = fly(MAKERS[name](), level_with_thrust(0.8 * WEIGHT_N), 2.5, plant=_plant())
    assert tr.vel[tr.window(2.4), 2].min() > 1.0, name


@pytest.mark.parametrize("name", ["ismc", "smc", "pid", "lqi"])
def test_body_rates_with_the_hover_thrust_yaw_at_the_asked_rate_at_about_the_same_height(name):
    rate = 30.0 * DEG
    tr = fly(MAKERS[name](), level_with_thrust(WEIGHT_N, rates=(0.0, 0.0, rate)), 3.5, plant=_plant())
    w = tr.window(2.0, 3.5)
    assert np.abs(tr.rates[w, 2] - rate).max() < 3.0 * DEG, name
    assert np.abs(tr.rates[w, :2]).max() < 2.0 * DEG, name
    turned = np.unwrap(tr.euler[w, 2])
    assert turned[-1] - turned[0] == pytest.approx(1.5 * rate, abs=3 * DEG), name
    assert np.abs(tr.pos[tr.window(1.0), 2] - ALT_NED[2]).max() < 0.5, name


@pytest.mark.parametrize("name", ["ismc", "lqi"])
def test_a_roll_rate_rolls_the_vehicle_the_attitude_error_is_not_fought(name):
    tr = fly(MAKERS[name](), level_with_thrust(WEIGHT_N, rates=(10.0 * DEG, 0.0, 0.0)), 2.0, plant=_plant())
    # 1 s at 10 deg/s: about 10 deg of roll less the rate loop's rise, where an attitude loop
    # would have held it level
    assert tr.euler[tr.window(1.95), 0].min() > 5.0 * DEG, name


@pytest.mark.parametrize("name", ["ismc", "lqi"])
def test_without_thrust_or_rates_nothing_changes(name):
    a, b = MAKERS[name](), MAKERS[name]()
    a.armed = b.armed = True
    for k in range(50):
        e = est(pos=(0.3, -0.2, ALT_NED[2] + 0.1), time_us=2500 * k)
        ra = a.update(e, Reference(ALT_NED, attitude_rad=(0.0, 0.05, 0.0)))
        rb = b.update(e, Reference(ALT_NED, attitude_rad=(0.0, 0.05, 0.0), thrust_n=None, rates_frd_rad_s=None))
    assert ra == rb
