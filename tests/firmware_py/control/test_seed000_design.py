"""Seed 000's root-locus designs (sec. 5.1.2-5.1.6): the rules reproduce the printed numbers."""
import cmath
import math
from dataclasses import replace

import pytest

from firmware_py.control.design.seed000 import (
    KINDS, Compensator, LoopSpec, cascade_problem, design_cascade, design_compensator,
    dominant_pole, phase_lead_deg, zero_at_angle)

SEED_S_O = complex(-4.0, 5.4575)          # the seed's rounded pole (L1124)
TOL = 0.015                               # the seed rounds s_o and prints 3-5 digits


def test_dominant_pole_from_the_gimbal_and_overshoot_specs():
    s_o = dominant_pole(LoopSpec())
    assert abs(s_o) == pytest.approx(6.75, rel=1e-9)                  # eq. 5.22
    assert s_o.real == pytest.approx(SEED_S_O.real, rel=TOL)
    assert s_o.imag == pytest.approx(SEED_S_O.imag, rel=TOL)
    # 10 % overshoot: the closed loop pole's damping ratio is 0.5912
    assert -s_o.real / abs(s_o) == pytest.approx(0.5912, abs=1e-4)


def test_angle_condition_gives_the_seeds_phase_leads():
    assert phase_lead_deg(SEED_S_O) == pytest.approx(72.4781, abs=1e-3)          # eq. 5.33
    assert phase_lead_deg(SEED_S_O, integrator=True) == pytest.approx(198.71, abs=0.01)   # 5.34


def test_on_the_seeds_pole_the_rules_give_its_numbers_closely():
    psi = phase_lead_deg(SEED_S_O)
    assert zero_at_angle(SEED_S_O, psi) == pytest.approx(5.7230, abs=1e-3)       # eq. 5.36
    arg = math.degrees(cmath.phase(SEED_S_O))
    assert zero_at_angle(SEED_S_O, (arg + psi) / 2) == pytest.approx(3.1006, abs=1e-3)   # 5.43
    assert zero_at_angle(SEED_S_O, (arg - psi) / 2) == pytest.approx(14.7664, abs=1e-3)  # 5.44


@pytest.mark.parametrize("kind, gain, zeros, poles, integ", [
    ("pd", 8.0, (5.7230,), (), False),                            # eq. 5.38
    ("lead", 99.916, (3.1006,), (14.7664,), False),               # eq. 5.46
    ("pid", 10.126 * 31, (3.1, 3.1), (31.0,), True),              # eq. 5.54
    ("pid-opt", 153.27, (2.238, 0.09211), (10.53,), True),        # eq. 5.56
])
def test_rotational_compensators_match_the_seed(kind, gain, zeros, poles, integ):
    c = design_compensator(kind)
    assert c.gain == pytest.approx(gain, rel=TOL)
    assert c.zeros == pytest.approx(zeros, rel=TOL)
    assert c.poles == pytest.approx(poles, rel=TOL)
    assert c.integrator is integ


@pytest.mark.parametrize("kind, gain, zeros, poles", [
    ("pd", 0.8, (0.57,), ()),                                     # eq. 5.39 (y and z rows)
    ("lead", 0.99, (0.31,), (1.477,)),                            # eq. 5.47
    ("pid", 1.01 * 3.1, (0.31, 0.31), (3.1,)),                    # eq. 5.55
])
def test_translational_compensators_are_the_rotational_ten_times_slower(kind, gain, zeros, poles):
    pos = design_cascade(kind).position
    assert pos.gain == pytest.approx(gain, rel=TOL)
    assert pos.zeros == pytest.approx(zeros, rel=TOL)
    assert pos.poles == pytest.approx(poles, rel=TOL)


