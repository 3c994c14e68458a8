"""The gain table: per reference state, x_eq, u_eq and K, stored in the EEPROM.

Seed 001 sec. 6.4: the gain matrices of every programmed reference are written to
the Arduino's EEPROM; the control law is u = u_eq - K (x_hat - x_eq) (eq. 6.30).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class GainEntry:
    method: str            # e.g. "lqr", "batz_kleinman" (<= 15 ASCII chars)
    states: str            # "full12" ([X Y Z phi theta psi U V W P Q R]) or "att6" ([phi theta psi P Q R])
    x_eq: np.ndarray       # shape (n,)
    u_eq: np.ndarray       # shape (m,), volts per motor
    K: np.ndarray          # shape (m, n)
