"""The seed 001 models at any reference state, linearised as eq. 4.14 says.

``linearize(name, vehicle, x_eq)`` returns A, B about (x_eq, u_eq) by central differences
(h = 1e-5, eq. 4.14) of the nonlinear models of ``control/linearize.py``: ``attitude6``
(eq. 3.36 with the bench fit 3.44 and the "+" mixing 3.46) and ``full12`` (eq. 3.37).
``full12i`` is ``full12`` with four integrators appended, d(iX)/dt = X - X_ref, ... ,
d(ipsi)/dt = psi - psi_ref (integral action, LQI).

u_eq is found the way the seed finds it (eq. 6.5-6.8 with ``lsqnonlin``): the motor volts
that make f(x_eq, u_eq) = 0, by least squares from the hover volts. For ``attitude6`` any
four equal volts are an equilibrium (sec. 6.2.1); the hover volts are used, as the seed does.
A full12 x_eq that is not an equilibrium (a tilt, a speed) is refused, naming the residual.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ...model import VehicleModel
from ..linearize import attitude_dynamics, full_dynamics, numerical_jacobians
from .entry import MODELS

TRIM_TOL = 1e-6          # |f(x_eq, u_eq)| accepted as an equilibrium [SI units per s]
GIVEN_TOL = 1e-3         # the same for a given u_eq (a table's float32 volts: ~2e-6 off)
INTEGRATED = (0, 1, 2, 5)  # X, Y, Z, psi: the states full12i integrates


class LinearModel(NamedTuple):
    """x~' = A x~ + B u~ about (x_eq, u_eq) (eq. 4.15)."""
    model: str
    A: np.ndarray
    B: np.ndarray
    x_eq: np.ndarray
    u_eq: np.ndarray
    trim_residual: float      # |f(x_eq, u_eq)|_inf


def dynamics(name: str, vehicle: VehicleModel):
    """f(x, u) of the named model (full12i: of its first 12 states)."""
    if name == "attitude6":
        return lambda x, u: attitude_dynamics(vehicle, x, u)
    if name in ("full12", "full12i"):
        return lambda x, u: full_dynamics(vehicle, x, u)
    raise ValueError(f"unknown model {name!r}; known: {', '.join(MODELS)}")


def trim(name: str, vehicle: VehicleModel, x_eq) -> tuple[np.ndarray, float]:
    """(u_eq, residual): the volts that hold x_eq (seed: lsqnonlin on eq. 3.37 / 3.36)."""
    from scipy.optimize import least_squares
    f = dynamics(name, vehicle)
    x = np.asarray(x_eq, dtype=float)[:12 if name != "attitude6" else 6]
    u0 = np.array(vehicle.hover_volts(), dtype=float)
    if name == "attitude6":
        return u0, float(np.max(np.abs(f(x, u0))))
    sol = least_squares(lambda u: f(x, u), u0, xtol=1e-14, ftol=1e-14, gtol=1e-14)
    u = sol.x
    return u, float(np.max(np.abs(f(x, u))))


def linearize(name: str, vehicle: VehicleModel, x_eq, u_eq=None) -> LinearModel:
    """A, B of model ``name`` at x_eq (u_eq: trimmed when not given).

    Raises
    ------
    ValueError
        Unknown model, x_eq of the wrong length, or a full12 x_eq that no volts hold.
    """
    n = len(MODELS.get(name, ()))
    if not n:
        raise ValueError(f"unknown model {name!r}; known: {', '.join(MODELS)}")
    x = np.asarray(x_eq, dtype=float).reshape(-1)
    if x.size != n:
        raise ValueError(f"x_eq has {x.size} values, {name} has {n} states")
    if u_eq is None:
        u, res = trim(name, vehicle, x)
    else:
        u = np.asarray(u_eq, dtype=float).reshape(4)
        res = float(np.max(np.abs(dynamics(name, vehicle)(x[:min(n, 12)], u))))
    if res > (TRIM_TOL if u_eq is None else GIVEN_TOL):
        # The hint names the model's own condition: an attitude6 reference may be tilted
        # (sec. 6.2.1), so "level and at rest" was wrong for it; it needs zero rates (and,
        # with a given u_eq, equal volts).
        why = ("an attitude reference must have P = Q = R = 0 and equal motor volts"
               if name == "attitude6" else "a full-model reference must be level and at rest")
        raise ValueError(f"{name} x_eq is not an equilibrium: |f(x_eq, u_eq)| = {res:.3g} "
                         f"({why})")
    core = 6 if name == "attitude6" else 12
    A, B = numerical_jacobians(dynamics(name, vehicle), x[:core], u)
    if name == "full12i":
        A = np.block([[A, np.zeros((12, 4))], [np.zeros((4, 16))]])
        for row, state in enumerate(INTEGRATED):
            A[12 + row, state] = 1.0
        B = np.vstack([B, np.zeros((4, 4))])
    return LinearModel(name, A, B, x, u, res)


def ctrb_rank(lin: LinearModel) -> int:
    """rank [B AB ... A^(n-1) B] (eq. 6.9 / 6.28)."""
    import control
    return int(np.linalg.matrix_rank(control.ctrb(lin.A, lin.B)))
