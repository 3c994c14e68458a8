"""Fixed-step ODE integrators over plain float lists.

The plant state is a short list of floats; plain Python arithmetic on it is
~20x cheaper than numpy for vectors this small, so both schemes work on lists.
``f(t, x)`` returns dx/dt as a list of the same length.
"""
from __future__ import annotations

from typing import Callable, Sequence

Derivative = Callable[[float, Sequence[float]], Sequence[float]]


def rk4_step(f: Derivative, t: float, x: Sequence[float], h: float) -> list[float]:
    """Classical 4th-order Runge-Kutta step."""
    h2 = 0.5 * h
    k1 = f(t, x)
    k2 = f(t + h2, [a + h2 * b for a, b in zip(x, k1)])
    k3 = f(t + h2, [a + h2 * b for a, b in zip(x, k2)])
    k4 = f(t + h, [a + h * b for a, b in zip(x, k3)])
    h6 = h / 6.0
    return [a + h6 * (b1 + 2.0 * (b2 + b3) + b4)
            for a, b1, b2, b3, b4 in zip(x, k1, k2, k3, k4)]


def butcher_step(f: Derivative, t: float, x: Sequence[float], h: float) -> list[float]:
    """Butcher's 5th-order Runge-Kutta step (Velosa 2011, eq. 6.15).

    x_{k+1} = x_k + (7k1 + 32k3 + 12k4 + 32k5 + 7k6)/90 with k_i = h f(...).
    The seed writes f(x, u) for an autonomous system; the stage times below are
    the standard ones of the same tableau so time-varying inputs work too.
    """
    k1 = [h * d for d in f(t, x)]
    k2 = [h * d for d in f(t + h / 4, [a + b / 4 for a, b in zip(x, k1)])]
    k3 = [h * d for d in f(t + h / 4, [a + b1 / 8 + b2 / 8 for a, b1, b2 in zip(x, k1, k2)])]
    k4 = [h * d for d in f(t + h / 2, [a - b2 / 2 + b3 for a, b2, b3 in zip(x, k2, k3)])]
    k5 = [h * d for d in f(t + 3 * h / 4,
                           [a + 3 * b1 / 16 + 9 * b4 / 16 for a, b1, b4 in zip(x, k1, k4)])]
    k6 = [h * d for d in f(t + h, [a + (-3 * b1 + 2 * b2 + 12 * b3 - 12 * b4 + 8 * b5) / 7
                                   for a, b1, b2, b3, b4, b5 in zip(x, k1, k2, k3, k4, k5)])]
    return [a + (7 * b1 + 32 * b3 + 12 * b4 + 32 * b5 + 7 * b6) / 90
            for a, b1, b3, b4, b5, b6 in zip(x, k1, k3, k4, k5, k6)]


INTEGRATORS = {"rk4": rk4_step, "butcher": butcher_step}


def get_integrator(name: str):
    try:
        return INTEGRATORS[name]
    except KeyError:
        raise ValueError(f"unknown integrator {name!r}; choose one of {sorted(INTEGRATORS)}") from None
