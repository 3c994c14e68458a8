"""LQR design with the Bryson rule (Velosa 2011, sec. 4.2 and 6.2.4).

Cost J = int(x'Qx + u'Ru) dt (eq. 4.2), K = R^-1 B'P with P the CARE solution
(eq. 4.3-4.4), solved by ``control.lqr``. Bryson's rule (sec. 4.2.3.1, eq. 4.17-4.18):
Q = diag(1/x_i,max^2), R = diag(1/u_i,max^2); with the ESC limit u_max = 5 V,
R = 0.04 I (eq. 6.31). The law that uses K is u = u_eq - K (x - x_eq) (eq. 6.30,
see ``state_feedback.py``).

x_max is a design weight, not a flight limit. The seed airframe is very lively
(183 rad/s^2 of roll acceleration per volt, B row P), so small rate "maxima" put a
pole near -1650 rad/s (the seed's own attitude design, eq. 6.32), which neither a
400 Hz loop nor a 20 ms rotor lag can realise. ``DEFAULT_X_MAX`` is therefore chosen the
seed's other way, by pole assignment (sec. 4.2.3.2): ``hover_maxima_for_poles``
solves for the diagonal Q that places the hover poles where the inspection specs
and the rotor lag want them, and states it as Bryson maxima.
"""
from __future__ import annotations

import math
from typing import Mapping, NamedTuple, Sequence

import control
import numpy as np

from ..model import ATTITUDE_STATE, FULL_STATE, VehicleModel
from ..storage.gains import GainEntry
from .linearize import attitude_linearization, hover_linearization

U_MAX_V = 5.0                                    # seed 001 sec. 4.2.3.1: ESC maximum
DEG = math.pi / 180.0

# Group keys of the 12-state x_max (the LQR_MAX_* parameters, SI units here).
X_MAX_KEYS = ("pos", "alt", "ang", "yaw", "vel", "rate")
LEAD_X_MAX = {"pos": 0.5, "alt": 0.3, "ang": 15 * DEG, "yaw": 30 * DEG,
              "vel": 1.0, "rate": 45 * DEG}
"""The first parameter defaults (LQR_MAX_*). Closed loop (continuous, no lag) has a
pair at -1648.5 rad/s (roll/pitch rate) and -72 rad/s (climb): at 400 Hz the
discrete rate loop has a pole at z = 1 - 1648.5 * 0.0025 = -3.1, i.e. it is unstable."""

DEFAULT_X_MAX = {"pos": 90.0, "alt": 8.0, "ang": 2000 * DEG, "yaw": 200 * DEG,
                 "vel": 150.0, "rate": 15000 * DEG}
"""Recommended defaults: the Bryson form of the weights that put the hover poles at
translational omega 2 rad/s zeta 0.9, attitude omega 6 rad/s zeta 0.8, altitude and
yaw omega 3 rad/s (``hover_maxima_for_poles``, rounded). Closed loop with R = 0.04 I
(continuous, DEFAULT_MODEL): X/Y -1.83 +- 0.79j, roll/pitch -4.74 +- 3.60j,
Z -2.14 +- 2.11j, yaw -2.20 +- 2.20j. At 400 Hz with a 20 ms rotor lag every mode keeps
zeta >= 0.7 (the lag adds real poles near -32 and -45 rad/s). The huge "maxima" are
the price of R = 0.04 I on this airframe: every x_max / 100 with u_max = 0.05 V gives
the same K."""

SEED_ATTITUDE_X_MAX = (85 * DEG, 85 * DEG, 2 * math.pi, 45 * DEG, 45 * DEG, 45 * DEG)
"""Bryson maxima that reproduce the seed's lambda_spec (eq. 6.32) with R = 0.04 I
(control_spec.md A5; the seed prints the eigenvalues, not the maxima)."""


class LqrResult(NamedTuple):
    K: np.ndarray          # (m, n) gain
    S: np.ndarray          # CARE solution
    E: np.ndarray          # closed-loop eigenvalues of A - B K
    Q: np.ndarray
    R: np.ndarray


