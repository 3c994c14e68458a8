"""Small pieces shared by the control laws: the output record, error limits, switching functions,
the cascade laws' argument checks and armed switch (CascadeLaw), the idle law."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, NamedTuple


class ControlOutput(NamedTuple):
    """What a control law returns each tick.

    volts_v: ESC command voltage per motor [V], seed numbering 1..4, in [0, 5].
    saturated: at least one motor (or force) hit its limit this tick.
    nonfinite: the inputs or the computed outputs were not finite; ``volts_v`` then holds
        the safe value (u_eq, the hover volts) and the law's fault counter was incremented.
    """
    volts_v: tuple[float, float, float, float]
    saturated: bool
    nonfinite: bool


@dataclass(frozen=True)
class ErrorLimits:
    """Clamps on the tracking error a law acts on, so a far waypoint gives a bounded demand."""
    max_pos_err_m: float        # horizontal error norm
    max_alt_err_m: float        # |vertical error|
    max_yaw_err_rad: float      # |wrapped yaw error|


def sgn(x: float) -> float:
    """Ideal switching, seed 000 eq. 5.79 (sgn(0) = 0)."""
    return (x > 0.0) - (x < 0.0)


def sat(x: float) -> float:
    """Boundary layer, eq. 5.80: linear inside |x| < 1, +-1 outside (x = s / Phi)."""
    return -1.0 if x < -1.0 else 1.0 if x > 1.0 else x


SWITCHING: dict[str, Callable[[float], float]] = {"sgn": sgn, "sat": sat, "tanh": math.tanh}
"""Switching functions of seed 000 sec. 5.2.1 (eq. 5.79-5.81), applied to s / Phi."""


def get_switching(name: str) -> Callable[[float], float]:
    try:
        return SWITCHING[name]
    except KeyError:
        raise ValueError(f"unknown switching function {name!r}; choose one of {sorted(SWITCHING)}"
                         ) from None


def check_cascade_args(positive: dict, non_negative: dict, *, max_yaw_err_rad: float,
                       max_tilt_rad: float) -> None:
    """The argument checks the cascade laws share: ValueError naming the first bad one."""
    for name, v in positive.items():
        if not (math.isfinite(v) and v > 0.0):
            raise ValueError(f"{name} must be positive and finite, got {v!r}")
    for name, v in non_negative.items():
        if not (math.isfinite(v) and v >= 0.0):
            raise ValueError(f"{name} must be >= 0 and finite, got {v!r}")
    if max_yaw_err_rad > math.pi:
        raise ValueError("max_yaw_err_rad must be at most pi")
    if max_tilt_rad >= math.radians(80.0):
        raise ValueError("max_tilt_rad must be below 80 deg")


class CascadeLaw:
    """What the cascade laws (ISMC/SMC, the linear cascades) share: the armed switch (disarming
    resets every state, ``reset`` is the law's) and no use for per-pack voltages."""

    holds_attitude = True             # Reference.attitude_rad: the inner loop holds it (tilt.held_tilt)
    _armed = False

    @property
    def armed(self) -> bool:
        return self._armed

    @armed.setter
    def armed(self, value: bool) -> None:
        if not value:
            self.reset()
        self._armed = bool(value)

    def reset(self) -> None:
        raise NotImplementedError

    def pack_voltages(self, volts) -> None:
        """Per-pack voltages (10 Hz); these laws do not weight motors by their packs."""


def inputs_finite(est, ref) -> bool:
    """Whether a cascade law can act on this estimate and reference: every field it reads finite
    (the optional attitude, thrust and rates only when given)."""
    return (all_finite(est.pos_ned_m) and all_finite(est.vel_ned_m_s) and all_finite(est.euler_rad)
            and all_finite(est.rates_frd_rad_s) and all_finite(ref.pos_ned_m)
            and all_finite(ref.vel_ned_m_s) and all_finite(ref.accel_ned_m_s2)
            and math.isfinite(ref.yaw_rad) and math.isfinite(ref.yaw_rate_rad_s)
            and (ref.attitude_rad is None or all_finite(ref.attitude_rad))
            and (ref.thrust_n is None or math.isfinite(ref.thrust_n))
            and (ref.rates_frd_rad_s is None or all_finite(ref.rates_frd_rad_s)))


def all_finite(values) -> bool:
    isfinite = math.isfinite
    for v in values:
        if not isfinite(v):
            return False
    return True


class IdleLaw:
    """The law of a vehicle that has none (its design failed, see boot.load_gains): zero volts
    on every motor. The commander's prearm check refuses to arm it, saying why."""

    holds_attitude = False

    def __init__(self) -> None:
        self.armed = False

    def reset(self) -> None:
        """Nothing to reset."""

    def pack_voltages(self, volts) -> None:
        """Packs do not matter to a law that never flies."""

    def update(self, est, ref) -> ControlOutput:
        return ControlOutput((0.0, 0.0, 0.0, 0.0), False, False)
