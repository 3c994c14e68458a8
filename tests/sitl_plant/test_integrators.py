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
