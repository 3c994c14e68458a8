"""Both control laws flying the real plant at 400 Hz, against the inspection specs of seed 000.

Seed 000 sec. 5.1.2: linear speed <= 4 m/s, body rates <= 75 deg/s, overshoot <= 10 %.
The controller sees plant truth (noise-free unless stated); pulse widths go through
``PwmMapper`` (eq. 6.62) and the plant's ESC model; rotor lag on.
"""
import math
import timeit

import numpy as np
import pytest

from firmware_py.control.ismc import Ismc
from firmware_py.control.design.table import design_table
from firmware_py.control.scheduled import ScheduledStateFeedback
from firmware_py.messages import Reference
from firmware_py.model import DEFAULT_MODEL
from sitl_plant.environment.wind import Wind, parse_steps
from sitl_plant.plant import InitialState, Plant

from .closed_loop import EstimateNoise, estimate_from_truth, fly, hold, overshoot_fraction, schedule

# the default table of a wiped EEPROM: hover LQI, dlqr at the 400 Hz loop (boot.default_gain_table)
GAINS = design_table("full12", "lqi", ["hover"], DEFAULT_MODEL, dt=1 / 400)[0].entry
MAKERS = {
    "lqr": lambda: ScheduledStateFeedback([GAINS], DEFAULT_MODEL, dt_s=1 / 400),
    "ismc": lambda: Ismc(DEFAULT_MODEL, switching="tanh"),
}
HOVER_NED = (0.0, 0.0, -2.0)
STEP_NED = (5.0, 0.0, -2.0)
T_STEP = 12.0
SPEED_MAX = 4.0                        # seed 000 eq. 5.25
RATE_MAX = math.radians(75.0)          # seed 000 L1043
OVERSHOOT_MAX = 0.10                   # seed 000 eq. 5.18


def moved(t0: float, start, end, duration_s: float, yaw_rad: float = 0.0):
    """A rest-to-rest minimum-jerk move from ``start`` to ``end`` beginning at t0, the kind of
    reference the navigator hands the controller (a raw step would ask for an instant tilt)."""
    a, b = np.asarray(start, dtype=float), np.asarray(end, dtype=float)

    def ref(t: float) -> Reference:
        s = min(max((t - t0) / duration_s, 0.0), 1.0)
        p = 10 * s**3 - 15 * s**4 + 6 * s**5
        v = (30 * s**2 - 60 * s**3 + 30 * s**4) / duration_s
        acc = (60 * s - 180 * s**2 + 120 * s**3) / duration_s ** 2
        return Reference(tuple(a + (b - a) * p), tuple((b - a) * v), tuple((b - a) * acc), yaw_rad=yaw_rad)
    return ref


@pytest.fixture(scope="module", params=sorted(MAKERS))
def mission(request):
    """Take off from the ground to 2 m, hold, then a 5 m move north from T_STEP (3 s)."""
    tr = fly(MAKERS[request.param](), moved(T_STEP, HOVER_NED, STEP_NED, 3.0), 30.0)
    return request.param, tr


def test_takes_off_and_holds_2_m_within_2_cm_rms(mission):
    name, tr = mission
    w = tr.window(8.0, T_STEP)
    err = np.linalg.norm(tr.pos[w] - HOVER_NED, axis=1)
    assert math.sqrt(np.mean(err ** 2)) < 0.02, name
    assert overshoot_fraction(-tr.pos[tr.window(0.0, T_STEP), 2], 0.0, 2.0) <= OVERSHOOT_MAX


def test_five_metre_step_meets_the_inspection_limits(mission):
    name, tr = mission
    w = tr.window(T_STEP)
    assert overshoot_fraction(tr.pos[w, 0], 0.0, 5.0) <= OVERSHOOT_MAX, name
    assert np.linalg.norm(tr.vel, axis=1).max() <= SPEED_MAX
    assert np.abs(tr.rates).max() <= RATE_MAX
    assert np.linalg.norm(tr.pos[-1] - STEP_NED) < 0.05          # settled 18 s later
    assert np.abs(tr.pos[w, 1]).max() < 0.01                      # no cross-track drift
    assert not tr.saturated.any()


def hover_plant(yaw_rad=0.0, sensor_noise=False, **kw):
    return Plant("savs", sensor_noise=sensor_noise, motor_lag=True,
                 initial=InitialState(pos_ned_m=HOVER_NED, euler_rad=(0.0, 0.0, yaw_rad)), **kw)


def fly_disturbed(ctrl):
    """Seed 000's disturbance: a 0.5 m/s^2 step in x, 1 s after the start (sec. 5.2.2)."""
    wind = Wind(disturbance_steps=parse_steps("1:0.5,0,0", "d"))
    return fly(ctrl, hold(HOVER_NED), 30.0, plant=hover_plant(wind=wind))


def test_ismc_integral_action_returns_to_the_setpoint_after_the_disturbance():
    ctrl = MAKERS["ismc"]()
    tr = fly_disturbed(ctrl)
    assert np.abs(tr.pos[:, 0]).max() < 0.15
    assert np.abs(tr.pos[tr.window(25.0), 0]).max() < 0.005
    # at rest on the surface s = lambda^2 int(e) and k tanh(s / Phi) carries the 0.5 m/s^2
    lam, k, phi = ctrl.pos.lam[0], ctrl.pos.k[0], 1.0 / ctrl.pos.inv_phi[0]
    assert ctrl.int_pos[0] == pytest.approx(phi * math.atanh(0.5 / k) / lam ** 2, rel=0.05)


