"""Hover linearisation of the seed model by central differences (Velosa 2011, sec. 4.2.2).

The nonlinear models are those of Velosa 2011 ch. III in the state orders of
DESIGN.md, with the input u = the four ESC command voltages [V1 V2 V3 V4]
(seed 001 L937; absolute volts, not deviations):

* full, eq. 3.37: x = [X Y Z phi theta psi U V W P Q R] (NED position, Z-Y-X
  Euler angles, FRD body velocities and rates);
* attitude, eq. 3.36: x = [phi theta psi P Q R].

Forces come from the firmware's ``VehicleModel`` (bench fit F_i = (c_i V_i - V0_i) g,
eq. 3.44) and the "+" mixing of eq. 3.46, M_x = (F4 - F2) d, M_y = (F1 - F3) d,
M_z = (F2 + F4 - F1 - F3) K_MF. Like the seed the design model has no drag and no
rotor inertia.

A and B are the Jacobians df/dx, df/du at (x_eq, u_eq) by the central difference
f'(x0) = (f(x0 + h) - f(x0 - h)) / 2h with h = 1e-5 (eq. 4.14). The linear model is
in deviations x~ = x - x_eq, u~ = u - u_eq (eq. 4.15). ``hover_ab_closed_form``
gives the same matrices in closed form (Annex B.1 of the seed) for the tests.

``expm`` and ``zoh`` discretise a linear model in plain numpy: the boot's checks (a stored
gain table's stability at the loop period) and the estimator's design run at every start-up,
and importing scipy for one matrix exponential costs more than the whole start-up may.
"""
from __future__ import annotations

import math
from typing import Callable, NamedTuple, Sequence

import numpy as np

from ..model import VehicleModel

H_DIFF = 1e-5          # seed 001 eq. 4.14
# Higham 2005, "The scaling and squaring method for the matrix exponential revisited":
# the [13/13] Pade coefficients b_0..b_13 (over b_0, so that e^0 = I exactly) and the 1-norm
# up to which it needs no scaling
_PADE13 = tuple(b / 64764752532480000.0 for b in (
    64764752532480000.0, 32382376266240000.0, 7771770303897600.0, 1187353796428800.0,
    129060195264000.0, 10559470521600.0, 670442572800.0, 33522128640.0, 1323241920.0,
    40840800.0, 960960.0, 16380.0, 182.0, 1.0))
_THETA13 = 5.371920351148152


class LinearModel(NamedTuple):
    """x~' = A x~ + B u~ about (x_eq, u_eq)."""
    A: np.ndarray
    B: np.ndarray
    x_eq: np.ndarray
    u_eq: np.ndarray


def motor_wrench(model: VehicleModel, volts: Sequence[float]) -> tuple[float, float, float, float]:
    """(total thrust T [N, up], M_x, M_y, M_z [N m, FRD]) of the "+" frame (eq. 3.44-3.46)."""
    f1, f2, f3, f4 = (model.thrust_n(i, float(volts[i])) for i in range(4))
    d, k = model.arm_m, model.k_mf_m
    return f1 + f2 + f3 + f4, (f4 - f2) * d, (f1 - f3) * d, (f2 + f4 - f1 - f3) * k


def full_dynamics(model: VehicleModel, x: Sequence[float], u: Sequence[float]) -> np.ndarray:
    """dx/dt of eq. 3.37 in the order [X Y Z phi theta psi U V W P Q R] (no drag)."""
    _, _, _, phi, th, psi, U, V, W, P, Q, R = (float(v) for v in x)
    thrust, mx, my, mz = motor_wrench(model, u)
    m, g = model.mass_kg, model.g
    ixx, iyy, izz = model.inertia_kg_m2
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st, tt = math.cos(th), math.sin(th), math.tan(th)
    cp, sp = math.cos(psi), math.sin(psi)
    return np.array([
        ct * cp * U + (sf * st * cp - cf * sp) * V + (cf * st * cp + sf * sp) * W,
        ct * sp * U + (cf * cp + sf * st * sp) * V + (st * cf * sp - sf * cp) * W,
        -st * U + sf * ct * V + ct * cf * W,
        P + Q * tt * sf + R * tt * cf,
        Q * cf - R * sf,
        Q * sf / ct + R * cf / ct,
        -g * st - Q * W + R * V,                      # F_px = 0 (eq. 3.9)
        g * ct * sf - R * U + P * W,                  # F_py = 0
        -thrust / m + g * ct * cf - P * V + Q * U,    # F_pz = -(F1 + .. + F4)
        mx / ixx - R * Q * (izz - iyy) / ixx,
        my / iyy - Q * P * (ixx - izz) / iyy,
        mz / izz - P * Q * (iyy - ixx) / izz,
    ])


def attitude_dynamics(model: VehicleModel, x: Sequence[float], u: Sequence[float]) -> np.ndarray:
    """dx/dt of eq. 3.36 in the order [phi theta psi P Q R]."""
    full = np.zeros(12)
    full[3:6] = x[0:3]
    full[9:12] = x[3:6]
    return full_dynamics(model, full, u)[[3, 4, 5, 9, 10, 11]]


