"""Control allocation for the "+" frame: thrust and torques -> per-motor force -> ESC volts.

Velosa 2011 eq. 3.45-3.46 (seed numbering 1 front, 2 right, 3 back, 4 left):

    T   = F1 + F2 + F3 + F4                 (total thrust, up)        [N]
    M_x = (F4 - F2) d                       (roll torque, FRD)        [N m]
    M_y = (F1 - F3) d                       (pitch torque)
    M_z = (F2 + F4 - F1 - F3) K_MF          (yaw torque)

The 4x4 mixing matrix is inverted once at construction. Forces are clamped to
[0, F_max] with F_max the bench-fit thrust at the 5 V ESC limit, then turned into
volts by inverting the bench fit (``VehicleModel.volts_for_thrust``, eq. 3.44).
Non-finite demands give the hover volts, flagged, and counted in ``fault_count``.
"""
from __future__ import annotations

import numpy as np

from quadsitl_common.esc import V_MAX

from ..model import VehicleModel
from .common import ControlOutput, all_finite


def mixing_matrix(model: VehicleModel) -> np.ndarray:
    """[T, M_x, M_y, M_z] = M @ [F1, F2, F3, F4] (eq. 3.45-3.46)."""
    d, k = model.arm_m, model.k_mf_m
    return np.array([[1.0, 1.0, 1.0, 1.0],
                     [0.0, -d, 0.0, d],
                     [d, 0.0, -d, 0.0],
                     [-k, k, -k, k]])


class PlusAllocator:
    def __init__(self, model: VehicleModel):
        self.model = model
        inv = np.linalg.inv(mixing_matrix(model))
        self._inv = tuple(tuple(float(v) for v in row) for row in inv)
        self.f_max_n = tuple(model.thrust_n(i, V_MAX) for i in range(4))
        self.hover_volts = tuple(float(v) for v in model.hover_volts())
        self._g = model.g
        self._v0 = tuple(model.v0_kgf)
        self._inv_c = tuple(1.0 / c for c in model.c_kgf_per_v)
        self.fault_count = 0

    def forces(self, thrust_n: float, mx_nm: float, my_nm: float, mz_nm: float
               ) -> tuple[list[float], bool]:
        """Per-motor forces [N] clamped to [0, F_max], and whether any was clamped."""
        out = []
        sat = False
        for row, fmax in zip(self._inv, self.f_max_n):
            f = row[0] * thrust_n + row[1] * mx_nm + row[2] * my_nm + row[3] * mz_nm
            if f < 0.0:
                f = 0.0
                sat = True
            elif f > fmax:
                f = fmax
                sat = True
            out.append(f)
        return out, sat

    def volts(self, thrust_n: float, mx_nm: float, my_nm: float, mz_nm: float) -> ControlOutput:
        """Thrust [N] and body torques [N m] -> ESC volts (eq. 3.44 inverted)."""
        if not all_finite((thrust_n, mx_nm, my_nm, mz_nm)):
            self.fault_count += 1
            return ControlOutput(self.hover_volts, False, True)
        forces, sat = self.forces(thrust_n, mx_nm, my_nm, mz_nm)
        g = self._g
        # volts_for_thrust inlined (the force is already in [0, F_max], so V is in [V0/c, 5])
        v = [min((f / g + v0) * ic, V_MAX) for f, v0, ic in zip(forces, self._v0, self._inv_c)]
        return ControlOutput((v[0], v[1], v[2], v[3]), sat, False)