@pytest.mark.parametrize("kind", KINDS)
def test_time_scaling_divides_every_closed_loop_pole(kind):
    """1 + C'(s)/s^2 = 0 at s_o / a exactly when 1 + C(s)/s^2 = 0 at s_o."""
    d = design_cascade(kind, LoopSpec(slow_ratio=7.0))
    s_o = dominant_pole(LoopSpec())
    if kind in ("pd", "lead"):    # the PIDs' extra pole moves s_o a little; checked below
        assert abs(1 + d.attitude.at(s_o) / s_o ** 2) < 1e-9
    for s in (s_o, 2j, -0.3 + 1j):
        assert d.position.at(s / 7.0) / (s / 7.0) ** 2 == pytest.approx(d.attitude.at(s) / s ** 2)


@pytest.mark.parametrize("kind", KINDS)
def test_partial_fractions_are_the_transfer_function(kind):
    c = design_compensator(kind)
    pf = c.partial_fractions()
    for s in (1j, -0.5 + 3j, 20.0 + 0j):
        v = pf.derivative * s + pf.direct + sum(r / (s + p) for p, r in pf.lags)
        v += pf.integral / s
        assert v == pytest.approx(c.at(s), rel=1e-9)


@pytest.mark.parametrize("kind", KINDS)
def test_every_seed_design_flies_at_400_and_200_hz(kind):
    d = design_cascade(kind)
    assert cascade_problem(d, 1 / 400) is None
    assert cascade_problem(d, 1 / 200) is None


def test_an_unstable_tuned_pid_is_refused_naming_the_loop():
    d = design_cascade("pid-opt")
    # too little gain: the triple pole at the origin (plant and integrator) leaves into the RHP
    weak = replace(d, attitude=replace(d.attitude, gain=1.0))
    msg = cascade_problem(weak, 1 / 400)
    assert msg is not None and msg.startswith("PID (simulation-tuned) (CTRL_TYPE 6): attitude loop")
    assert "|z| = 1." in msg and "400 Hz" in msg


def test_an_inner_loop_too_slow_for_its_outer_loop_unsettles_the_cascade():
    d = design_cascade("pd", LoopSpec(slow_ratio=0.5))       # position faster than attitude
    msg = cascade_problem(d, 1 / 400)
    assert msg is not None and "position loop unstable" in msg


@pytest.mark.parametrize("gain", [0.0, -1.0, math.nan, math.inf])
def test_non_positive_or_non_finite_gains_are_refused(gain):
    with pytest.raises(ValueError, match="gain"):
        design_compensator("pid-opt", pid_opt=(gain, 2.238, 0.09211, 10.53))
    d = design_cascade("pid-opt")
    bad = replace(d, position=replace(d.position, gain=gain))
    assert "position loop" in cascade_problem(bad, 1 / 400)


def test_a_lead_whose_pole_is_not_beyond_its_zero_is_refused():
    d = design_cascade("lead")
    lag = replace(d, attitude=Compensator("lead", 99.9, (14.77,), (3.1,), False))
    assert "beyond the zero" in cascade_problem(lag, 1 / 400)


def test_unbuildable_specs_say_why():
    with pytest.raises(ValueError, match="unknown compensator"):
        design_compensator("pi")
    with pytest.raises(ValueError, match="overshoot"):
        dominant_pole(LoopSpec(overshoot=0.0))
    with pytest.raises(ValueError, match="pole multiple"):
        design_compensator("pid", pid_pole_mult=0.5)


def test_a_pd_too_fast_for_the_sample_rate_is_refused():
    d = design_cascade("pd")
    fast = replace(d, attitude=replace(d.attitude, gain=2000.0))
    msg = cascade_problem(fast, 1 / 400)
    assert msg.startswith("PD (CTRL_TYPE 3): attitude loop unstable at 400 Hz")
    assert cascade_problem(replace(d, attitude=replace(d.attitude, gain=200.0)), 1 / 400) is None


@pytest.mark.parametrize("kind", KINDS)
def test_rate_form_is_the_transfer_function(kind):
    c = design_compensator(kind)
    rf = c.rate_form()
    for s in (1j, -0.5 + 3j, 20.0 + 0j):
        v = rf.proportional + rf.integral / s + rf.derivative * s
        v += sum(g * s / (s + p) for p, g in rf.lags)
        assert v == pytest.approx(c.at(s), rel=1e-9)
