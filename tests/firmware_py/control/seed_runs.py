"""Seed 001 sec. 6.1-6.2 flown in the plant: the 20 s programmable-reference runs.

The scheduled gain-table law (``firmware_py.control.scheduled``) flies the real nonlinear
plant (``sitl_plant.plant.Plant``, airframe ``savs``, rotor lag on, no sensor noise) in
process at 400 Hz on truth, through the ESC/PWM mapping (eq. 6.62), with tables designed by
``design_table`` on the firmware's DEFAULT_MODEL:

* **attitude** (6-state, sec. 6.2): x_eq,1..4 of eq. 6.16-6.19 held 5 s each, one table per
  method (lqr, elkrief, bar-shalom, batz-kleinman, gramian, dlqr). The plant starts in the
  air at 5 m, at rest, with the attitude x0 = 1.10 x_eq,1 and its rotors spun up to the
  thrust that holds that tilt (``airborne_plant``): the seed's own initial condition at
  t = 0. The collective holds 5 m (attitude-hold mode of the scheduled law).
* **position and attitude** (12-state, sec. 6.1): x_eq,1..4 of eq. 6.1-6.4 from
  x0 = 1.10 x_eq,1 (1.1 m up), one table per method design_table offers for full12 (lqr,
  elkrief, bar-shalom, batz-kleinman tau 0.8, gramian with GT_GRAM_T = 5 s, dlqr, lqi on
  full12i), labelled variants (Elkrief / Bar-Shalom at other lambda*, the Gramian with the
  plan held at mid-tick), and Batz-Kleinman tau 2.0 and a sweep below the seed's minimum 0.6.
* **Bar-Shalom vs Elkrief with per-motor packs** (sec. 6.2.6): four packs at different
  charge (``per_motor_plant``), the controller's ``pack_voltages`` fed from the plant's
  pack voltages at 10 Hz, the attitude schedule repeated.

``python -m tests.firmware_py.control.seed_runs`` flies everything and prints the tables of
docs/notes/seed_runs.md; tests/firmware_py/control/test_seed_runs.py asserts on them.
"""
from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np

from firmware_py.control.design.presets import (ATTITUDE_REFS, BAR_SHALOM_M, FULL_REFS,
                                                INITIAL_PERTURBATION, SEGMENT_S,
                                                SEED_POLES_ATTITUDE)
from firmware_py.control.design.table import design_table, stability_margin
from firmware_py.control.pwm import PwmMapper
from firmware_py.control.scheduled import ScheduledStateFeedback
from firmware_py.messages import Reference
from firmware_py.model import DEFAULT_MODEL
from sitl_plant import airframes
from sitl_plant.plant import InitialState, Plant, PlantDiverged

from .closed_loop import estimate_from_truth

DT_S = 0.0025                              # the 400 Hz loop (the plant's sensor period)
REFS = ("1", "2", "3", "4")
ATTITUDE_METHODS = ("lqr", "elkrief", "bar-shalom", "batz-kleinman", "gramian", "dlqr")
ATT_ALT_M = 5.0                            # attitude runs: held altitude [m]
# LQR: the seed's pole set (eq. 6.32) with its fast pair (-1649.1, unstable at 400 Hz with a
# 20 ms rotor lag) moved to -20 rad/s: below the rotor-lag pole (1/0.02 s = 50 rad/s) and the
# fastest pair (<= 22 rad/s) for which the seed's pole assignment finds a diagonal Q at every
# one of x_eq,1..4 (from -24 to -75 rad/s it fails at x_eq,3 and x_eq,4; see seed_runs.md).
LQR_FAST_POLE = 20.0
LQR_POLES = tuple(-LQR_FAST_POLE if abs(p) > 1000.0 else p for p in SEED_POLES_ATTITUDE)
BK_TAUS = (0.8, 2.0)                       # sec. 6.1.4
BK_SWEEP = (0.6, 0.5, 0.4, 0.3, 0.2)       # at and below the seed's minimum tau = 0.6
POSITION_METHODS = ("lqr", "elkrief", "bar-shalom", "batz-kleinman", "gramian", "dlqr", "lqi")
POSITION_CRASHES = ("elkrief", "bar-shalom")   # full12 at the seed's lambda*: see seed_runs.md
GRAM_T_S = 5.0                             # GT_GRAM_T: a Gramian entry reaches a new reference
ELKRIEF_LAM_ABOVE = 9.81                   # the bound on full12 is g = 9.80665: barely above it
ELKRIEF_LAM_BELOW = 2.5                    # below the bound (outside design_table): poles -5
PACK_SOC = (1.0, 0.8, 0.6, 1.0)            # sec. 6.2.6: the charges behind M = diag(1, .8, .6, 1)
PACK_PERIOD_S = 0.1                        # pack voltages to the controller at 10 Hz
CRASH_TILT_DEG = 80.0                      # a flight is stopped (crashed) beyond this tilt

DEG = 180.0 / math.pi


# --------------------------------------------------------------------------- flying
@dataclass
class Flight:
    """What one flight recorded, one row per 400 Hz tick (packs: one row per pack update)."""
    t: np.ndarray              # s
    pos: np.ndarray            # (n, 3) NED m
    euler: np.ndarray          # (n, 3) rad
    volts: np.ndarray          # (n, 4) ESC command volts
    saturated: np.ndarray      # (n,)
    ref_pos: np.ndarray        # (n, 3) reference NED position
    ref_att: np.ndarray        # (n, 3) reference attitude (nan: position mode)
    pack_t: np.ndarray         # (m,) s
    pack_soc: np.ndarray       # (m, packs)
    pack_v: np.ndarray         # (m, packs) terminal volts
    consumed_mah: np.ndarray   # (packs,) at the end
    switch_log: list
    crashed_at: float | None   # s: tilt beyond CRASH_TILT_DEG, ground contact or divergence
    wall_s: float

    @property
    def tilt_deg(self) -> np.ndarray:
        return np.degrees(np.arccos(np.clip(np.cos(self.euler[:, 0]) * np.cos(self.euler[:, 1]),
                                            -1.0, 1.0)))


