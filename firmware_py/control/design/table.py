"""Design a scheduled gain table: one entry per reference state, by one method.

``design_table(model, method, refs, vehicle, ...)`` linearises the named model at each
reference (``models.linearize``), designs K by the method (``methods``) and returns the
entries with their ``Design`` results. Defaults follow the seed where it gives them:

========== ====================================================================
lqr        attitude6: R = 0.04 I (Bryson, 5 V, eq. 6.31), Q given or by pole assignment on
           eq. 6.32's poles (each reference starts from the previous one's Q); full12:
           Q given or Bryson from the physical maxima below, R from their volt maximum
elkrief    lambda* = max(mu_bar, mu_under) + 1 (sec. 6.2.5)
bar-shalom Elkrief's P with M = diag(1.0, 0.8, 0.6, 1.0) (eq. 6.46) unless given; a
           table for M from the packs in flight (GT_BS_PACKS = 1) is designed with M = I,
           since the firmware multiplies the stored K by the packs' m_i
batz-kleinman tau = 0.25 s (attitude6, sec. 6.2.7), 0.8 s (full12, sec. 6.1.4)
gramian    feedback horizon T = tau (same defaults); in flight the firmware steers
           to each new reference in GRAM_T seconds (eq. 4.43) and tracks with K
dlqr       control.dlqr at the loop period, Bryson weights from physical maxima
lqi        dlqr on full12i (integrators on X, Y, Z, psi)
========== ====================================================================
"""
from __future__ import annotations

import math
from typing import NamedTuple, Sequence

import numpy as np

from ...model import VehicleModel
from . import methods
from .entry import GainEntry, METHODS, MODELS
from .models import LinearModel, linearize
from .presets import (BAR_SHALOM_M, BK_TAU_ATTITUDE_S, BK_TAU_FULL_S, SEED_POLES_ATTITUDE,
                      SEED_R, reference_states)

DEG = math.pi / 180.0
U_MAX_V = 5.0                    # ESC maximum: Bryson R of the seed (eq. 6.31)


class Maxima(NamedTuple):
    """Physical Bryson maxima (what each deviation may reach before it costs as much as the
    largest allowed voltage change), SI units."""
    pos_m: float = 0.30
    alt_m: float = 0.15
    ang_rad: float = 12.0 * DEG
    yaw_rad: float = 15.0 * DEG
    vel_m_s: float = 1.0
    vz_m_s: float = 0.5
    rate_rad_s: float = 90.0 * DEG
    yaw_rate_rad_s: float = 45.0 * DEG
    int_pos_m_s: float = 0.25
    int_alt_m_s: float = 0.10
    int_yaw_rad_s: float = 17.0 * DEG
    volt_v: float = 0.3

    def state(self, model: str) -> np.ndarray:
        if model == "attitude6":
            return np.array([self.ang_rad, self.ang_rad, self.yaw_rad,
                             self.rate_rad_s, self.rate_rad_s, self.yaw_rate_rad_s])
        full = [self.pos_m, self.pos_m, self.alt_m, self.ang_rad, self.ang_rad, self.yaw_rad,
                self.vel_m_s, self.vel_m_s, self.vz_m_s,
                self.rate_rad_s, self.rate_rad_s, self.yaw_rate_rad_s]
        if model == "full12i":
            full += [self.int_pos_m_s, self.int_pos_m_s, self.int_alt_m_s, self.int_yaw_rad_s]
        return np.array(full)


class TableEntry(NamedTuple):
    at: str                  # reference name ("1".."4", "hover")
    entry: GainEntry
    design: methods.Design
    lin: LinearModel


def _sched(model: str, refs: Sequence[str]) -> tuple[int, ...]:
    """The states that tell the entries apart: attitude6 its roll and pitch (A depends on them,
    not on yaw, eq. 6.24-6.27), full12 its position; a single hover entry applies everywhere
    (position and yaw come from the reference at run time)."""
    if list(refs) == ["hover"]:
        return ()
    return (0, 1) if model == "attitude6" else (0, 1, 2)


