"""The controllability-Gramian steering of seed 001 (eq. 4.43-4.44), as the firmware flies it.

At a switch to a Gramian entry the law plans the minimum-energy transfer from the state error
x0 (deviation from the new entry's x_eq) to 0 in T seconds,

    u*(t) = -B' e^A'(t1 - t) Pc(T)^-1 (e^AT x0 - 0),

and each tick outputs u*(t) plus the entry's K acting on the distance to the planned state x*(t).
With w(t) = e^A'(t1 - t) c, dw/dt = -A'w, so a tick costs two small matrix products. The plan's
control is held over each tick at its mid-tick value -B' e^(-A' dt/2) w_k: held at the
start-of-tick value the zero-order hold drifts by O(dt/T) (a 1 m step ended 3.5 cm past the
target with T = 5 s; mid-tick, within 2 mm).
"""
from __future__ import annotations

import numpy as np

from ..model import VehicleModel
from .design.entry import GainEntry


class Plan:
    """One transfer: the costate-like w, the planned state x (deviation coordinates), ticks left."""
    __slots__ = ("w", "x", "ticks_left")

    def __init__(self, w: np.ndarray, x: np.ndarray, ticks: int):
        self.w, self.x, self.ticks_left = w, x, ticks

    @property
    def done(self) -> bool:
        return self.ticks_left <= 0


class GramianPlanner:
    """The matrices of one Gramian entry at the loop period (at build time, without scipy: arming
    stays quick)."""

    def __init__(self, entry: GainEntry, model: VehicleModel, *, dt_s: float, horizon_s: float):
        from .linearize import expm
        from .design.methods import controllability_gramian, discretize
        from .design.models import linearize
        lin = linearize(entry.model, model, entry.x_eq, entry.u_eq)
        Pc, eAT = controllability_gramian(lin, horizon_s)
        self._Pc_inv = np.linalg.inv(Pc)
        self._eAT = eAT
        self._G = expm(-lin.A.T * dt_s)
        self._Phi, self._Gam = discretize(lin, dt_s)
        self._B_T = lin.B.T @ expm(-lin.A.T * dt_s / 2.0)       # the mid-tick hold
        self._ticks = int(round(horizon_s / dt_s))

    def start(self, x0) -> Plan:
        """The plan from the error x0 to 0 in the horizon (eq. 4.43 with x1 = 0)."""
        x0 = np.asarray(x0, dtype=float)
        c = self._Pc_inv @ (self._eAT @ x0)
        return Plan(self._eAT.T @ c, x0, self._ticks)           # w = e^A'(t1 - t0) c

    def feedforward(self, plan: Plan) -> np.ndarray:
        """u*(t) of this tick, volts about u_eq."""
        return -(self._B_T @ plan.w)

    def advance(self, plan: Plan) -> None:
        """The planned state and w one tick on."""
        plan.x = self._Phi @ plan.x + self._Gam @ self.feedforward(plan)
        plan.w = self._G @ plan.w
        plan.ticks_left -= 1