def test_default_lqi_rejects_seed_000s_step_disturbance_within_10_s():
    """Seed 000 sec. 5.2.2: 0.5 m/s^2 in x from t = 1 s; the integrators take it up."""
    tr = fly_disturbed(MAKERS["lqr"]())
    assert np.abs(tr.pos[:, 0]).max() < 0.15                     # pushed at most 15 cm
    assert np.abs(tr.pos[tr.window(11.0), 0]).max() < 0.01       # back within 1 cm 10 s later
    assert np.abs(tr.pos[:, 1]).max() < 1e-3
    assert abs(tr.pos[-1, 2] - HOVER_NED[2]) < 0.005


@pytest.mark.parametrize("name", sorted(MAKERS))
def test_step_at_a_heading_of_90_deg(name):
    tr = fly(MAKERS[name](), moved(1.0, HOVER_NED, STEP_NED, 3.0, yaw_rad=math.pi / 2), 20.0,
             plant=hover_plant(yaw_rad=math.pi / 2))
    assert np.linalg.norm(tr.pos[-1] - STEP_NED) < 0.05
    assert np.abs(tr.pos[:, 1]).max() < 0.01
    assert overshoot_fraction(tr.pos[tr.window(1.0), 0], 0.0, 5.0) <= OVERSHOOT_MAX
    assert abs(math.remainder(tr.euler[-1, 2] - math.pi / 2, 2 * math.pi)) < 1e-3


@pytest.mark.parametrize("name", sorted(MAKERS))
def test_heading_step_turns_within_the_rate_limit(name):
    tr = fly(MAKERS[name](), schedule((0.0, HOVER_NED), yaw_rad=math.radians(120.0)), 10.0,
             plant=hover_plant())
    assert np.abs(tr.rates).max() <= RATE_MAX
    assert abs(math.remainder(tr.euler[-1, 2] - math.radians(120.0), 2 * math.pi)) < math.radians(1.0)
    assert np.linalg.norm(tr.pos[-1] - HOVER_NED) < 0.01


@pytest.mark.parametrize("name", sorted(MAKERS))
def test_hover_under_estimate_noise_stays_within_5_cm_rms(name):
    # white noise on every estimated state, a harsher stand-in for an estimator's error
    noise = EstimateNoise(pos_m=0.05, vel_m_s=0.05, angle_rad=0.005, rate_rad_s=0.004)
    tr = fly(MAKERS[name](), hold(HOVER_NED), 15.0, plant=hover_plant(sensor_noise=True),
             noise=noise, seed=7)
    w = tr.window(3.0)
    err = np.linalg.norm(tr.pos[w] - HOVER_NED, axis=1)
    assert math.sqrt(np.mean(err ** 2)) < 0.05
    assert np.abs(tr.rates[w]).max() <= RATE_MAX
    if name == "lqr":              # the default table's integral action: no standing height offset
        assert abs(np.mean(tr.pos[w, 2]) - HOVER_NED[2]) < 0.01


@pytest.fixture(scope="module")
def switching_runs():
    runs = {}
    for sw in ("sgn", "sat", "tanh"):
        runs[sw] = fly(Ismc(DEFAULT_MODEL, switching=sw),
                       schedule((0.0, HOVER_NED), (1.0, (1.0, 0.0, -2.0))), 20.0, plant=hover_plant())
    return runs


@pytest.mark.parametrize("switching", ["sat", "tanh"])
def test_ismc_with_a_boundary_layer_reaches_the_point_smoothly(switching_runs, switching):
    tr = switching_runs[switching]
    assert np.linalg.norm(tr.pos[-1] - (1.0, 0.0, -2.0)) < 0.01
    assert np.abs(tr.rates).max() <= RATE_MAX
    assert tr.volts[tr.window(15.0)].std(axis=0).max() < 1e-4


def test_ismc_with_ideal_sgn_switching_chatters_but_stays_bounded(switching_runs):
    tr = switching_runs["sgn"]                     # seed 000 eq. 5.79: why sat/tanh exist
    late = tr.window(12.0)
    assert np.linalg.norm(tr.pos[late] - (1.0, 0.0, -2.0), axis=1).max() < 0.15
    assert np.abs(tr.rates).max() <= RATE_MAX
    assert tr.volts[late].std(axis=0).min() > 0.05


@pytest.mark.parametrize("name", sorted(MAKERS))
def test_per_call_cost_is_small(name):
    ctrl = MAKERS[name]()
    ctrl.armed = True
    p = hover_plant()
    e = estimate_from_truth(p.truth())
    ref = Reference((0.3, -0.2, -2.1))
    n = 2000
    per_call = min(timeit.repeat(lambda: ctrl.update(e, ref), number=n, repeat=3)) / n
    assert per_call < 100e-6       # typically 3 us (lqr) and 9 us (ismc); loose for busy machines


def test_the_mega2560_default_designed_at_200_hz_flies_its_slower_loop():
    """boot designs the default table at the board's loop period (mega2560: 200 Hz)."""
    entry = design_table("full12", "lqi", ["hover"], DEFAULT_MODEL, dt=1 / 200)[0].entry
    wind = Wind(disturbance_steps=parse_steps("1:0.5,0,0", "d"))
    plant = Plant("savs", sensor_noise=False, motor_lag=True, sensor_rate_hz=200,
                  initial=InitialState(pos_ned_m=HOVER_NED), wind=wind)
    tr = fly(ScheduledStateFeedback([entry], DEFAULT_MODEL, dt_s=1 / 200), hold(HOVER_NED), 20.0,
             plant=plant)
    assert np.abs(tr.pos[:, 0]).max() < 0.15
    assert np.abs(tr.pos[tr.window(11.0), 0]).max() < 0.01
    assert np.abs(tr.rates[tr.window(2.0)]).max() <= RATE_MAX
