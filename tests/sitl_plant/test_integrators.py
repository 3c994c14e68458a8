"""RK4 and Butcher (seed 001 eq. 6.15) show their orders on an ODE with a known solution."""
import math

import numpy as np
import pytest

from sitl_plant.integrators import butcher_step, get_integrator, rk4_step


def f(t, y):          # y' = y cos t, y(0) = 1  ->  y = exp(sin t); also y2' = -y2 (exp(-t))
    return [y[0] * math.cos(t), -y[1]]


def global_error(step, h, t_end=2.0):
    y, t = [1.0, 1.0], 0.0
    for _ in range(round(t_end / h)):
        y = step(f, t, y, h)
        t += h
    return max(abs(y[0] - math.exp(math.sin(t_end))), abs(y[1] - math.exp(-t_end)))


@pytest.mark.parametrize("step, order", [(rk4_step, 4), (butcher_step, 5)])
def test_convergence_slope(step, order):
    hs = np.array([0.2, 0.1, 0.05, 0.025])
    errs = np.array([global_error(step, h) for h in hs])
    slope = np.polyfit(np.log(hs), np.log(errs), 1)[0]
    assert slope == pytest.approx(order, abs=0.3)


def test_unknown_integrator_is_refused():
    with pytest.raises(ValueError, match="unknown integrator 'euler'"):
        get_integrator("euler")


# ---------------------------------------------------------------- fused steps (the plant's hot path)
import random                                                      # noqa: E402

from sitl_plant.integrators import INTEGRATORS, fuse              # noqa: E402
from sitl_plant.rigid_body import RigidBody, is_calm, rates, rates_calm  # noqa: E402


def bits(values):
    return [v.hex() for v in values]        # .hex() tells -0.0 from 0.0


def states(n=200):
    """Random flight states, plus the exact zeros and signed zeros of a vehicle at rest."""
    rnd = random.Random(7)
    out = [[0.0] * 6 + [1.0, 0.0, 0.0, 0.0] + [0.0] * 3,
           [-0.0] * 6 + [1.0, -0.0, 0.0, -0.0] + [-0.0, 0.0, -0.0],
           [1.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]]
    for _ in range(n):
        q = [rnd.gauss(0, 1) for _ in range(4)]
        qn = math.sqrt(sum(c * c for c in q))
        out.append([rnd.uniform(-50, 50) for _ in range(3)] + [rnd.gauss(0, 5) for _ in range(3)]
                   + [c / qn for c in q] + [rnd.gauss(0, 2) for _ in range(3)])
    return out


def body_with(force, torque=(1e-3, -2e-3, 3e-4), hz=0.01, wind=(0.0, 0.0, 0.0), dist=(0.0, 0.0, 0.0)):
    body = RigidBody(0.54, (0.0081, 0.0081, 0.0162), 0.1, 9.80665)
    inp = body.inputs
    inp.force_frd_n, inp.torque_frd_nm, inp.rotor_momentum_z_nms = force, torque, hz
    inp.wind_ned_m_s, inp.disturbance_ned_n = wind, dist
    return body


INPUT_CASES = [dict(force=(0.0, 0.0, -5.3)),                                       # calm hover
               dict(force=(0.0, 0.0, -0.0), torque=(0.0, 0.0, 0.0), hz=0.0),       # rotors stopped
               dict(force=(0.0, 0.0, -5.3), wind=(1.0, -0.5, 0.2)),
               dict(force=(0.0, 0.0, -5.3), dist=(0.27, 0.0, -0.1)),
               dict(force=(0.3, -0.0, -4.0), wind=(-0.0, 0.0, 0.0))]


@pytest.mark.parametrize("name", sorted(INTEGRATORS))
@pytest.mark.parametrize("case", INPUT_CASES)
def test_fused_step_gives_the_bits_of_the_generic_step(name, case):
    body = body_with(**case)
    held = body.held_inputs()
    for x in states():
        want = INTEGRATORS[name](body.derivative, 0.0, x, 1.25e-3)
        assert bits(fuse(name, rates, 3)(x, 1.25e-3, held)) == bits(want)
        if is_calm(held):
            assert bits(fuse(name, rates_calm, 3)(x, 1.25e-3, held)) == bits(want)


@pytest.mark.parametrize("case", INPUT_CASES)
def test_calm_rates_are_the_full_rates_to_the_bit_whenever_is_calm_says_so(case):
    held = body_with(**case).held_inputs()
    calm = is_calm(held)
    assert calm == (case.get("wind", (0,) * 3) == (0,) * 3 and case.get("dist", (0,) * 3) == (0,) * 3
                    and all(f != 0.0 or math.copysign(1.0, f) > 0 for f in case["force"]))
    if calm:
        for x in states():
            assert bits(rates_calm(*x[3:], *held)) == bits(rates(*x[3:], *held))


@pytest.mark.parametrize("case", INPUT_CASES)
def test_specific_force_shortcut_in_calm_air_keeps_the_bits(case):
    from sitl_plant.rigid_body import applied_force_frd, rotation_matrix
    body = body_with(**case)
    for x in states():
        fx, fy, fz = applied_force_frd(body.inputs, body.drag_n_s_m, *rotation_matrix(*x[6:10]), *x[3:6])
        assert bits(body.specific_force_frd(x)) == bits((fx / body.mass_kg, fy / body.mass_kg, fz / body.mass_kg))


def test_fused_step_source_is_kept_and_names_its_scheme():
    step = fuse("rk4", rates, 3)
    assert step.source.startswith("def step(x, h, held):") and "<rk4 fused" in step.__code__.co_filename


@pytest.mark.parametrize("integrator", sorted(INTEGRATORS))
def test_the_plant_flies_the_generic_integrators_trajectory_to_the_bit(integrator):
    """Take-off, a gusty climb, rotors stopped in the air, a fall back to the ground: the plant's
    fused steps (calm and full) against the list-based integrator on the same derivative."""
    from sitl_plant.environment.wind import Step, Wind
    from quadsitl_common.esc import volts_to_pulse_us
    from sitl_plant.plant import Plant

    def plant():
        return Plant("savs", integrator=integrator, seed=3, substeps=2,
                     wind=Wind(steps=[Step(0.8, (1.0, -0.5, 0.0)), Step(1.2, (-1.0, 0.5, 0.0))]))
    fast, slow = plant(), plant()
    generic = INTEGRATORS[integrator]

    def via_generic(x, h, held):
        return generic(lambda t, s: rates(*s[3:], *held), 0.0, x, h)
    slow._steps = (via_generic, via_generic)
    landed = False
    for k in range(2400):
        volts = 1.0 if k < 40 else 3.4 if k < 400 else 1.0
        pwm = [volts_to_pulse_us(volts + 0.02 * i) for i in range(4)]
        for p in (fast, slow):
            p.advance(pwm, armed=not 600 <= k < 650)
        assert bits(fast.x) == bits(slow.x)
        assert repr(fast.sample()) == repr(slow.sample())
        landed |= k > 400 and fast.on_ground
    assert landed
