"""The constant-disturbance observer of seed 000 sec. 5.1.4 on a known double integrator."""
import math

import pytest

from firmware_py.control.disturbance_observer import DisturbanceObserver

DT = 1 / 400


def run(obs, d_true, seconds, accel=(0.0, 0.0, 0.0), y0=(1.0, -2.0, -3.0)):
    y, v = list(y0), [0.0, 0.0, 0.0]
    out = obs.update(y, v, accel, DT)
    for _ in range(int(seconds / DT)):
        for j in range(3):                          # exact ZOH step of y'' = a + d
            aj = accel[j] + d_true[j]
            y[j] += DT * v[j] + 0.5 * DT * DT * aj
            v[j] += DT * aj
        out = obs.update(y, v, accel, DT)
    return out


def test_it_finds_a_constant_disturbance_on_every_axis():
    d = run(DisturbanceObserver(1.5), (0.5, -0.3, 0.2), 10.0, accel=(0.1, 0.0, -0.2))
    assert d == pytest.approx((0.5, -0.3, 0.2), abs=1e-3)


def test_it_settles_as_a_triple_pole_at_minus_omega():
    """(s + w)^3: the step error after t is (1 + w t + (w t)^2 / 2) e^(-w t) of the step."""
    for w, t in ((1.5, 4.0), (3.0, 2.0)):
        d = run(DisturbanceObserver(w), (1.0, 0.0, 0.0), t)[0]
        wt = w * t
        assert 1.0 - d == pytest.approx((1 + wt + wt * wt / 2) * math.exp(-wt), abs=0.01)


def test_no_disturbance_gives_no_estimate_and_a_known_input_is_not_a_disturbance():
    assert run(DisturbanceObserver(1.5), (0.0, 0.0, 0.0), 5.0, accel=(2.0, -1.0, 3.0)) == \
        pytest.approx((0.0, 0.0, 0.0), abs=1e-9)


def test_estimate_is_clamped_and_reset():
    obs = DisturbanceObserver(2.0, limit_m_s2=1.0)
    assert run(obs, (5.0, -5.0, 0.0), 10.0)[:2] == pytest.approx((1.0, -1.0))
    obs.reset()
    assert obs.estimate == (0.0, 0.0, 0.0) and not obs.started


@pytest.mark.parametrize("w", [0.0, -1.0, math.nan])
def test_bad_poles_are_refused(w):
    with pytest.raises(ValueError):
        DisturbanceObserver(w)