def airborne_plant(pos_ned_m, euler_rad, airframe: dict | str = "savs") -> Plant:
    """A plant at rest in the air at ``pos_ned_m`` and ``euler_rad``, its rotors already spun
    up to the thrust that holds that tilt (a plant starts with stopped rotors; with the
    20 ms lag it would first drop a few centimetres)."""
    p = Plant(airframe, sensor_noise=False, motor_lag=True,
              initial=InitialState(pos_ned_m=tuple(pos_ned_m), euler_rad=tuple(euler_rad)))
    share = p.body.mass_kg * p.g / (4.0 * math.cos(euler_rad[0]) * math.cos(euler_rad[1]))
    p.thrust_n = [share] * 4
    return p


def per_motor_plant(socs: Sequence[float], pos_ned_m, euler_rad,
                    capacity_mah: float | None = None) -> Plant:
    """``airborne_plant`` with one pack per motor (airframe battery layout "per_motor"),
    pack i (motor i, seed numbering) starting at state of charge ``socs[i]``."""
    af = airframes.load("savs")
    af["battery"]["layout"] = "per_motor"
    if capacity_mah is not None:
        af["battery"]["capacity_mah"] = float(capacity_mah)
    p = airborne_plant(pos_ned_m, euler_rad, af)
    for pack, soc in zip(p.packs, socs):
        pack.soc = float(soc)
    return p


def fly(controller, reference: Callable[[float], Reference], duration_s: float, plant: Plant,
        *, pack_period_s: float = PACK_PERIOD_S) -> Flight:
    """Fly ``controller`` on the plant's truth for ``duration_s`` (stops early on a crash)."""
    wall = time.perf_counter()
    pwm = PwmMapper()
    n = int(round(duration_s * 1e6 / plant.period_us))
    pack_every = max(int(round(pack_period_s * 1e6 / plant.period_us)), 1)
    t = np.empty(n); pos = np.empty((n, 3)); eul = np.empty((n, 3)); volts = np.empty((n, 4))
    sat = np.empty(n, dtype=bool); rpos = np.empty((n, 3)); ratt = np.full((n, 3), np.nan)
    pk_t, pk_soc, pk_v = [], [], []
    crashed, airborne = None, not plant.on_ground
    cos_crash = math.cos(math.radians(CRASH_TILT_DEG))
    controller.armed = True
    k = 0
    for k in range(n):
        tr = plant.truth()
        ts = tr.time_us * 1e-6
        if k % pack_every == 0:
            packs = plant.batteries()
            controller.pack_voltages([b.voltage_v for b in packs])   # ignored unless 4 + enabled
            pk_t.append(ts); pk_soc.append([b.remaining for b in packs])
            pk_v.append([b.voltage_v for b in packs])
        ref = reference(ts)
        out = controller.update(estimate_from_truth(tr), ref)
        t[k] = ts; pos[k] = tr.pos_ned_m; eul[k] = tr.euler_rad; volts[k] = out.volts_v
        sat[k] = out.saturated; rpos[k] = ref.pos_ned_m
        if ref.attitude_rad is not None:
            ratt[k] = ref.attitude_rad
        phi, theta, _ = tr.euler_rad
        airborne = airborne or tr.pos_ned_m[2] < -0.5
        if math.cos(phi) * math.cos(theta) < cos_crash or (airborne and tr.on_ground):
            crashed = ts
            break
        try:
            plant.advance(pwm(out.volts_v, True))
        except PlantDiverged:
            crashed = ts
            break
    else:
        k = n
    m = k if crashed is None else k + 1
    return Flight(t[:m], pos[:m], eul[:m], volts[:m], sat[:m], rpos[:m], ratt[:m],
                  np.array(pk_t), np.array(pk_soc), np.array(pk_v),
                  np.array([b.consumed_mah for b in plant.batteries()]),
                  list(getattr(controller, "switch_log", [])), crashed,
                  time.perf_counter() - wall)


def lagged_poles(entry, lag_s: float = 0.02, dt_s: float = DT_S) -> np.ndarray:
    """s-plane poles (ln z / dt) of an entry's loop at the loop period with the rotors'
    first-order lag (the plant's motor time constant) in front of the plant model."""
    from firmware_py.control.design import methods
    from firmware_py.control.design.models import LinearModel, linearize
    lin = linearize(entry.model, DEFAULT_MODEL, entry.x_eq, entry.u_eq)
    n = lin.A.shape[0]
    A = np.block([[lin.A, lin.B], [np.zeros((4, n)), -np.eye(4) / lag_s]])
    B = np.vstack([np.zeros((n, 4)), np.eye(4) / lag_s])
    Phi, Gam = methods.discretize(LinearModel("lagged", A, B, None, None, 0.0), dt_s)
    z = np.linalg.eigvals(Phi - Gam @ np.hstack([np.asarray(entry.K), np.zeros((4, 4))]))
    return np.log(z.astype(complex)) / dt_s


def least_damping(entry, lag_s: float = 0.02) -> float:
    """Smallest damping ratio of ``lagged_poles`` (negative: unstable)."""
    s = lagged_poles(entry, lag_s)
    return float(np.min(-s.real / np.abs(s)))


def controller_for(entries, **kw) -> ScheduledStateFeedback:
    return ScheduledStateFeedback([e.entry if hasattr(e, "entry") else e for e in entries],
                                  DEFAULT_MODEL, dt_s=DT_S, **kw)