def bryson_weights(x_max: Sequence[float], u_max: float | Sequence[float], m: int = 4
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Q = diag(1/x_max^2), R = diag(1/u_max^2) (eq. 4.17-4.18)."""
    xm = np.asarray(x_max, dtype=float)
    um = np.broadcast_to(np.asarray(u_max, dtype=float), (m,))
    if xm.ndim != 1 or not np.all(np.isfinite(xm)) or np.any(xm <= 0.0):
        raise ValueError(f"x_max must be positive and finite, got {x_max!r}")
    if not np.all(np.isfinite(um)) or np.any(um <= 0.0):
        raise ValueError(f"u_max must be positive and finite, got {u_max!r}")
    return np.diag(1.0 / xm ** 2), np.diag(1.0 / um ** 2)


def full_x_max(x_max: Mapping[str, float] | Sequence[float] | None) -> np.ndarray:
    """The 12 maxima in [X Y Z phi theta psi U V W P Q R] order.

    ``x_max`` is a 12-sequence, or a mapping with some of the group keys
    ``pos`` (X, Y) ``alt`` (Z) ``ang`` (phi, theta) ``yaw`` (psi) ``vel`` (U, V, W)
    ``rate`` (P, Q, R), SI units; missing keys take ``DEFAULT_X_MAX``, unknown keys raise.
    """
    if x_max is None:
        x_max = DEFAULT_X_MAX
    if isinstance(x_max, Mapping):
        unknown = set(x_max) - set(X_MAX_KEYS)
        if unknown:
            raise ValueError(f"unknown x_max keys {sorted(unknown)}; expected some of {X_MAX_KEYS}")
        g = {**DEFAULT_X_MAX, **x_max}
        return np.array([g["pos"], g["pos"], g["alt"], g["ang"], g["ang"], g["yaw"],
                         g["vel"], g["vel"], g["vel"], g["rate"], g["rate"], g["rate"]], dtype=float)
    xm = np.asarray(x_max, dtype=float)
    if xm.shape != (len(FULL_STATE),):
        raise ValueError(f"x_max must have {len(FULL_STATE)} entries, got shape {xm.shape}")
    return xm


def lqr_bryson(A: np.ndarray, B: np.ndarray, x_max: Sequence[float],
               u_max: float | Sequence[float] = U_MAX_V) -> LqrResult:
    """``control.lqr`` with Bryson weights."""
    Q, R = bryson_weights(x_max, u_max, B.shape[1])
    K, S, E = control.lqr(A, B, Q, R)
    return LqrResult(np.asarray(K), np.asarray(S), np.asarray(E), Q, R)


def design_hover_lqr(model: VehicleModel,
                     x_max: Mapping[str, float] | Sequence[float] | None = None,
                     u_max: float = U_MAX_V) -> GainEntry:
    """12-state hover LQR gain entry (seed 001 sec. 6.2.4 with Bryson weights).

    x_eq = zeros(12): the position and yaw of the equilibrium are the reference's,
    set at run time (``StateFeedback``); the hover model does not depend on them
    once position and velocity errors are taken in the heading frame.
    u_eq = ``model.hover_volts()`` (eq. 5.4-5.5).
    """
    lin = hover_linearization(model)
    res = lqr_bryson(lin.A, lin.B, full_x_max(x_max), u_max)
    return GainEntry(method="lqr", states="full12", x_eq=np.zeros(len(FULL_STATE)),
                     u_eq=np.asarray(lin.u_eq, dtype=float), K=res.K)


def design_attitude_lqr(model: VehicleModel, x_max: Sequence[float] = SEED_ATTITUDE_X_MAX,
                        u_max: float = U_MAX_V, x_eq: Sequence[float] | None = None
                        ) -> tuple[GainEntry, LqrResult]:
    """The seed's 6-state attitude LQR (eq. 6.24-6.32) at ``x_eq`` (default hover)."""
    xm = np.asarray(x_max, dtype=float)
    if xm.shape != (len(ATTITUDE_STATE),):
        raise ValueError(f"x_max must have {len(ATTITUDE_STATE)} entries, got shape {xm.shape}")
    lin = attitude_linearization(model, x_eq)
    res = lqr_bryson(lin.A, lin.B, xm, u_max)
    entry = GainEntry(method="lqr", states="att6", x_eq=np.asarray(lin.x_eq, dtype=float),
                      u_eq=np.asarray(lin.u_eq, dtype=float), K=res.K)
    return entry, res


def closed_loop_eigenvalues(A: np.ndarray, B: np.ndarray, K: np.ndarray) -> np.ndarray:
    """Eigenvalues of A - B K, sorted by real part (most negative first)."""
    e = np.linalg.eigvals(np.asarray(A) - np.asarray(B) @ np.asarray(K))
    return e[np.argsort(e.real)]


def hover_maxima_for_poles(model: VehicleModel, translational: tuple[float, float],
                           attitude: tuple[float, float], altitude_omega: float,
                           yaw_omega: float, u_max: float = U_MAX_V) -> dict[str, float]:
    """Bryson maxima that place the 12-state hover LQR poles (seed 001 sec. 4.2.3.2).

    At hover with R = r I the design splits into independent channels, each a chain
    of integrators y^(n) = b v with one input v and cost r_v v^2:

    * X (and Y): [X, U, theta, Q], X'''' = -g Q' = -2 g beta v, beta = c g d / Iyy,
      v = (V1 - V3) / 2, r_v = 2 r;
    * Z: [Z, W], W' = -4 (c g / m) v, v = the common volts, r_v = 4 r;
    * psi: [psi, R], R' = 4 gamma v, gamma = c g K_MF / Izz, r_v = 4 r.

    For such a chain the closed-loop polynomial obeys Delta(s) Delta(-s) = s^2n +
    (b^2 / r_v) sum_i (-1)^i q_i s^2i (symmetric root locus; q_i weighs the i-th
    derivative of y, so q_theta and q_Q enter divided by g^2), solved here for q given
    Delta(s). The X chain takes two pole pairs (omega, zeta), ``translational`` and
    ``attitude``, which fix q_X, q_U, q_theta and q_Q. Z and psi share q_U (one "vel")
    and q_Q (one "rate"), so only their omega is free and their damping follows
    (about 0.71 while those weights are as small as they come out here).
    Returns x_max = 1 / sqrt(q) in the keys of ``DEFAULT_X_MAX`` (SI units).
    """
    g, m = model.g, model.mass_kg
    c = float(np.mean(model.c_kgf_per_v))
    ixx, iyy, izz = model.inertia_kg_m2
    if not np.allclose(model.c_kgf_per_v, c) or not math.isclose(ixx, iyy):
        raise ValueError("hover_maxima_for_poles assumes equal motors and Ixx = Iyy")
    r = 1.0 / u_max ** 2
    (w1, z1), (w2, z2) = translational, attitude
    beta = c * g * model.arm_m / iyy
    kap = (2.0 * g * beta) ** 2 / (2.0 * r)
    c1 = 2.0 * w1 ** 2 * (1.0 - 2.0 * z1 ** 2)
    c2 = 2.0 * w2 ** 2 * (1.0 - 2.0 * z2 ** 2)
    q = {"pos": (w1 * w2) ** 4 / kap,
         "alt": altitude_omega ** 4 / ((4.0 * c * g / m) ** 2 / (4.0 * r)),
         "ang": g * g * (w1 ** 4 + w2 ** 4 + c1 * c2) / kap,
         "yaw": yaw_omega ** 4 / ((4.0 * c * g * model.k_mf_m / izz) ** 2 / (4.0 * r)),
         "vel": -(c1 * w2 ** 4 + c2 * w1 ** 4) / kap,
         "rate": -g * g * (c1 + c2) / kap}
    bad = [k for k, v in q.items() if not v > 0.0]
    if bad:
        raise ValueError(f"these poles need a negative weight on {bad}: add damping or move "
                         "the pairs further apart for a diagonal Q")
    return {k: 1.0 / math.sqrt(v) for k, v in q.items()}
