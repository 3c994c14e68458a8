"""Seed 001's parameter preset and reference states (Velosa 2011, ch. III and VI).

``SEED001`` is the seed's model as printed: m = 0.540 kg, I = diag(0.0081, 0.0081, 0.0162)
kg m^2 (eq. 3.50), d_cg = 0.38 m (3.53), K_MF = 0.014 m (3.41), F_i = (c V_i - V0) g with
c = 0.398, V0 = 1.00 (eq. 3.44, sec. 5.3) and g = 9.81 (the seed's value; the project's
airframes use 9.80665). Its hover volts are (m/4 + V0)/c = 2.85176 V.

``SEED001_ANNEX_B`` takes the printed hover voltage 2.852 V as exact, c = (m/4 + V0)/2.852
= 0.397966: the annex-B 12-state tables are about 0.008 % below the c = 0.398 values, and
this c reproduces them (docs/notes/control_spec.md A3). Each design result names its preset.

The reference states are the seed's programmed references: attitude (6-state) eq. 6.16-6.19
with u_eq 2.852 V on every motor (6.20-6.23); position and attitude (12-state) eq. 6.1-6.4
(hover at 1 m, 1 m forward, 1 m right, climb to 3 m) with u_eq the hover volts (6.5-6.8).
"""
from __future__ import annotations

import numpy as np

from ...model import VehicleModel

SEED_G = 9.81
SEED_HOVER_V = 2.852                      # eq. 5.4-5.5, printed
_M, _V0 = 0.540, 1.00

SEED001 = VehicleModel(_M, (0.0081, 0.0081, 0.0162), 0.38, 0.014, (0.398,) * 4, (_V0,) * 4,
                       g=SEED_G)
SEED001_ANNEX_B = VehicleModel(_M, (0.0081, 0.0081, 0.0162), 0.38, 0.014,
                               ((_M / 4 + _V0) / SEED_HOVER_V,) * 4, (_V0,) * 4, g=SEED_G)
PRESETS = {"seed001": SEED001, "seed001-annexb": SEED001_ANNEX_B}

ATTITUDE_REFS: dict[str, tuple[float, ...]] = {        # [phi theta psi P Q R], rad, rad/s
    "1": (0.0, -0.1, 0.0, 0.0, 0.0, 0.0),              # eq. 6.16: nose down ~6 deg
    "2": (0.0, 0.0, 0.1, 0.0, 0.0, 0.0),               # eq. 6.17: yaw right ~6 deg
    "3": (0.1, 0.1, -0.1, 0.0, 0.0, 0.0),              # eq. 6.18
    "4": (-0.1, 0.0, 0.0, 0.0, 0.0, 0.0),              # eq. 6.19: roll left ~6 deg
    "hover": (0.0,) * 6,
}
FULL_REFS: dict[str, tuple[float, ...]] = {            # [X Y Z phi theta psi U V W P Q R]
    "1": (0.0, 0.0, -1.0) + (0.0,) * 9,                # eq. 6.1: hover at 1 m
    "2": (1.0, 0.0, -1.0) + (0.0,) * 9,                # eq. 6.2: 1 m forward
    "3": (1.0, 1.0, -1.0) + (0.0,) * 9,                # eq. 6.3: 1 m right
    "4": (1.0, 1.0, -3.0) + (0.0,) * 9,                # eq. 6.4: climb to 3 m
    "hover": (0.0,) * 12,
}
SEGMENT_S = 5.0                                        # sec. 6.1.1 / 6.2.1: 5 s per reference
INITIAL_PERTURBATION = 0.10                            # x0 = x_eq,1 + 0.10 x_eq,1
BAR_SHALOM_M = (1.0, 0.8, 0.6, 1.0)                    # eq. 6.46
BAR_SHALOM_ALPHA = 3.0                                 # eq. 6.44
BK_TAU_ATTITUDE_S = 0.25                               # sec. 6.2.7
BK_TAU_FULL_S = (0.8, 2.0)                             # sec. 6.1.4
SEED_R = 0.04                                          # eq. 6.31: Bryson, 5 V maximum
SEED_Q_ATTITUDE = (1.0, 1.0, 1.0, 1.6211, 1.6211, 1.0)  # eq. 6.31, Q_optima
SEED_POLES_ATTITUDE = (-0.5294, -1649.1, -1649.1, -42.961, -0.1250, -0.5294)  # eq. 6.32


def reference_states(model: str, names) -> list[tuple[str, np.ndarray]]:
    """[(name, x_eq)] of the named references ('1'..'4' or 'hover') for ``model``."""
    table = ATTITUDE_REFS if model == "attitude6" else FULL_REFS
    out = []
    for name in names:
        if name not in table:
            raise ValueError(f"unknown reference {name!r} for {model}; known: {', '.join(table)}")
        x = np.array(table[name], dtype=float)
        if model == "full12i":
            x = np.concatenate([x, np.zeros(4)])
        out.append((name, x))
    return out
