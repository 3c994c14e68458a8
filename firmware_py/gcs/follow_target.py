"""FOLLOW_TARGET (a phone or a GCS sending where the target is: MAVSDK's follow_me plugin,
QGroundControl's "follow me", a pymavlink script) as PX4's mavlink_receiver reads it: lat, lon
(degE7), alt (m AMSL) and vel[0..2] (NED m/s); est_capabilities, attitude and covariances unused,
as in PX4. The fix goes to the commander's follow room (navigation/follow.py), which flies it in
AUTO.FOLLOW_TARGET; nothing is answered.

Bad input never flies: a latitude or longitude out of range, 0/0 (no fix yet), an infinite
altitude, a speed over MAX_TARGET_SPEED_M_S, or a fix the follow room refuses (no global position
yet, too far from the vehicle) is ignored and counted, the first of each kind said by STATUSTEXT.
A NaN altitude is "unknown" (followed at FLW_TGT_HT above home); a NaN in the velocity means none
was sent (the follow room takes it from successive fixes).
"""
from __future__ import annotations

import math
from typing import Protocol

from ..messages import StateEstimate
from ..navigation.follow import Follow, TargetFix
from .router import Handler, LinkState, Router
from .views import ParamStoreView

MAX_TARGET_SPEED_M_S = 50.0          # ours: faster than any target a quadrotor here can follow


class FollowInput(Protocol):
    follow: Follow
    est: StateEstimate | None
    params: ParamStoreView


def decode(msg) -> tuple[TargetFix | None, str | None]:
    """(TargetFix, None), or (None, why the message is refused)."""
    lat, lon, alt = msg.lat * 1e-7, msg.lon * 1e-7, float(msg.alt)
    if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
        return None, "FOLLOW_TARGET lat/lon out of range"
    if msg.lat == 0 and msg.lon == 0:
        return None, "FOLLOW_TARGET without a position (0, 0)"
    if math.isinf(alt):
        return None, "FOLLOW_TARGET alt not finite"
    vel = tuple(float(v) for v in msg.vel[:3])
    if any(math.isinf(v) for v in vel):
        return None, "FOLLOW_TARGET vel not finite"
    if any(math.isnan(v) for v in vel):
        vel = None                       # not sent: from the fixes
    elif math.sqrt(vel[0] ** 2 + vel[1] ** 2 + vel[2] ** 2) > MAX_TARGET_SPEED_M_S:
        return None, f"FOLLOW_TARGET speed > {MAX_TARGET_SPEED_M_S:g} m/s"
    return TargetFix(lat, lon, alt, vel), None


class FollowTargetHandler:
    def __init__(self, router: Router, commander: FollowInput):
        self.router, self.commander = router, commander

    def handlers(self) -> dict[str, Handler]:
        return {"FOLLOW_TARGET": self.handle_follow_target}

    def handle_follow_target(self, ls: LinkState, msg, now: int) -> None:
        fix, why = decode(msg)
        if why is None:
            c = self.commander
            why = c.follow.input(fix, now, c.est, c.params)
            why = f"FOLLOW_TARGET: {why}" if why else None
        if why:
            self.router.count_bad(why)