def design_table(model: str, method: str, refs: Sequence[str], vehicle: VehicleModel, *,
                 tau: float | None = None, q_diag=None, r_diag=None, m_diag=None,
                 lam: float | None = None, dt: float = 0.0025,
                 maxima: Maxima = Maxima(), poles=None) -> list[TableEntry]:
    """Entries of ``model`` designed by ``method`` at each named reference.

    Raises
    ------
    ValueError
        Unknown model/method/reference, a combination that does not exist (lqi is full12i),
        or a design that fails (e.g. no diagonal Q places the poles).
    """
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; known: {', '.join(METHODS)}")
    if model not in MODELS:
        raise ValueError(f"unknown model {model!r}; known: {', '.join(MODELS)}")
    if method == "lqi":
        if model == "attitude6":
            raise ValueError("lqi integrates X, Y, Z and psi: it is a full12 design (model full12i)")
        model = "full12i"
    elif model == "full12i" and method != "dlqr":
        raise ValueError("full12i (integral action) is designed by lqi/dlqr")
    n = len(MODELS[model])
    R = np.asarray(r_diag, dtype=float) if r_diag is not None else None
    if tau is None:
        tau = BK_TAU_ATTITUDE_S if model == "attitude6" else BK_TAU_FULL_S[0]
    out: list[TableEntry] = []
    q_prev = None
    sched = _sched(model, refs)
    for name, x_eq in reference_states(model, refs):
        lin = linearize(model, vehicle, x_eq)
        if method == "lqr":
            Rm = R if R is not None else np.full(4, SEED_R)
            if q_diag is not None:
                d = methods.lqr(lin, q_diag, Rm)
            elif model == "attitude6":
                d = methods.lqr_poles(lin, poles if poles is not None else SEED_POLES_ATTITUDE,
                                      Rm, q0=q_prev)
                q_prev = d.info["Q"]
            else:              # Bryson on the physical maxima, Q and R alike (as dlqr)
                Rm = R if R is not None else np.full(4, 1.0 / maxima.volt_v ** 2)
                d = methods.lqr(lin, np.diag(methods.bryson(maxima.state(model))), Rm)
        elif method == "elkrief":
            d = methods.elkrief(lin, lam)
        elif method == "bar-shalom":
            d = methods.bar_shalom(lin, m_diag if m_diag is not None else BAR_SHALOM_M, lam)
        elif method == "batz-kleinman":
            d = methods.batz_kleinman(lin, tau)
        elif method == "gramian":
            d = methods.gramian(lin, tau)
        else:                                   # dlqr, lqi
            Q = np.asarray(q_diag, dtype=float) if q_diag is not None else \
                np.diag(methods.bryson(maxima.state(model)))
            Rm = R if R is not None else np.full(4, 1.0 / maxima.volt_v ** 2)
            d = methods.dlqr(lin, dt, Q, Rm)
        if d.K.shape != (4, n):
            raise AssertionError(f"{method} gave K {d.K.shape}")
        entry = GainEntry(method=method, model=model, x_eq=lin.x_eq.copy(), u_eq=lin.u_eq.copy(),
                          K=np.asarray(d.K, dtype=float), sched=sched)
        out.append(TableEntry(name, entry, d, lin))
    return out


def stability_margin(entry: GainEntry, vehicle: VehicleModel, dt: float) -> float:
    """Largest |z| of the closed loop at the loop period (ZOH model at the entry's x_eq):
    < 1 means the entry is stable as the firmware flies it. Used to validate a new table."""
    lin = linearize(entry.model, vehicle, entry.x_eq, entry.u_eq)
    Phi, Gam = methods.discretize(lin, dt)
    z = np.linalg.eigvals(Phi - Gam @ np.asarray(entry.K, dtype=float))
    return float(np.max(np.abs(z)))
