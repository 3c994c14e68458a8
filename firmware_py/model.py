"""The vehicle model the firmware designs and estimates with (from parameters, never from the plant).

Seed 001 ch. III: per-motor bench fit F_i = (c_i V_i - V0_i) g [N] for the ESC
input voltage V_i in [0, 5] V, "+" frame in seed numbering (1 front, 2 right,
3 back, 4 left), M_x = (F4 - F2) d, M_y = (F1 - F3) d,
M_z = (F2 + F4 - F1 - F3) K_MF (eq. 3.46). State order of the full model:
[X, Y, Z, phi, theta, psi, U, V, W, P, Q, R] (NED position, Z-Y-X Euler angles,
body velocities, body rates), attitude model [phi, theta, psi, P, Q, R].
"""
from __future__ import annotations

from dataclasses import dataclass

from quadsitl_common.esc import V_MAX, V_MIN

GRAVITY_M_S2 = 9.80665
FULL_STATE = ("X", "Y", "Z", "phi", "theta", "psi", "U", "V", "W", "P", "Q", "R")
ATTITUDE_STATE = ("phi", "theta", "psi", "P", "Q", "R")


@dataclass(frozen=True)
class VehicleModel:
    mass_kg: float
    inertia_kg_m2: tuple[float, float, float]      # Ixx, Iyy, Izz (diagonal, eq. 3.50)
    arm_m: float                                   # d_cg
    k_mf_m: float                                  # K_MF, yaw torque per newton of thrust
    c_kgf_per_v: tuple[float, float, float, float]
    v0_kgf: tuple[float, float, float, float]
    g: float = GRAVITY_M_S2

    def thrust_n(self, i: int, volts: float) -> float:
        """Bench fit of motor i (0-based), zero in the dead zone (eq. 3.44)."""
        return max(self.c_kgf_per_v[i] * volts - self.v0_kgf[i], 0.0) * self.g

    def volts_for_thrust(self, i: int, thrust_n: float) -> float:
        """Inverse of the bench fit, clamped to the ESC input range."""
        v = (max(thrust_n, 0.0) / self.g + self.v0_kgf[i]) / self.c_kgf_per_v[i]
        return min(max(v, V_MIN), V_MAX)

    def hover_volts(self) -> tuple[float, float, float, float]:
        """u_eq at hover: each motor carries a quarter of the weight (seed 001 eq. 5.4-5.5)."""
        share = self.mass_kg * self.g / 4.0
        return tuple(self.volts_for_thrust(i, share) for i in range(4))


DEFAULT_MODEL = VehicleModel(0.540, (0.0081, 0.0081, 0.0162), 0.38, 0.014,
                             (0.398,) * 4, (1.00,) * 4)