# --------------------------------------------------------------------------- attitude runs
def attitude_table(method: str, **kw):
    """The 6-state table of ``method`` at x_eq,1..4 (lqr: LQR_POLES unless ``poles`` given)."""
    if method == "lqr" and "poles" not in kw and "q_diag" not in kw:
        kw["poles"] = LQR_POLES
    return design_table("attitude6", method, REFS, DEFAULT_MODEL, **kw)


def attitude_x0() -> tuple[float, float, float]:
    return tuple((1.0 + INITIAL_PERTURBATION) * v for v in ATTITUDE_REFS["1"][:3])


def attitude_reference(t0: float = 0.0, repeats: int = 1, alt_m: float = ATT_ALT_M,
                       before: Callable[[float], Reference] | None = None,
                       hold_x0_s: float = 0.0):
    """Attitude hold of x_eq,1..4, SEGMENT_S each from t0 (``repeats`` times over); before
    t0 - hold_x0_s the ``before`` reference (e.g. a take-off), then x0 = 1.1 x_eq,1."""
    refs = [Reference((0.0, 0.0, -alt_m), attitude_rad=tuple(ATTITUDE_REFS[r][:3])) for r in REFS]
    x0 = Reference((0.0, 0.0, -alt_m), attitude_rad=attitude_x0())
    last = len(refs) * repeats - 1

    def ref(t: float) -> Reference:
        if t < t0:
            return before(t) if (before is not None and t < t0 - hold_x0_s) else x0
        k = min(int((t - t0) // SEGMENT_S), last)
        return refs[k % len(refs)]
    return ref


def fly_attitude(method: str, entries=None, duration_s: float = 4 * SEGMENT_S,
                 plant: Plant | None = None, **ctrl_kw) -> Flight:
    entries = entries if entries is not None else attitude_table(method)
    plant = plant or airborne_plant((0.0, 0.0, -ATT_ALT_M), attitude_x0())
    return fly(controller_for(entries, **ctrl_kw), attitude_reference(), duration_s, plant)


@dataclass
class Segment:
    k: int                     # reference 1..4 (position in the repeated schedule: see index)
    index: int                 # 0-based segment number in the flight
    rms: float                 # attitude error [deg] / position error [m], whole segment
    final: float               # RMS over the last second of the segment
    end: float                 # at the last tick of the segment
    peak_v: float              # highest motor command
    min_v: float               # lowest motor command
    t90_s: float | None        # slowest changed axis: time to 90 % of its change (None: never)
    t98_s: float | None        # the same to 98 %
    overshoot: float           # largest excursion beyond a changed target, fraction of the change
    tilt_max_deg: float
    alt_dev_m: float           # largest |altitude - reference altitude|
    dip_m: float = 0.0         # largest sink below the reference altitude [m]
    effort_vs: tuple = ()      # per motor: integral of |u - u_eq| [V s]


def _wrap(a):
    return (a + np.pi) % (2.0 * np.pi) - np.pi


def _change_figures(x, target, start, t, t_seg, min_change):
    """(t90, t98, overshoot) over the axes whose target is at least min_change from the start:
    the slowest axis's first time at 90 % / 98 % of its change (None: some axis never got
    there), and the largest excursion beyond a target as a fraction of that axis's change."""
    reach = {0.9: 0.0, 0.98: 0.0}
    over, any_axis = 0.0, False
    for a in range(x.shape[1]):
        span = target[a] - start[a]
        if abs(span) < min_change:
            continue
        any_axis = True
        frac = (x[:, a] - start[a]) / span
        for level, cur in reach.items():
            hit = np.nonzero(frac >= level)[0]
            reach[level] = (None if (cur is None or not hit.size)
                            else max(cur, float(t[hit[0]] - t_seg)))
        over = max(over, float(np.max(frac)) - 1.0)
    if not any_axis:
        return None, None, 0.0
    return reach[0.9], reach[0.98], max(over, 0.0)


def segments(f: Flight, t0: float, n_seg: int, kind: str) -> list[Segment]:
    """Per-segment figures of an attitude (``kind`` = "attitude") or position flight."""
    out = []
    hover_v = np.array(DEFAULT_MODEL.hover_volts())
    for s in range(n_seg):
        a, b = t0 + s * SEGMENT_S, t0 + (s + 1) * SEGMENT_S
        sel = (f.t >= a - 1e-9) & (f.t < b - 1e-9)
        if not sel.any():
            break
        last = sel & (f.t >= b - 1.0 - 1e-9)
        ts = f.t[sel]
        if kind == "attitude":
            target = f.ref_att[sel][0]
            err = f.euler[sel] - target
            err[:, 2] = _wrap(err[:, 2])
            x = f.euler[sel].copy()
            x[:, 2] = target[2] + _wrap(x[:, 2] - target[2])
            e = np.degrees(np.linalg.norm(err, axis=1))
            e_last = np.degrees(np.linalg.norm(_wrap_rows(f.euler[last] - target), axis=1))
            min_change = 0.005
        else:
            target = f.ref_pos[sel][0]
            x = f.pos[sel]
            e = np.linalg.norm(x - target, axis=1)
            e_last = np.linalg.norm(f.pos[last] - target, axis=1)
            min_change = 0.05
        start = x[0]
        t90, t98, over = _change_figures(x, target, start, ts, a, min_change)
        dz = f.pos[sel, 2] - f.ref_pos[sel, 2]
        dev = np.abs(f.volts[sel] - hover_v)
        out.append(Segment(
            k=int(s % 4) + 1, index=s, rms=float(np.sqrt(np.mean(e ** 2))),
            final=float(np.sqrt(np.mean(e_last ** 2))) if e_last.size else float("nan"),
            end=float(e[-1]), peak_v=float(f.volts[sel].max()), min_v=float(f.volts[sel].min()),
            t90_s=t90, t98_s=t98, overshoot=over, tilt_max_deg=float(f.tilt_deg[sel].max()),
            alt_dev_m=float(np.abs(dz).max()), dip_m=float(max(dz.max(), 0.0)),
            effort_vs=tuple(float(v) for v in dev.sum(axis=0) * DT_S)))
    return out


def _wrap_rows(err):
    err = err.copy()
    err[:, 2] = _wrap(err[:, 2])
    return err


# --------------------------------------------------------------------------- position runs
def position_x0() -> tuple[float, float, float]:
    return tuple((1.0 + INITIAL_PERTURBATION) * v for v in FULL_REFS["1"][:3])


def position_reference(t0: float = 0.0):
    refs = [Reference(tuple(FULL_REFS[r][:3])) for r in REFS]

    def ref(t: float) -> Reference:
        return refs[min(max(int((t - t0) // SEGMENT_S), 0), len(refs) - 1)]
    return ref


def position_table(method: str, **kw):
    """The full12 table of ``method`` at x_eq,1..4 (lqi: full12i), design_table's defaults
    (batz-kleinman and gramian: tau = T = 0.8 s) unless ``kw`` says otherwise."""
    return design_table("full12", method, REFS, DEFAULT_MODEL, **kw)


def fly_position_table(entries, duration_s: float = 4 * SEGMENT_S, controller=None,
                       **ctrl_kw) -> Flight:
    """``entries`` (or a ready ``controller``) through x_eq,1..4 from 1.1 x_eq,1 (1.1 m up,
    level, at rest). ``ctrl_kw`` (e.g. ``UNCLAMPED``) go to the controller; Gramian entries
    steer in GRAM_T_S unless ``gramian_s`` is given."""
    ctrl_kw.setdefault("gramian_s", GRAM_T_S)
    ctrl = controller if controller is not None else controller_for(entries, **ctrl_kw)
    plant = airborne_plant(position_x0(), (0.0, 0.0, 0.0))
    return fly(ctrl, position_reference(), duration_s, plant)


def fly_position(tau: float, duration_s: float = 4 * SEGMENT_S, **ctrl_kw) -> Flight:
    """The 12-state Batz-Kleinman table of ``tau`` through x_eq,1..4 from 1.1 x_eq,1.
    ``ctrl_kw`` (e.g. ``UNCLAMPED``) go to the controller."""
    return fly_position_table(position_table("batz-kleinman", tau=tau), duration_s, **ctrl_kw)


def elkrief_below_bound(lam: float, m_diag=None) -> list:
    """LABELLED VARIANT, not a design_table table: Elkrief's law (eq. 4.34-4.36: A^ = -(A +
    lambda* I), A^P + PA^' = -BB', K = M B'P^-1; M = I unless ``m_diag``, Bar-Shalom) at a
    lambda* *below* the seed's bound (eq. 4.33, lambda* > max row/column sum of |A|, which
    design_table enforces; on full12 that sum is g = 9.81 from the U' = -g theta, V' = g phi
    entries). The bound is Gershgorin's sufficient condition for A^ to be stable; full12's A
    at hover is nilpotent (every eigenvalue 0), so A^ has eigenvalues -lambda* and the closed
    loop A - BK = -lambda* I - P(A + lambda* I)'P^-1 has its poles at -2 lambda* for any
    lambda* > 0. Returns GainEntry objects at x_eq,1..4 (method "elkrief"/"bar-shalom")."""
    import dataclasses
    from scipy.linalg import solve_continuous_lyapunov
    method = "elkrief" if m_diag is None else "bar-shalom"
    out = []
    for te in position_table("elkrief"):          # the same linearisation and entry layout
        A, B = te.lin.A, te.lin.B
        P = solve_continuous_lyapunov(-(A + lam * np.eye(A.shape[0])), -B @ B.T)
        K = B.T @ np.linalg.inv(P)
        if m_diag is not None:
            K = np.diag(np.asarray(m_diag, dtype=float)) @ K
        out.append(dataclasses.replace(te.entry, method=method, K=K))
    return out


def midpoint_gramian(ctrl: ScheduledStateFeedback) -> ScheduledStateFeedback:
    """LABELLED VARIANT, now the controller itself: the Gramian plan's control held over each
    tick at its mid-tick value, -B' e^(-A' dt/2) w_k (firmware_py/control/gramian_plan.py has
    done so since this run found the start-of-tick hold's drift). Kept so the tables that list
    it still print; it returns the controller unchanged."""
    return ctrl


def position_variants() -> dict:
    """label -> (entries, controller or None): the labelled variants of the method runs."""
    gram = position_table("gramian")
    return {
        f"elkrief lam {ELKRIEF_LAM_ABOVE:g}":
            (position_table("elkrief", lam=ELKRIEF_LAM_ABOVE), None),
        f"elkrief lam {ELKRIEF_LAM_BELOW:g} (below bound)":
            (elkrief_below_bound(ELKRIEF_LAM_BELOW), None),
        f"bar-shalom lam {ELKRIEF_LAM_BELOW:g} (below bound)":
            (elkrief_below_bound(ELKRIEF_LAM_BELOW, m_diag=BAR_SHALOM_M), None),
        "gramian mid-tick plan (fix)":
            (gram, midpoint_gramian(controller_for(gram, gramian_s=GRAM_T_S))),
    }


def gramian_plan_end(T_s: float = GRAM_T_S, step_m: float = 1.0, midpoint: bool = False,
                     dt_s: float = DT_S) -> np.ndarray:
    """The state at which scheduled.py's Gramian plan ends (linear model, no plant): the
    plan of a ``step_m`` forward step propagated as the controller does (x <- Phi x + Gam u,
    u = -B' w, w <- e^(-A' dt) w), or with the mid-tick control (``midpoint``). Exactly, the
    plan (eq. 4.43) ends at 0."""
    from scipy.linalg import expm
    from firmware_py.control.design import methods
    lin = position_table("gramian")[1].lin
    A, B = lin.A, lin.B
    Pc, eAT = methods.controllability_gramian(lin, T_s)
    x = np.zeros(A.shape[0]); x[0] = -step_m
    w = eAT.T @ np.linalg.solve(Pc, eAT @ x)
    Phi, Gam = methods.discretize(lin, dt_s)
    G, H = expm(-A.T * dt_s), (expm(-A.T * dt_s / 2.0) if midpoint else np.eye(A.shape[0]))
    for _ in range(int(round(T_s / dt_s))):
        x = Phi @ x + Gam @ (-(B.T @ (H @ w)))
        w = G @ w
    return x


# the seed's law has no error clamps; the firmware clamps the position error at 1 m and the
# altitude error at 0.5 m (which turns the 2 m climb of x_eq,4 into a ramp)
UNCLAMPED = {"max_pos_err_m": 100.0, "max_alt_err_m": 100.0}


# --------------------------------------------------------------------------- take-off variant
TAKEOFF_S = 8.0           # take off to ATT_ALT_M with the hover LQI, then attitude hold
HOLD_X0_S = 1.0           # hold x0 = 1.1 x_eq,1 this long before t0


def fly_takeoff_then_attitude(method: str = "elkrief") -> tuple[Flight, float]:
    """From the ground: the hover LQI (full12i) climbs to ATT_ALT_M, then 1.1 x_eq,1 is held
    for HOLD_X0_S and the attitude schedule starts at t0 = TAKEOFF_S + HOLD_X0_S. One table
    holds both the position entry and the method's attitude entries (the firmware's case)."""
    lqi = design_table("full12", "lqi", ["hover"], DEFAULT_MODEL, dt=DT_S)
    entries = [e.entry for e in lqi] + [e.entry for e in attitude_table(method)]
    t0 = TAKEOFF_S + HOLD_X0_S
    climb = Reference((0.0, 0.0, -ATT_ALT_M))
    ref = attitude_reference(t0, before=lambda t: climb, hold_x0_s=HOLD_X0_S)
    plant = Plant("savs", sensor_noise=False, motor_lag=True)
    return fly(controller_for(entries), ref, t0 + 4 * SEGMENT_S, plant), t0


# --------------------------------------------------------------------------- packs
PACK_RUNS = ("elkrief", "bar-shalom-packs", "bar-shalom-seed-m")
LOW_SOC = (0.10, 0.08, 0.06, 0.10)        # every pack below the 11.1 V bench-fit voltage
FAST_CAPACITY_MAH = 20.0                   # accelerated: the 60 % pack empties in ~40 s


@dataclass
class PackFigures:
    name: str
    effort_vs: tuple           # per motor integral of |u - u_hover| [V s]
    consumed_mah: tuple        # per pack charge drawn [mAh]
    soc_start: tuple
    soc_end: tuple
    spread_start: float        # max - min state of charge
    spread_end: float
    spread_common: float       # at ``common_s`` (the same time for every run compared)
    first_empty: int | None    # motor (1-based) whose pack emptied first, if any did
    empty_at_s: float | None
    crashed_at: float | None
    rms_deg: float             # attitude error over the whole flight
    final_deg: float           # mean over the segments of the last-second RMS error
    overshoot: float           # mean over the segments of the largest overshoot fraction
    peak_v: float
    m_end: tuple               # the controller's Bar-Shalom m_i at the end (1: Elkrief)


def pack_controller(name: str) -> ScheduledStateFeedback:
    """``elkrief``; ``bar-shalom-packs``: Bar-Shalom designed with M = I, M from the packs in
    flight (battery_weighting, the firmware's GT_BS_PACKS = 1); ``bar-shalom-seed-m``: the
    stored M = diag(1, .8, .6, 1) of eq. 6.46 (the seed's simulation), with the packs' m_i
    multiplying it in flight (battery_weighting)."""
    if name == "elkrief":
        return controller_for(attitude_table("elkrief"))
    if name == "bar-shalom-packs":
        return controller_for(attitude_table("bar-shalom", m_diag=(1.0, 1.0, 1.0, 1.0)),
                              battery_weighting=True)
    if name == "bar-shalom-seed-m":
        return controller_for(attitude_table("bar-shalom"), battery_weighting=True)
    raise ValueError(f"unknown pack run {name!r}; known: {', '.join(PACK_RUNS)}")


def pack_run(name: str, repeats: int = 1, socs=PACK_SOC, capacity_mah: float | None = None,
             level: bool = False, common_s: float | None = None
             ) -> tuple[Flight, PackFigures, ScheduledStateFeedback]:
    """Fly ``pack_controller(name)`` on per-motor packs at ``socs`` through the attitude
    schedule ``repeats`` times (``level``: hold the level attitude instead, the hover share
    alone, for comparison)."""
    ctrl = pack_controller(name)
    duration = repeats * 4 * SEGMENT_S
    plant = per_motor_plant(socs, (0.0, 0.0, -ATT_ALT_M),
                            (0.0, 0.0, 0.0) if level else attitude_x0(), capacity_mah)
    if level:
        lvl = Reference((0.0, 0.0, -ATT_ALT_M), attitude_rad=(0.0, 0.0, 0.0))
        ref = lambda t: lvl            # noqa: E731
    else:
        ref = attitude_reference(repeats=repeats)
    f = fly(ctrl, ref, duration, plant)
    segs = segments(f, 0.0, repeats * 4, "attitude")
    hover_v = np.array(DEFAULT_MODEL.hover_volts())
    soc0, soc1 = f.pack_soc[0], np.array([p.soc for p in plant.packs])
    row = min(int(np.searchsorted(f.pack_t, common_s)), len(f.pack_t) - 1) \
        if common_s is not None else len(f.pack_t) - 1
    empty = np.nonzero(f.pack_soc <= 0.0)
    first, at = None, None
    if empty[0].size:
        r = empty[0].min()
        first, at = int(empty[1][empty[0] == r][0]) + 1, float(f.pack_t[r])
    err = _wrap_rows(f.euler - np.nan_to_num(f.ref_att))
    finals = [sg.final for sg in segs if math.isfinite(sg.final)]
    figs = PackFigures(
        name=name + (" (level hold)" if level else ""),
        effort_vs=tuple(float(v) for v in (np.abs(f.volts - hover_v).sum(axis=0) * DT_S)),
        consumed_mah=tuple(float(v) for v in f.consumed_mah),
        soc_start=tuple(float(v) for v in soc0), soc_end=tuple(float(v) for v in soc1),
        spread_start=float(soc0.max() - soc0.min()), spread_end=float(soc1.max() - soc1.min()),
        spread_common=float(np.ptp(f.pack_soc[row])),
        first_empty=first, empty_at_s=at, crashed_at=f.crashed_at,
        rms_deg=float(np.degrees(np.sqrt(np.mean(np.sum(err ** 2, axis=1))))),
        final_deg=float(np.mean(finals)) if finals else float("nan"),
        overshoot=float(np.mean([sg.overshoot for sg in segs])) if segs else float("nan"),
        peak_v=float(f.volts.max()), m_end=tuple(float(m) for m in ctrl._m))
    return f, figs, ctrl


# --------------------------------------------------------------------------- printing
def _fmt(v, spec=".2f"):
    return "-" if v is None else format(v, spec)


ATT_HEAD = ("| method | x_eq | RMS err [deg] | last 1 s [deg] | at end [deg] | t90 [s] | "
            "overshoot [%] | peak V | min V | max tilt [deg] | max alt dev [cm] |\n"
            "|---|---|---|---|---|---|---|---|---|---|---|")
SWITCH_HEAD = "| method | t [s] | entry | bump_v [V] | step_v [V] |\n|---|---|---|---|---|"
POS_HEAD = ("| tau | x_eq | RMS err [m] | last 1 s [m] | t90 [s] | t98 [s] | overshoot [%] | "
            "dip [cm] | peak V | min V | max tilt [deg] | saturated [%] |\n"
            "|---|---|---|---|---|---|---|---|---|---|---|---|")
PACK_HEAD = ("| run | effort per motor [V s] | drawn per pack [mAh] | SoC at end | spread change "
             "(at {common}) | first empty (motor @ s) | crashed [s] | RMS err [deg] | "
             "last 1 s [deg] | overshoot [%] | peak V | m_i at end |\n"
             "|---|---|---|---|---|---|---|---|---|---|---|---|")


def attitude_rows(method: str, segs: list[Segment]) -> list[str]:
    return [f"| {method} | {s.k} | {s.rms:.2f} | {s.final:.3f} | {s.end:.3f} | {_fmt(s.t90_s)} | "
            f"{100 * s.overshoot:.0f} | {s.peak_v:.3f} | {s.min_v:.3f} | {s.tilt_max_deg:.1f} | "
            f"{100 * s.alt_dev_m:.1f} |" for s in segs]


def switch_rows(method: str, f: Flight) -> list[str]:
    return [f"| {method} | {sw.time_us / 1e6:.2f} | {sw.from_index + 1} -> {sw.to_index + 1} | "
            f"{sw.bump_v:.4f} | {sw.step_v:.4f} |" for sw in f.switch_log]


def position_rows(tau, segs: list[Segment], f: Flight) -> list[str]:
    rows = []
    for s in segs:
        sel = (f.t >= s.index * SEGMENT_S) & (f.t < (s.index + 1) * SEGMENT_S)
        dip = f"{100 * s.dip_m:.1f}" if s.k in (2, 3) else "-"      # horizontal moves only
        rows.append(f"| {tau} | {s.k} | {s.rms:.3f} | {s.final:.3f} | {_fmt(s.t90_s)} | "
                    f"{_fmt(s.t98_s)} | {100 * s.overshoot:.0f} | {dip} | {s.peak_v:.3f} | "
                    f"{s.min_v:.3f} | {s.tilt_max_deg:.1f} | {100 * f.saturated[sel].mean():.1f} |")
    return rows


POS_METHOD_HEAD = ("| method | x_eq | RMS err [m] | last 1 s [m] | at end [m] | t90 [s] | "
                   "t98 [s] | overshoot [%] | dip [cm] | alt dev [cm] | peak V | min V | max tilt [deg] | "
                   "saturated [%] |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")


def method_rows(label: str, segs: list[Segment], f: Flight) -> list[str]:
    """Rows of POS_METHOD_HEAD; the segment a crash ends shows "crashed at" instead of its
    errors (dip and alt dev: horizontal moves, x_eq,2 and x_eq,3, only)."""
    rows = []
    for s in segs:
        sel = (f.t >= s.index * SEGMENT_S) & (f.t < (s.index + 1) * SEGMENT_S)
        horiz = s.k in (2, 3)
        dip = f"{100 * s.dip_m:.1f}" if horiz else "-"
        dev = f"{100 * s.alt_dev_m:.1f}" if horiz else "-"
        tail = (f"{dip} | {dev} | {s.peak_v:.3f} | {s.min_v:.3f} | {s.tilt_max_deg:.1f} | "
                f"{100 * f.saturated[sel].mean():.1f} |")
        if f.crashed_at is not None and f.crashed_at < (s.index + 1) * SEGMENT_S:
            rows.append(f"| {label} | {s.k} | crashed at {f.crashed_at:.2f} s | | | | | | {tail}")
        else:
            rows.append(f"| {label} | {s.k} | {s.rms:.3f} | {s.final:.3f} | {s.end:.3f} | "
                        f"{_fmt(s.t90_s)} | {_fmt(s.t98_s)} | {100 * s.overshoot:.0f} | {tail}")
    return rows


def table_summary(label: str, entries, f: Flight) -> str:
    """Poles (slowest/fastest of the continuous loop at x_eq,2), largest |z| at 400 Hz, least
    damping with the 20 ms rotor lag, largest gain, crash, wall."""
    from firmware_py.control.design import methods
    from firmware_py.control.design.models import linearize
    es = [e.entry if hasattr(e, "entry") else e for e in entries]
    e = es[1]
    lin = linearize(e.model, DEFAULT_MODEL, e.x_eq, e.u_eq)
    p = methods.closed_loop_poles(lin.A, lin.B, np.asarray(e.K))
    mz = max(stability_margin(x, DEFAULT_MODEL, DT_S) for x in es)
    return (f"{label}: poles {-p.real.max():.2f}..{-p.real.min():.2f} rad/s (-Re), max |z| "
            f"{mz:.4f}, least damping with lag {least_damping(e):.3f}, max |K| "
            f"{np.abs(e.K).max():.3f} (X: {np.abs(np.asarray(e.K)[:, 0]).max():.3f} V/m), "
            f"crashed {_fmt(f.crashed_at, '.2f')}, saturated {100 * f.saturated.mean():.1f} %, "
            f"wall {f.wall_s:.1f} s")


def lqi_linear_overshoot(step_m: float = 1.0) -> float:
    """Overshoot (fraction) of the full12i LQI on a ``step_m`` forward step in the linear
    ZOH model at 400 Hz, integrators of the position error as the firmware runs them."""
    from firmware_py.control.design import methods
    e = position_table("lqi")[1]
    K = np.asarray(e.entry.K)
    Phi, Gam = methods.discretize(position_table("dlqr")[1].lin, DT_S)
    x, it, peak = np.zeros(12), np.zeros(4), -step_m
    x[0] = -step_m
    for _ in range(int(round(SEGMENT_S / DT_S))):
        u = -K @ np.concatenate([x, it])
        it += np.array([x[0], x[1], x[2], x[5]]) * DT_S
        x = Phi @ x + Gam @ u
        peak = max(peak, x[0])
    return peak / step_m


def pack_row(p: PackFigures) -> str:
    def t4(v, spec):
        return " / ".join(format(x, spec) for x in v)
    return (f"| {p.name} | {t4(p.effort_vs, '.3f')} | {t4(p.consumed_mah, '.2f')} | "
            f"{t4(p.soc_end, '.4f')} | {p.spread_common - p.spread_start:+.5f} | "
            f"{_fmt(p.first_empty, 'd')} @ {_fmt(p.empty_at_s, '.1f')} | "
            f"{_fmt(p.crashed_at, '.1f')} | "
            f"{p.rms_deg:.2f} | {p.final_deg:.2f} | {100 * p.overshoot:.0f} | {p.peak_v:.3f} | "
            f"{t4(p.m_end, '.2f')} |")


def main(argv=None) -> int:
    wall0 = time.perf_counter()
    print("## Attitude (6-state, sec. 6.2)\n")
    seed = design_table("attitude6", "lqr", REFS, DEFAULT_MODEL)
    margins = [stability_margin(e.entry, DEFAULT_MODEL, DT_S) for e in seed]
    fs = fly_attitude("lqr", entries=seed)
    under = (fs.volts < DEFAULT_MODEL.v0_kgf[0] / DEFAULT_MODEL.c_kgf_per_v[0]).any(axis=1)
    v = fs.volts[fs.t > 1.0, 0]
    spec = np.abs(np.fft.rfft(v - v.mean()))
    hz = np.fft.rfftfreq(v.size, DT_S)[spec.argmax()]
    print(f"seed's own LQR (poles {SEED_POLES_ATTITUDE}): max |z| at 400 Hz {max(margins):.3f} "
          f"(> 1: refused). Flown anyway: crashed at {_fmt(fs.crashed_at, '.2f')}, a {hz:.1f} Hz "
          f"limit cycle, motor commands {fs.volts[fs.t > 1.0].min():.2f}.."
          f"{fs.volts[fs.t > 1.0].max():.2f} V, "
          f"a motor in the bench fit's dead zone on {100 * under.mean():.0f} % of the ticks, "
          f"mean |dV| per tick {np.abs(np.diff(fs.volts[:, 0])).mean():.3f} V\n")
    print("LQR fast pair (the seed's pole set otherwise): placed by a diagonal Q at x_eq,1..4?, "
          "least damping of the loop with the 20 ms rotor lag at 400 Hz\n")
    print("| fast pair [rad/s] | placed at | least damping with lag |\n|---|---|---|")
    for fast in (20.0, 22.0, 24.0, 40.0, 60.0, 75.0, 80.0, 1649.1):
        poles = tuple(-fast if abs(p) > 1000.0 else p for p in SEED_POLES_ATTITUDE)
        placed, zeta = [], []
        for r in REFS:
            try:
                e = design_table("attitude6", "lqr", [r], DEFAULT_MODEL, poles=poles)[0].entry
            except ValueError:
                continue
            placed.append(r)
            zeta.append(least_damping(e))
        print(f"| {fast:g} | {', '.join(placed) or '-'} | "
              f"{min(zeta):.2f} |" if zeta else f"| {fast:g} | - | - |")
    print(f"\nflown lqr: poles {LQR_POLES}; 'lqr -80': fast pair at -80 rad/s, for comparison\n")
    print(ATT_HEAD)
    flights, switches, notes = {}, [], []
    for m in ATTITUDE_METHODS + ("lqr -80",):
        if m == "lqr -80":
            tab = attitude_table("lqr", poles=tuple(-80.0 if abs(p) > 1000.0 else p
                                                    for p in SEED_POLES_ATTITUDE))
        else:
            tab = attitude_table(m)
        f = fly_attitude(m, entries=tab)
        flights[m] = f
        mz = max(stability_margin(e.entry, DEFAULT_MODEL, DT_S) for e in tab)
        print("\n".join(attitude_rows(m, segments(f, 0.0, 4, "attitude"))))
        switches += switch_rows(m, f)
        notes.append(f"{m}: max |z| {mz:.4f}, saturated {100 * f.saturated.mean():.1f} %, "
                     f"mean |dV| per tick {np.abs(np.diff(f.volts[:, 0])).mean():.4f} V, "
                     f"wall {f.wall_s:.1f} s")
    print("\n" + "\n".join(f"* {n}" for n in notes))
    print("\nswitch log (bump_v: what an unblended switch would have stepped; "
          "step_v: output step)\n")
    print(SWITCH_HEAD)
    print("\n".join(switches))
    g = flights["gramian"]
    print("\nGramian: error at the end of each segment [deg]: "
          + ", ".join(f"{s.end:.3f}" for s in segments(g, 0.0, 4, "attitude")))
    for tm in (7.5, 12.5, 17.5):
        k = int(round(tm / DT_S))
        print(f"Gramian: volts at t = {tm} s: " + ", ".join(f"{x:.4f}" for x in g.volts[k]))
    gm = fly(midpoint_gramian(controller_for(attitude_table("gramian"))), attitude_reference(),
             4 * SEGMENT_S, airborne_plant((0.0, 0.0, -ATT_ALT_M), attitude_x0()))
    print("Gramian with the plan held at mid-tick (midpoint_gramian, the suggested fix): error "
          "at the end of each segment [deg]: "
          + ", ".join(f"{s.end:.4f}" for s in segments(gm, 0.0, 4, "attitude")))
    f, t0 = fly_takeoff_then_attitude("elkrief")
    print(f"\ntake-off variant (hover LQI to {ATT_ALT_M:g} m, 1.1 x_eq,1 held {HOLD_X0_S:g} s, "
          f"elkrief from t0 = {t0:g} s; wall {f.wall_s:.1f} s):\n")
    print(ATT_HEAD)
    print("\n".join(attitude_rows("elkrief (take-off)", segments(f, t0, 4, "attitude"))))
    print("\n" + SWITCH_HEAD)
    print("\n".join(switch_rows("elkrief (take-off)", f)))

    print("\n## Position and attitude (12-state, sec. 6.1): every method\n")
    elk = position_table("elkrief")[1]
    print(f"elkrief on full12: mu bound {elk.design.info['mu_bound']:.5f} (= g), lambda* "
          f"{elk.design.info['lambda']:.5f}, poles at {np.round(elk.design.poles.real.min(), 2)}.."
          f"{np.round(elk.design.poles.real.max(), 2)} rad/s; a 1 m step asks "
          f"{np.abs(np.asarray(elk.entry.K)[:, 0]).max():.1f} V differential (ESC range 0..5 V)")
    print(f"lqi linear model, 1 m step: overshoot {100 * lqi_linear_overshoot():.0f} %")
    for T in (1.0, 2.0, GRAM_T_S, 10.0):
        a, b = gramian_plan_end(T), gramian_plan_end(T, midpoint=True)
        print(f"gramian plan of a 1 m step, T = {T:g} s: ends at X {100 * a[0]:+.2f} cm, U "
              f"{100 * a[6]:+.2f} cm/s as scheduled.py propagates it; mid-tick "
              f"{100 * b[0]:+.4f} cm")
    print("\n" + POS_METHOD_HEAD)
    notes, switches, by_method = [], [], {}
    runs = [(m, position_table(m), None) for m in POSITION_METHODS]
    runs += [(label, ents, ctrl) for label, (ents, ctrl) in position_variants().items()]
    for label, ents, ctrl in runs:
        f = fly_position_table(ents, controller=ctrl)
        by_method[label] = f
        print("\n".join(method_rows(label, segments(f, 0.0, 4, "position"), f)))
        notes.append(table_summary(label, ents, f))
        switches += switch_rows(label, f)
    print("\n" + "\n".join(f"* {n}" for n in notes))
    print("\nswitch log\n")
    print(SWITCH_HEAD)
    print("\n".join(switches))

    print("\n## Position and attitude (12-state Batz-Kleinman, tau sweep)\n")
    print(POS_HEAD)
    notes = []
    for tau, kw, label in ([(t, {}, str(t)) for t in BK_TAUS]
                           + [(t, UNCLAMPED, f"{t} unclamped") for t in BK_TAUS]
                           + [(t, {}, str(t)) for t in (0.7, 0.65) + BK_SWEEP]):
        f = by_method["batz-kleinman"] if (tau == 0.8 and not kw) else fly_position(tau, **kw)
        print("\n".join(position_rows(label, segments(f, 0.0, 4, "position"), f)))
        notes.append(f"tau {label}: crashed at {_fmt(f.crashed_at, '.2f')} s, max tilt "
                     f"{f.tilt_deg.max():.0f} deg, wall {f.wall_s:.1f} s")
    print("\n" + "\n".join(f"* {n}" for n in notes))

    print("\n## Bar-Shalom vs Elkrief, per-motor packs (sec. 6.2.6)\n")
    for title, kw, level in (
            (f"packs at {PACK_SOC}, 2200 mAh, the schedule 3 times (60 s)", {"repeats": 3}, True),
            (f"packs at {LOW_SOC}, 2200 mAh, 60 s", {"repeats": 3, "socs": LOW_SOC}, False),
            (f"packs at {PACK_SOC}, {FAST_CAPACITY_MAH:g} mAh (accelerated), 60 s",
             {"repeats": 3, "capacity_mah": FAST_CAPACITY_MAH, "common_s": 30.0}, False)):
        print(f"\n{title}\n")
        print(PACK_HEAD.format(common="30 s" if "common_s" in kw else "end"))
        for name in PACK_RUNS:
            print(pack_row(pack_run(name, **kw)[1]))
        if level:
            print(pack_row(pack_run("elkrief", level=True, **kw)[1]))
    print(f"\n(total wall {time.perf_counter() - wall0:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
