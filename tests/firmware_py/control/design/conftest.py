"""Shared designs for the gain-design tests (seed 001, Velosa 2011, ch. IV and VI).

Pole assignment costs ~0.5-1.5 s a call, so every table is designed once per session and
shared; the other designs are cheap and are recomputed where a test needs its own.
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np
import pytest

from firmware_py.control.design import methods, models, presets, table

SEED = presets.SEED001
REFS = ("1", "2", "3", "4")
LOOP_DT_S = 0.0025                     # the firmware's 400 Hz loop
CONTINUOUS = ("lqr", "elkrief", "bar-shalom", "batz-kleinman", "gramian")
# every (model, method) pair design_table builds (full12i only by integral action)
PAIRS = ([("attitude6", m) for m in CONTINUOUS + ("dlqr",)]
         + [("full12", m) for m in CONTINUOUS + ("dlqr", "lqi")]
         + [("full12i", m) for m in ("dlqr", "lqi")])


def within_print(value, printed, decimals: int) -> bool:
    """True when ``value`` rounds to ``printed`` at ``decimals`` places (half a unit of the
    last printed digit, plus rounding slack)."""
    return bool(np.all(np.abs(np.asarray(value, float) - np.asarray(printed, float))
                       <= 0.5 * 10.0 ** -decimals + 1e-12))


def rel(residual, *terms) -> float:
    """|residual| relative to the largest term of the equation (Frobenius)."""
    return float(np.linalg.norm(residual) / max(np.linalg.norm(t) for t in terms))


@lru_cache(maxsize=None)
def _table(model: str, method: str, refs: tuple[str, ...]):
    return table.design_table(model, method, list(refs), SEED)


@pytest.fixture(scope="session")
def design():
    """design(model, method, refs=REFS) -> the cached design_table result (SEED001)."""
    return lambda model, method, refs=REFS: _table(model, method, tuple(refs))


@lru_cache(maxsize=None)
def lin_at(model: str, ref: str, vehicle_name: str = "seed001"):
    (_, x), = presets.reference_states(model, [ref])
    return models.linearize(model, presets.PRESETS[vehicle_name], x)


@pytest.fixture(scope="session")
def hover_q():
    """The Q that pole assignment finds at the hover attitude model (R = 0.04 I, eq. 6.32)."""
    return methods.pole_assignment_q(lin_at("attitude6", "hover"), presets.SEED_POLES_ATTITUDE,
                                     np.full(4, presets.SEED_R))
