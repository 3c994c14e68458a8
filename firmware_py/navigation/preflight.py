"""The prearm checks, PX4's HealthAndArmingChecks as far as they apply here: an estimate with
attitude and position, a GPS fix (home), the battery above BAT_LOW_THR, a controller that can fly.

A pure function of what it is given: the first reason arming must be refused, or None. The
commander asks it before arming and for the "Ready for takeoff!" text; it changes nothing.
"""
from __future__ import annotations

from typing import Callable

from ..messages import StateEstimate


def prearm_failure(est: StateEstimate | None, battery_fraction: float, params,
                   controller_problem: Callable[[], str | None]) -> str | None:
    """Why the vehicle must not arm now, or None. ``battery_fraction`` negative: unknown (no check)."""
    if est is None or not est.valid:
        return "Preflight Fail: estimator not ready (no attitude or position yet)"
    if est.origin is None:
        return "Preflight Fail: no GPS fix, home not set"
    if 0.0 <= battery_fraction < params.get("BAT_LOW_THR"):
        return f"Preflight Fail: battery low ({battery_fraction * 100:.0f} %)"
    return controller_problem()
