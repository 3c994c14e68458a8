"""Motor layout tables. A frame is data: one row per motor, not a code path.

Each row gives the motor's position in the body frame (FRD, as a fraction of the
arm length so one table serves every airframe) and its spin direction seen from
above. A rotor pushes along -z (up); a CCW rotor's reaction torque yaws the body
clockwise (+z FRD), which reproduces the signs of Velosa 2011 eq. 3.46:
    M_x = (F4 - F2) d,  M_y = (F1 - F3) d,  M_z = (F2 + F4 - F1 - F3) K_MF.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

CW, CCW = -1, +1


@dataclass(frozen=True)
class MotorRow:
    index: int          # seed numbering, 1-based
    x_per_arm: float    # forward position / arm length
    y_per_arm: float    # right position / arm length
    spin: int           # CW (-1) or CCW (+1) seen from above


_S = math.sqrt(0.5)
FRAMES: dict[str, tuple[MotorRow, ...]] = {
    # seed 001 fig. 3.1.3: 1 front (CW), 2 right (CCW), 3 back (CW), 4 left (CCW)
    "+": (MotorRow(1, 1.0, 0.0, CW), MotorRow(2, 0.0, 1.0, CCW),
          MotorRow(3, -1.0, 0.0, CW), MotorRow(4, 0.0, -1.0, CCW)),
    # the same numbering turned 45 deg: 1 front-right, 2 back-right, 3 back-left, 4 front-left
    "x": (MotorRow(1, _S, _S, CW), MotorRow(2, -_S, _S, CCW),
          MotorRow(3, -_S, -_S, CW), MotorRow(4, _S, -_S, CCW)),
}


def get_frame(name: str) -> tuple[MotorRow, ...]:
    try:
        return FRAMES[name]
    except KeyError:
        raise ValueError(f"unknown frame {name!r}; choose one of {sorted(FRAMES)}") from None


@dataclass(frozen=True)
class Mixer:
    """Per-motor thrust [N] -> body force/torque, from a frame table and the arm geometry."""
    rows: tuple[MotorRow, ...]
    arm_m: float
    k_mf_m: float       # reaction torque per unit thrust [N m / N] (eq. 3.41)

    def wrench(self, thrust_n) -> tuple[float, float, float, float]:
        """Return (F_z [N, FRD, so negative is up], M_x, M_y, M_z [N m])."""
        fz = mx = my = mz = 0.0
        d, k = self.arm_m, self.k_mf_m
        for row, t in zip(self.rows, thrust_n):
            fz -= t
            mx -= row.y_per_arm * d * t      # r x F with F = (0, 0, -t)
            my += row.x_per_arm * d * t
            mz += row.spin * k * t
        return fz, mx, my, mz
