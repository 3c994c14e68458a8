"""The failsafe monitor: GCS link loss, low and critical battery, geofence. It decides, the
commander acts.

    GCS link loss   no GCS HEARTBEAT for COM_DL_LOSS_T s of the estimate's clock, once a GCS was
                    connected (two heartbeats within COM_DL_LOSS_T: a one-off HEARTBEAT is not a
                    link) -> NAV_DLL_ACT (0 off, 1 hold, 2 return, 3 land)
    battery         below BAT_LOW_THR -> return, below BAT_CRIT_THR -> land (each debounced
                    BATTERY_DEBOUNCE_S, each acted on once per flight)
    geofence        GF_MAX_HOR_DIST, GF_MAX_VER_DIST from home (0 = off), and the uploaded fence
                    (``fence``, geofence.py: inside an exclusion zone, or outside every inclusion
                    zone) -> GF_ACTION (0 none, 1 warning, 2 hold, 3 return)

Owns the inputs it watches (heartbeat times, the battery fraction), what it has already acted
on, and ``reason``, the failsafe in force (shown by the commander's ``failsafe``). ``check``
returns the actions to take, in order; it never changes a mode or the reference itself. Every
timer runs on ``StateEstimate.time_us`` and is good to one navigator period.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

from ..messages import StateEstimate
from .geofence import Geofence

BATTERY_DEBOUNCE_S = 2.0    # a battery level must stay below a threshold this long
LINK_LOST = "GCS link lost"


class Action(Enum):
    WARN = "warn"           # STATUSTEXT only
    HOLD = "hold"           # AUTO.LOITER where the reference can stop
    RTL = "rtl"
    LAND = "land"           # where the reference can stop


# NAV_DLL_ACT and GF_ACTION values (PX4 numbering) -> what the failsafe does (None: off)
DLL_ACTIONS = {0: None, 1: Action.HOLD, 2: Action.RTL, 3: Action.LAND}
GF_ACTIONS = {0: None, 1: Action.WARN, 2: Action.HOLD, 3: Action.RTL}
RCL_ACTIONS = DLL_ACTIONS       # NAV_RCL_ACT: the same numbering (the stick room, manual.py, watches it)
RC_LOST = "manual control lost"


DOING = {Action.HOLD: "holding", Action.RTL: "returning to launch", Action.LAND: "landing"}


@dataclass(frozen=True)
class Failsafe:
    """One failsafe to act on: why, what to do, the MAV_SEVERITY to say it with."""
    why: str
    action: Action
    severity: int = 2

    @property
    def text(self) -> str:
        """The STATUSTEXT that announces it."""
        if self.action is Action.WARN:
            return f"Failsafe: {self.why} (warning only)"
        return f"Failsafe: {self.why}, {DOING[self.action]}"


class FailsafeMonitor:
    def __init__(self) -> None:
        self.reason: str | None = None    # the failsafe in force
        self._last_gcs_us: int | None = None
        self._gcs_link_up = False         # two GCS heartbeats within COM_DL_LOSS_T were seen
        self._link_lost = False
        self.battery_fraction = -1.0      # state of charge 0..1; negative: unknown
        self._battery_low_since: int | None = None
        self._battery_crit_since: int | None = None
        self._battery_level = 0           # 0 ok, 1 low acted on, 2 critical acted on
        self._fence_breached = False
        self.fence = Geofence()           # the uploaded fence (the GCS mission service sets it)
        self.fence_breach: str | None = None    # why the vehicle is outside it now (None: inside)

    def rearm(self) -> None:
        """A new flight: nothing in force, the battery and fence failsafes may act again."""
        self.reason = None
        self._battery_level = 0
        self._fence_breached = False

    def heartbeat(self, now_us: int, loss_time_s: float) -> bool:
        """A GCS HEARTBEAT arrived (firmware clock); True if it ends a link loss."""
        if self._last_gcs_us is None or now_us > self._last_gcs_us:
            if self._last_gcs_us is not None and now_us - self._last_gcs_us <= loss_time_s * 1_000_000:
                self._gcs_link_up = True      # a heartbeat stream, not a one-off: a GCS is connected
            self._last_gcs_us = now_us
        if not self._link_lost:
            return False
        self._link_lost = False
        if self.reason == LINK_LOST:
            self.reason = None
        return True

    def battery(self, remaining_fraction: float) -> None:
        """State of charge 0..1 of the emptiest pack; negative or NaN if unknown."""
        known = remaining_fraction is not None and math.isfinite(remaining_fraction)
        self.battery_fraction = remaining_fraction if known else -1.0

    def check(self, est: StateEstimate, params, home_ned) -> list[Failsafe]:
        """The failsafes that trip now (in flight, at the navigator rate), in the order to act on them."""
        p = params.get
        now = est.time_us
        out: list[Failsafe] = []
        # GCS link loss
        if self._gcs_link_up and not self._link_lost and \
                now - self._last_gcs_us > p("COM_DL_LOSS_T") * 1_000_000:
            self._link_lost = True
            self._decide(out, LINK_LOST, DLL_ACTIONS.get(int(p("NAV_DLL_ACT"))))
        # battery (debounced)
        b = self.battery_fraction
        crit = 0.0 <= b < p("BAT_CRIT_THR")
        low = 0.0 <= b < p("BAT_LOW_THR")
        self._battery_crit_since = (self._battery_crit_since if self._battery_crit_since is not None else now) \
            if crit else None
        self._battery_low_since = (self._battery_low_since if self._battery_low_since is not None else now) \
            if low else None
        debounce = BATTERY_DEBOUNCE_S * 1_000_000
        if crit and self._battery_level < 2 and now - self._battery_crit_since >= debounce:
            self._battery_level = 2
            self._decide(out, f"battery critical ({b * 100:.0f} %)", Action.LAND, severity=1)
        elif low and self._battery_level < 1 and now - self._battery_low_since >= debounce:
            self._battery_level = 1
            self._decide(out, f"battery low ({b * 100:.0f} %)", Action.RTL)
        # geofence: distance and height from home
        gh, gv = p("GF_MAX_HOR_DIST"), p("GF_MAX_VER_DIST")
        hn, he, hd = home_ned
        n, e, d = est.pos_ned_m
        self.fence_breach = self.fence.breach(n, e, est.origin)
        breached = (gh > 0.0 and math.hypot(n - hn, e - he) > gh) or (gv > 0.0 and hd - d > gv) \
            or self.fence_breach is not None
        if breached and not self._fence_breached:
            self._fence_breached = True
            why = f"geofence breached ({self.fence_breach})" if self.fence_breach else "geofence breached"
            self._decide(out, why, GF_ACTIONS.get(int(p("GF_ACTION"))))
        elif not breached:
            self._fence_breached = False
        return out

    def decide(self, why: str, action: Action | None) -> list[Failsafe]:
        """A failsafe another room watches (RC loss, manual.py): in force from now, to act on."""
        out: list[Failsafe] = []
        self._decide(out, why, action)
        return out

    def _decide(self, out: list[Failsafe], why: str, action: Action | None, severity: int = 2) -> None:
        if action is None:
            return
        if action is not Action.WARN:
            self.reason = why
        out.append(Failsafe(why, action, severity))
