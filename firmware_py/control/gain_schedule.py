"""The gain table as the scheduled law reads it: which entries it can fly, and which entry a
reference picks (seed 001 sec. 6.1-6.2: the entry nearest the programmed reference)."""
from __future__ import annotations

import math
from typing import NamedTuple, Sequence

import numpy as np

from quadsitl_common.rotations import wrap_pi

from ..messages import Reference
from .design.entry import GainEntry

POSITION_MODELS = ("full12", "full12i")
# the states a reference names, so the ones an entry can be scheduled on
SCHED_STATES = {"attitude6": (0, 1, 2), "full12": (0, 1, 2, 5), "full12i": (0, 1, 2, 5)}


class FlatEntry(NamedTuple):
    """An entry's numbers as plain float tuples, for the per-tick loop."""
    rows: tuple[tuple[float, ...], ...]      # K, row per motor
    u_eq: tuple[float, ...]
    x_eq: tuple[float, ...]


def flatten(e: GainEntry) -> FlatEntry:
    return FlatEntry(tuple(tuple(float(k) for k in row) for row in np.asarray(e.K, dtype=float)),
                     tuple(float(v) for v in e.u_eq), tuple(float(v) for v in e.x_eq))


def entry_problem(i: int, e: GainEntry) -> str | None:
    """Why the scheduled law cannot fly entry i as stored, or None (shapes, finiteness, sched,
    frame)."""
    n = len(e.states)
    K = np.asarray(e.K, dtype=float)
    if K.shape != (4, n) or np.shape(e.u_eq) != (4,) or np.shape(e.x_eq) != (n,):
        return (f"entry {i}: K {K.shape}, u_eq {np.shape(e.u_eq)}, x_eq {np.shape(e.x_eq)} do not "
                f"fit model {e.model}")
    if not (np.all(np.isfinite(K)) and np.all(np.isfinite(e.u_eq)) and np.all(np.isfinite(e.x_eq))):
        return f"entry {i} is not finite"
    bad = [s for s in e.sched if s not in SCHED_STATES[e.model]]
    if bad:
        names = ", ".join(e.states[s] for s in SCHED_STATES[e.model])
        return (f"entry {i}: scheduled on {', '.join(e.states[s] for s in bad)}; a {e.model} "
                f"entry is scheduled on {names} (what a reference names)")
    if e.model in POSITION_MODELS and np.any(np.asarray(e.x_eq, dtype=float)[3:] != 0.0):
        return (f"entry {i}: a position entry is flown in the heading frame, so it must be "
                f"designed level, at rest and at psi = 0 (X, Y, Z only schedule it)")
    return None


def nearest_entry(entries: Sequence[GainEntry], flat: Sequence[FlatEntry], ref: Reference) -> int:
    """Index of the entry for this reference: among the entries of the reference's mode, the
    one whose x_eq is nearest in its sched states; an entry without sched states applies
    everywhere and is the fallback, flown only when its mode has no scheduled entry. A held
    attitude with no attitude6 entry is flown by the position entry nearest the reference
    (``ScheduledStateFeedback`` holds the attitude with it).

    Raises ValueError when the reference's mode has no entry."""
    attitude = ref.attitude_rad is not None
    best = _nearest(entries, flat, ref, attitude)
    if best is None and attitude:
        best = _nearest(entries, flat, ref, False)
    if best is None:
        raise ValueError("no attitude6 entry in the gain table for attitude hold" if attitude
                         else "no full12 entry in the gain table for position control")
    return best


def _nearest(entries, flat, ref: Reference, attitude: bool) -> int | None:
    if attitude:
        target = (*ref.attitude_rad, 0.0, 0.0, 0.0)
    else:
        target = (*ref.pos_ned_m, 0.0, 0.0, ref.yaw_rad)
    best, best_d, fallback = None, math.inf, None
    for i, e in enumerate(entries):
        if (e.model == "attitude6") != attitude:
            continue
        if not e.sched:
            fallback = i if fallback is None else fallback
            continue
        xe = flat[i].x_eq
        d = 0.0
        for s in e.sched:
            dv = xe[s] - target[s]
            d += (wrap_pi(dv) if (attitude and s <= 2) or (not attitude and s == 5) else dv) ** 2
        if d < best_d:
            best, best_d = i, d
    return fallback if best is None else best
