"""Whether a mission may be flown: PX4's MissionFeasibilityChecker, the checks that matter here.

    MIS_DIST_1WP   the first position item within this of the vehicle, on the ground (a swapped
                   lat/lon lands thousands of km away; a mission resumed in flight is fine)
    below home     no position item but a landing below home (the ground is there)
    geofence       none outside GF_MAX_HOR_DIST / GF_MAX_VER_DIST when GF_ACTION would break the
                   mission off (hold or return)
    uploaded fence no item inside an exclusion zone or outside the inclusion zones, and (beyond
                   PX4, which checks the items only) no straight leg between two position items
                   through one (geofence.py), whatever GF_ACTION (PX4 checkGeofence)

A pure function of the mission, the estimate, home and the parameters: it returns the reason
to refuse, or None, and changes nothing. The commander asks it at upload, at mode change and
at mission start.
"""
from __future__ import annotations

import math

from quadsitl_common import mission_items as mi
from quadsitl_common.geodesy import geodetic_to_ned

from ..messages import StateEstimate
from .failsafe import GF_ACTIONS, Action
from .mission import item_ned
from .mission_commands import POSITION_COMMANDS
from .trajectory import finite


def mission_infeasible(items, est: StateEstimate | None, home_ned, pre_pos, params,
                       flying: bool, fence=None) -> str | None:
    """Why ``items`` must not be flown, or None. ``home_ned`` None: home is where the vehicle
    stands; ``pre_pos`` fills the missing coordinates of a LOCAL_NED item; ``fence`` the
    uploaded geofence.Geofence (None or empty: none)."""
    if not items or est is None or est.origin is None:
        return None               # no position yet: checked again at the start
    p = params.get
    here = est.pos_ned_m
    home_d = home_ned[2] if home_ned is not None else here[2]
    home_alt_amsl = est.origin[2] - home_d
    max_1wp = p("MIS_DIST_1WP")
    # a fence that would break the mission off (GF_ACTION hold or return) must not be crossed
    acting = GF_ACTIONS.get(int(p("GF_ACTION"))) in (Action.HOLD, Action.RTL)
    fence_hor = p("GF_MAX_HOR_DIST") if acting else 0.0
    fence_ver = p("GF_MAX_VER_DIST") if acting else 0.0
    home_ne = home_ned[:2] if home_ned is not None else here[:2]
    first = True
    fenced = fence is not None and fence.loaded
    prev_ne = None
    for it in items:
        if it.command not in POSITION_COMMANDS:
            continue
        if it.frame == mi.FRAME_LOCAL_NED:
            n, e, d = item_ned(it, est.origin, home_ned, pre_pos)
            height = home_d - d
        else:
            height = (it.z - home_alt_amsl if it.frame in mi.AMSL_FRAMES else it.z) if finite(it.z) else 0.0
            n, e = home_ne
            if finite(it.x) and finite(it.y) and (it.x, it.y) != (0.0, 0.0):
                n, e, _ = geodetic_to_ned(it.x, it.y, 0.0, est.origin)
        if fenced:
            why = fence.breach(n, e, est.origin) if prev_ne is None else \
                fence.leg_breach(prev_ne, (n, e), est.origin)
            if why:
                what = f"item {it.seq}" if prev_ne is None else f"the leg to item {it.seq}"
                return f"Mission rejected: geofence violation, {what} {why}"
            prev_ne = (n, e)
        if it.command != mi.CMD_NAV_LAND and height < 0.0:
            return f"Mission rejected: item {it.seq} is {-height:.1f} m below home"
        if fence_hor > 0 and math.hypot(n - home_ne[0], e - home_ne[1]) > fence_hor:
            return f"Mission rejected: geofence violation for item {it.seq} ({fence_hor:g} m from home)"
        if fence_ver > 0 and height > fence_ver:
            return f"Mission rejected: geofence violation for item {it.seq} ({fence_ver:g} m above home)"
        if first and it.frame != mi.FRAME_LOCAL_NED and finite(it.x) and finite(it.y) \
                and (it.x, it.y) != (0.0, 0.0):
            first = False
            dist = math.hypot(n - here[0], e - here[1])      # n, e: this item, from above
            # on the ground only: a mission resumed far along its path is fine
            if max_1wp > 0 and dist >= max_1wp and not flying:
                return f"Mission rejected: first waypoint too far away: {dist:.0f} m, {max_1wp:.0f} max"
    return None