def numerical_jacobians(f: Callable[[np.ndarray, np.ndarray], np.ndarray], x_eq: Sequence[float],
                        u_eq: Sequence[float], h: float = H_DIFF) -> tuple[np.ndarray, np.ndarray]:
    """A = df/dx, B = df/du at (x_eq, u_eq) by central differences (eq. 4.11-4.14)."""
    x0 = np.asarray(x_eq, dtype=float)
    u0 = np.asarray(u_eq, dtype=float)
    n, m = x0.size, u0.size
    A = np.empty((n, n))
    B = np.empty((n, m))
    for j in range(n):
        dx = np.zeros(n)
        dx[j] = h
        A[:, j] = (f(x0 + dx, u0) - f(x0 - dx, u0)) / (2.0 * h)
    for j in range(m):
        du = np.zeros(m)
        du[j] = h
        B[:, j] = (f(x0, u0 + du) - f(x0, u0 - du)) / (2.0 * h)
    return A, B


def hover_linearization(model: VehicleModel, x_eq: Sequence[float] | None = None,
                        u_eq: Sequence[float] | None = None, h: float = H_DIFF) -> LinearModel:
    """12-state A, B of eq. 3.37 at hover (default x_eq = 0, u_eq = model.hover_volts())."""
    x0 = np.zeros(12) if x_eq is None else np.asarray(x_eq, dtype=float)
    u0 = np.asarray(model.hover_volts() if u_eq is None else u_eq, dtype=float)
    A, B = numerical_jacobians(lambda x, u: full_dynamics(model, x, u), x0, u0, h)
    return LinearModel(A, B, x0, u0)


def attitude_linearization(model: VehicleModel, x_eq: Sequence[float] | None = None,
                           u_eq: Sequence[float] | None = None, h: float = H_DIFF) -> LinearModel:
    """6-state A, B of eq. 3.36 (seed 001 eq. 6.24-6.27; default: hover)."""
    x0 = np.zeros(6) if x_eq is None else np.asarray(x_eq, dtype=float)
    u0 = np.asarray(model.hover_volts() if u_eq is None else u_eq, dtype=float)
    A, B = numerical_jacobians(lambda x, u: attitude_dynamics(model, x, u), x0, u0, h)
    return LinearModel(A, B, x0, u0)


def hover_ab_closed_form(model: VehicleModel) -> tuple[np.ndarray, np.ndarray]:
    """The hover A, B of seed 001 Annex B.1 in closed form (for checking the differences).

    A: X'=U, Y'=V, Z'=W, phi'=P, theta'=Q, psi'=R, U' = -g theta, V' = +g phi.
    B: W' row -c_i g/m; P' row c_i g d/Ixx [0 -1 0 1]; Q' row c_i g d/Iyy [1 0 -1 0];
    R' row c_i g K_MF/Izz [-1 1 -1 1].
    """
    g, m, d, k = model.g, model.mass_kg, model.arm_m, model.k_mf_m
    ixx, iyy, izz = model.inertia_kg_m2
    c = np.asarray(model.c_kgf_per_v, dtype=float)
    A = np.zeros((12, 12))
    for i in range(6):
        A[i, i + 6] = 1.0
    A[6, 4] = -g
    A[7, 3] = g
    B = np.zeros((12, 4))
    B[8] = -c * g / m
    B[9] = c * g * d / ixx * np.array([0.0, -1.0, 0.0, 1.0])
    B[10] = c * g * d / iyy * np.array([1.0, 0.0, -1.0, 0.0])
    B[11] = c * g * k / izz * np.array([-1.0, 1.0, -1.0, 1.0])
    return A, B


def expm(M) -> np.ndarray:
    """e^M of a square matrix: [13/13] Pade approximant with scaling and squaring (Higham
    2005, Algorithm 2.3 at degree 13), accurate to a few ulps as ``scipy.linalg.expm``."""
    A = np.array(M, dtype=float)
    if A.ndim != 2 or A.shape[0] != A.shape[1] or not np.all(np.isfinite(A)):
        raise ValueError(f"expm needs a finite square matrix, got shape {A.shape}")
    norm = float(np.linalg.norm(A, 1))
    s = max(0, int(math.ceil(math.log2(norm / _THETA13)))) if norm > _THETA13 else 0
    A = A / 2.0 ** s
    b = _PADE13
    ident = np.eye(A.shape[0])
    A2 = A @ A
    A4 = A2 @ A2
    A6 = A4 @ A2
    U = A @ (A6 @ (b[13] * A6 + b[11] * A4 + b[9] * A2)
             + b[7] * A6 + b[5] * A4 + b[3] * A2 + b[1] * ident)
    V = A6 @ (b[12] * A6 + b[10] * A4 + b[8] * A2) + b[6] * A6 + b[4] * A4 + b[2] * A2 + b[0] * ident
    E = np.linalg.solve(V - U, V + U)
    for _ in range(s):
        E = E @ E
    return E


def zoh(A, B, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """(Phi, Gamma) of x' = A x + B u with u held over each period dt (zero-order hold):
    e^([[A, B], [0, 0]] dt) = [[Phi, Gamma], [0, I]] (as ``control.c2d(..., "zoh")``)."""
    A = np.atleast_2d(np.asarray(A, dtype=float))
    B = np.atleast_2d(np.asarray(B, dtype=float))
    n, m = B.shape
    if A.shape != (n, n):
        raise ValueError(f"A {A.shape} and B {B.shape} do not fit")
    if not dt > 0.0:
        raise ValueError(f"dt must be > 0, got {dt}")
    E = expm(np.block([[A, B], [np.zeros((m, n + m))]]) * dt)
    return E[:n, :n], E[:n, n:]
