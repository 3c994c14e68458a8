"""Seed 000's plain SMC (sec. 5.2.1): Ismc(integral=False), s = e' + lambda e, no integrators."""
import math

import numpy as np
import pytest

from firmware_py.control.ismc import Ismc
from firmware_py.messages import Reference
from firmware_py.model import DEFAULT_MODEL
from sitl_plant.environment.wind import Wind, parse_steps
from sitl_plant.plant import InitialState, Plant
from tests.firmware_py.control.estimates import REF, est

from .closed_loop import fly, hold

HOVER_NED = (0.0, 0.0, -2.0)


def test_surface_and_law_of_eq_5_63_and_5_68():
    c = Ismc(DEFAULT_MODEL, integral=False, armed=True)
    c.update(est(pos=(0.2, 0.0, -2.0), vel=(0.1, 0.0, 0.0)), REF)
    lam, k, inv_phi = c.pos.lam[0], c.pos.k[0], c.pos.inv_phi[0]
    s = 0.1 + lam * 0.2
    assert c.s_pos[0] == pytest.approx(s)
    v = -lam * 0.1 - k * math.tanh(s * inv_phi)
    assert c.desired_euler[1] == pytest.approx(math.atan2(-v, DEFAULT_MODEL.g))


def test_no_integrators_run():
    c = Ismc(DEFAULT_MODEL, integral=False, armed=True)
    for k in range(400):
        c.update(est(pos=(0.2, 0.0, -2.0), euler=(0.05, 0.0, 0.0), time_us=2500 * k), REF)
    assert c.int_pos == [0.0, 0.0, 0.0] and c.int_att == [0.0, 0.0, 0.0]


def test_drag_feed_forward_adds_the_drag_at_the_reference_velocity():
    ref = Reference((0.0, 0.0, -2.0), (2.0, 0.0, 0.0))
    plain, dragged = Ismc(DEFAULT_MODEL, armed=True), Ismc(DEFAULT_MODEL, drag_n_s_m=0.1, armed=True)
    e = est(vel=(2.0, 0.0, 0.0))
    plain.update(e, ref)
    dragged.update(e, ref)
    dv = (-math.tan(dragged.desired_euler[1]) + math.tan(plain.desired_euler[1])) * DEFAULT_MODEL.g
    assert dv == pytest.approx(0.1 / DEFAULT_MODEL.mass_kg * 2.0, rel=1e-9)


@pytest.fixture(scope="module")
def disturbed():
    runs = {}
    for integral in (False, True):
        wind = Wind(disturbance_steps=parse_steps("1:0.5,0,0", "d"))
        plant = Plant("savs", sensor_noise=False, motor_lag=True,
                      initial=InitialState(pos_ned_m=HOVER_NED), wind=wind)
        ctrl = Ismc(DEFAULT_MODEL, integral=integral)
        runs[integral] = (ctrl, fly(ctrl, hold(HOVER_NED), 30.0, plant=plant))
    return runs


def test_smc_keeps_an_offset_under_the_disturbance_where_ismc_does_not(disturbed):
    smc, tr = disturbed[False]
    offset = tr.pos[tr.window(20.0), 0].mean()
    # at rest k tanh(lambda e / Phi) carries the 0.5 m/s^2
    lam, k, phi = smc.pos.lam[0], smc.pos.k[0], 1.0 / smc.pos.inv_phi[0]
    assert offset == pytest.approx(phi * math.atanh(0.5 / k) / lam, rel=0.05)
    _, tr_i = disturbed[True]
    assert abs(tr_i.pos[tr_i.window(20.0), 0].mean()) < 0.005 < 0.1 < offset


@pytest.mark.parametrize("switching", ["sat", "tanh"])
def test_smc_flies_a_step(switching):
    ref = lambda t: Reference((1.0, 0.0, -3.0)) if t > 1.0 else Reference(HOVER_NED)
    plant = Plant("savs", sensor_noise=False, motor_lag=True, initial=InitialState(pos_ned_m=HOVER_NED))
    tr = fly(Ismc(DEFAULT_MODEL, integral=False, switching=switching), ref, 20.0, plant=plant)
    assert np.linalg.norm(tr.pos[-1] - (1.0, 0.0, -3.0)) < 0.02 and not tr.saturated.any()
