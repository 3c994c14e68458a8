"""Arming, take-off, hold and landing: the vehicle's flight state and its reference.

This is the first part of the flight-mode logic (PX4's commander + navigator):
it owns the armed state and the navigation state, answers commands with a
MAV_RESULT-like outcome and a reason, and produces the Reference the controller
tracks each tick. Missions, RTL and failsafes extend it (the GCS issue).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from typing import Callable

from ..messages import Reference, StateEstimate
from .trajectory import AxisLimits, PositionTracker

LANDED_ALT_M = 0.3          # below this height above home with no vertical speed...
LANDED_SPEED_M_S = 0.15
LANDED_TIME_S = 1.0         # ...for this long: touchdown
MAX_LAND_REF_BELOW_M = 0.5  # the land reference stops this far below home (no windup)


class NavState(Enum):
    IDLE = "idle"               # on the ground (armed or not)
    TAKEOFF = "takeoff"
    HOLD = "hold"
    LAND = "land"


class Outcome(Enum):
    ACCEPTED = 0
    TEMPORARILY_REJECTED = 1
    DENIED = 2
    FAILED = 4
    IN_PROGRESS = 5


@dataclass
class CommandResult:
    outcome: Outcome
    reason: str = ""


class Commander:
    def __init__(self, params, notify: Callable[[int, str], None]):
        self.params = params
        self.notify = notify          # (MAV_SEVERITY, text) -> STATUSTEXT
        self.armed = False
        self.nav = NavState.IDLE
        self.home_ned: tuple[float, float, float] | None = None
        self.target_ned = (0.0, 0.0, 0.0)
        self.yaw_sp = 0.0
        self.tracker = PositionTracker()
        self.est: StateEstimate | None = None
        self._landed_for_s = 0.0
        self._last_us: int | None = None
        self.landed = True

    # ------------------------------------------------------------------ commands
    def prearm_failure(self) -> str | None:
        est = self.est
        if est is None or not est.valid:
            return "Preflight Fail: estimator not ready (no attitude or position yet)"
        if est.origin is None:
            return "Preflight Fail: no GPS fix, home not set"
        return None

    def arm(self, force: bool = False) -> CommandResult:
        if self.armed:
            return CommandResult(Outcome.ACCEPTED, "already armed")
        if not force:
            why = self.prearm_failure()
            if why:
                self.notify(3, why)
                return CommandResult(Outcome.DENIED, why)
        est = self.est
        self.armed = True
        self.nav = NavState.IDLE
        pos = est.pos_ned_m if est is not None else (0.0, 0.0, 0.0)
        self.home_ned = pos
        self.target_ned = pos
        self.yaw_sp = est.euler_rad[2] if est is not None else 0.0
        self.tracker.reset(pos)
        self.notify(6, "Armed")
        return CommandResult(Outcome.ACCEPTED)

    def disarm(self, force: bool = False) -> CommandResult:
        if not self.armed:
            return CommandResult(Outcome.ACCEPTED, "already disarmed")
        if not force and not self.landed:
            why = "Disarming denied: not landed"
            self.notify(4, why)
            return CommandResult(Outcome.DENIED, why)
        self.armed = False
        self.nav = NavState.IDLE
        self.notify(6, "Disarmed")
        return CommandResult(Outcome.ACCEPTED)

    def takeoff(self, altitude_m: float | None = None) -> CommandResult:
        if not self.armed:
            return CommandResult(Outcome.DENIED, "Takeoff denied: disarmed")
        alt = self.params.get("MIS_TAKEOFF_ALT") if altitude_m is None or not math.isfinite(altitude_m) \
            else altitude_m
        if not 0.5 <= alt <= 1000.0:
            return CommandResult(Outcome.DENIED, f"Takeoff denied: altitude {alt:g} m outside 0.5..1000 m")
        hn, he, hd = self.home_ned
        est = self.est
        start = est.pos_ned_m if est is not None else self.home_ned
        if self.nav is NavState.IDLE:
            self.tracker.reset(start)
        self.target_ned = (start[0], start[1], hd - alt)
        self.nav = NavState.TAKEOFF
        self.landed = False
        self.notify(6, f"Takeoff to {alt:.1f} m")
        return CommandResult(Outcome.ACCEPTED)

    def land(self) -> CommandResult:
        if not self.armed:
            return CommandResult(Outcome.DENIED, "Land denied: disarmed")
        if self.nav is NavState.IDLE:
            return CommandResult(Outcome.ACCEPTED, "already landed")
        self.nav = NavState.LAND
        self._landed_for_s = 0.0
        self.notify(6, "Landing")
        return CommandResult(Outcome.ACCEPTED)

    def hold(self) -> CommandResult:
        if not self.armed or self.nav is NavState.IDLE:
            return CommandResult(Outcome.DENIED, "Hold denied: not flying")
        est = self.est
        self.target_ned = est.pos_ned_m if est is not None else self.tracker.pos
        self.nav = NavState.HOLD
        return CommandResult(Outcome.ACCEPTED)

    # ------------------------------------------------------------------ every tick
    @property
    def flying(self) -> bool:
        return self.armed and self.nav is not NavState.IDLE

    def update(self, est: StateEstimate) -> Reference | None:
        """Advance the navigation state; the Reference to track, or None (motors idle)."""
        dt = 0.0 if self._last_us is None else (est.time_us - self._last_us) * 1e-6
        dt = min(max(dt, 0.0), 0.1)      # clamp: a paused or jumping clock never yanks the reference
        self._last_us = est.time_us
        self.est = est
        if not self.flying or dt <= 0.0:
            return None
        p = self.params.get
        xy = AxisLimits(p("MPC_XY_VEL_MAX"), p("MPC_ACC_HOR"))
        up = AxisLimits(p("MPC_Z_VEL_MAX_UP"), p("MPC_ACC_HOR"))
        down = p("MPC_Z_VEL_MAX_DN")
        if self.nav is NavState.LAND:
            down = p("MPC_LAND_SPEED")
            hd = self.home_ned[2]
            self.target_ned = (self.tracker.pos[0], self.tracker.pos[1], hd + MAX_LAND_REF_BELOW_M)
            height = hd - est.pos_ned_m[2]
            if height < LANDED_ALT_M and abs(est.vel_ned_m_s[2]) < LANDED_SPEED_M_S:
                self._landed_for_s += dt
            else:
                self._landed_for_s = 0.0
            if self._landed_for_s >= LANDED_TIME_S:
                self.landed = True
                self.notify(6, "Landing detected")
                self.disarm()
                return None
        self.tracker.step(self.target_ned, xy, up, down, dt)
        if self.nav is NavState.TAKEOFF and self.tracker.pos == self.target_ned:
            self.nav = NavState.HOLD
            self.notify(6, "Takeoff complete, holding")
        return Reference(self.tracker.pos, self.tracker.vel, self.tracker.acc, self.yaw_sp, 0.0)
