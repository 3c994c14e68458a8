"""One gain-table entry: the linear law u = u_eq - K (x - x_eq) about one reference state.

Seed 001 sec. 6.4: the gains of every programmed reference are kept in the EEPROM and the
firmware applies u = u_eq - K (x_hat - x_eq) (eq. 6.11 / 6.30). An entry is pure data; the
codec that puts a table into bytes is ``storage/gains.py``.

Models (state orders of DESIGN.md):

* ``attitude6``: [phi theta psi P Q R] (seed 001 eq. 3.36);
* ``full12``: [X Y Z phi theta psi U V W P Q R] (eq. 3.37);
* ``full12i``: ``full12`` followed by the integrals of the X, Y, Z and psi errors
  [iX iY iZ ipsi] (m s, rad s): integral action (LQI) that rejects constant forces.

``sched`` lists the state indices whose x_eq values schedule the entry: the firmware flies
the entry whose x_eq is nearest to the current reference in those states (empty: the
entry applies at every reference, e.g. a hover design whose position and yaw come from
the reference at run time).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ...model import ATTITUDE_STATE, FULL_STATE

INTEGRAL_STATE = ("iX", "iY", "iZ", "ipsi")
MODELS: dict[str, tuple[str, ...]] = {
    "attitude6": ATTITUDE_STATE,
    "full12": FULL_STATE,
    "full12i": FULL_STATE + INTEGRAL_STATE,
}
INPUTS = ("V1", "V2", "V3", "V4")     # ESC volts: 1 front, 2 right, 3 back, 4 left
METHODS = ("lqr", "elkrief", "bar-shalom", "batz-kleinman", "gramian", "dlqr", "lqi")


@dataclass(frozen=True)
class GainEntry:
    method: str                       # one of METHODS
    model: str                        # a key of MODELS
    x_eq: np.ndarray                  # (n,) reference state
    u_eq: np.ndarray                  # (m,) volts per motor at x_eq
    K: np.ndarray                     # (m, n)
    sched: tuple[int, ...] = field(default=())   # state indices that schedule this entry

    @property
    def states(self) -> tuple[str, ...]:
        return MODELS[self.model]
