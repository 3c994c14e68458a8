"""The mission as navigation flies it, ArduPilot's AP_Mission: the stored items, the current item,
the DO_JUMP counters, the state and mode MISSION_CURRENT reports, and the executor that starts
and verifies each item through one table row per MAV_CMD (``COMMANDS``, mission_commands.py).

    load(items) -> start() -> enter(current) -> start(item) ... verify(item) each navigator step
                -> reach(item) -> enter(next)             past the last item: loiter (PX4)

Items (MAVLink MAV_CMD, PX4 semantics): NAV_WAYPOINT (hold param1 s, acceptance radius param2 or
NAV_ACC_RAD, yaw param4 deg, NaN faces the waypoint), NAV_LOITER_UNLIM, NAV_LOITER_TIME (param1 s),
NAV_LOITER_TURNS and NAV_LOITER_TO_ALT (reached at their position: a multicopter does not orbit
here), NAV_DELAY (param1 s where it is), NAV_LAND, NAV_TAKEOFF, NAV_RETURN_TO_LAUNCH,
DO_CHANGE_SPEED (param2 m/s), DO_JUMP (param1 target seq, param2 repeats, -1 forever),
DO_LAND_START (a marker), DO_SET_CAM_TRIGG_DIST, IMAGE_START/STOP_CAPTURE, DO_SET_ROI(_LOCATION,
_NONE), DO_SET_SERVO (no output to move: skipped, said so). Frames GLOBAL(_INT) (AMSL),
GLOBAL_RELATIVE_ALT(_INT) (above home) and LOCAL_NED.

Owns only the mission's state. The GCS mission service hands it a validated mission (the
Commander's ``load_mission``) and reads ``items``, ``current``, ``state``, ``mode`` and the
reached items back; this room never touches a link or the store. Starting, resuming and
re-pointing the mission are AP_Mission's too (start, select, load); what they and the items do
to the flight they ask of the vehicle (``MissionVehicle``, the Commander), as AP_Mission calls
its vehicle's start_command / verify_command; it never sets a mode itself.
"""
from __future__ import annotations

import math
from typing import Protocol

from quadsitl_common import mission_items as mi
from quadsitl_common.geodesy import geodetic_to_ned

from ..messages import StateEstimate
from .mission_commands import COMMANDS, DO_COMMANDS, ItemVehicle, MissionItem
from .trajectory import finite

ALT_ACC_RAD_M = 0.8         # PX4 NAV_MC_ALT_RAD: vertical acceptance of a waypoint
YAW_ERR_RAD = math.radians(12.0)   # PX4 MIS_YAW_ERR: a waypoint yaw counts as reached within this
ROI_MIN_M = 1.0             # closer to the region of interest than this, the heading is kept
CLIMB_DONE_M, CLIMB_DONE_M_S = 0.3, 0.3   # the pre-mission take-off is done this close and slow
# MISSION_CURRENT.mission_state (MAVLink MISSION_STATE) and mission_mode
MS_NO_MISSION, MS_NOT_STARTED, MS_ACTIVE, MS_PAUSED, MS_COMPLETE = 1, 2, 3, 4, 5
MISSION_MODE_IN_MISSION, MISSION_MODE_SUSPENDED = 1, 2


def item_ned(it: MissionItem, origin, home_ned, fallback_ned) -> tuple[float, float, float]:
    """An item's position in the NED frame from home; missing coordinates keep ``fallback_ned``'s.

    ``origin`` is the estimate's (lat, lon, alt AMSL) of NED zero, None before a GPS fix."""
    n, e, d = fallback_ned
    x, y, z = it.x, it.y, it.z
    if it.frame == mi.FRAME_LOCAL_NED:
        return (x if finite(x) else n, y if finite(y) else e, z if finite(z) else d)
    if origin is not None and finite(x) and finite(y) and (x, y) != (0.0, 0.0):
        n, e, _ = geodetic_to_ned(x, y, 0.0, origin)
    if finite(z):
        if it.frame in mi.AMSL_FRAMES:
            d = (origin[2] if origin is not None else 0.0) - z
        else:
            d = home_ned[2] - z
    return n, e, d


class MissionVehicle(ItemVehicle, Protocol):
    """What the mission may read and ask of the vehicle flying it (the Commander), beyond an item's."""
    home_ned: tuple[float, float, float] | None
    est: StateEstimate | None
    params: object                     # .get(name): NAV_ACC_RAD, MIS_TAKEOFF_ALT
    armed: bool
    in_mission: bool                   # in AUTO.MISSION

    def mission_infeasible(self) -> str | None: ...
    def begin_mission(self): ...                      # into MISSION; from the ground: the lift-off point
    def hold(self) -> object: ...                     # AUTO.LOITER where the reference can stop


class Mission:
    """The stored mission, its progress and the item being flown."""

    def __init__(self) -> None:
        self.items: tuple[MissionItem, ...] = ()
        self.current = 0
        self.state = MS_NOT_STARTED
        self.mode = MISSION_MODE_SUSPENDED
        self.last_reached: int | None = None     # MISSION_ITEM_REACHED: the newest item reached...
        self.reached_serial = 0                   # ...and how many reaches so far (a new one: +1)
        self._jumps: dict[int, int] = {}          # DO_JUMP seq -> jumps made
        # the executor
        self.item: MissionItem | None = None      # the item being flown
        self.phase = ""                  # "climb" (pre-mission take-off), "fly", "hold", "land", "loiter", "next"
        self._hold_until_us = 0
        self._yaw_wanted = False
        self._reached_us: int | None = None       # tick of the last reach: one per tick
        self.roi_ned: tuple[float, float, float] | None = None   # DO_SET_ROI_LOCATION: faced while flying
        self.rtl_item: int | None = None          # the NAV_RETURN_TO_LAUNCH being flown, reached at touchdown

    # ------------------------------------------------------------------ the stored mission
    def load(self, items, current_seq: int, v: MissionVehicle, now_us: int | None) -> None:
        """A new mission (validated by the GCS service, or from the store at boot). PX4 checks it
        at once and says so; flying a mission, the new one goes on from its current item."""
        self.items = tuple(items)
        self.current = current_seq if current_seq < len(self.items) else 0
        self.state = MS_NOT_STARTED
        self._jumps = {}
        self.roi_ned = None              # the old mission's region of interest is not the new one's
        why = v.mission_infeasible() if self.items else None
        if why:
            v.notify(2, why)
        if v.in_mission:
            if self.items and why:
                v.hold()
            elif self.items:
                self.enter(self.current, v, now_us)
            else:
                v.hold()
                v.notify(4, "Mission cleared: holding")

    def set_current(self, seq: int) -> bool:
        """Make item ``seq`` current; False (nothing changed) if there is no such item."""
        if not 0 <= seq < len(self.items):
            return False
        self.current = seq
        return True

    def select(self, seq, reset: bool, v: MissionVehicle, now_us: int | None) -> bool:
        """DO_SET_MISSION_CURRENT / MISSION_SET_CURRENT: False if there is no item ``seq``. ``reset``
        also restarts the DO_JUMP counters; flying the mission, it goes on from that item at once."""
        if not finite(seq) or not self.set_current(int(seq)):
            return False
        if reset:
            self._jumps = {}
        if not v.in_mission and self.state == MS_COMPLETE:
            self.set_state(MS_PAUSED, in_mission=False)        # a new start goes on from this item
        if v.in_mission and self.phase != "climb":
            self.enter(int(seq), v, now_us)
        return True

    def land_start_seq(self) -> int | None:
        """The DO_LAND_START marker's seq (PX4 flies a landing from there), None without one."""
        return next((it.seq for it in self.items if it.command == mi.CMD_DO_LAND_START), None)

    def set_state(self, state: int, in_mission: bool) -> None:
        self.state = state
        self.mode = MISSION_MODE_IN_MISSION if in_mission else MISSION_MODE_SUSPENDED

    def reach(self, seq: int, now_us: int | None) -> None:
        """MISSION_ITEM_REACHED(seq). The mission service announces one item per tick, so the
        executor reaches at most one item per tick (a DO_ item after a waypoint waits one tick)."""
        self.last_reached = seq
        self.reached_serial += 1
        self._reached_us = now_us

    # ------------------------------------------------------------------ starting, leaving, ending
    def start(self, first_seq, v: MissionVehicle, now_us: int | None) -> str | None:
        """Fly the mission (from ``first_seq``, or where it stands; a completed one from the
        start); why not, or None once started."""
        if not self.items:
            return "Mission start denied: no mission"
        why = v.mission_infeasible()
        if why:
            return why
        if not v.armed:
            return "Mission start denied: disarmed"
        if first_seq is not None and finite(first_seq) and first_seq >= 0:
            if not self.set_current(int(first_seq)):
                return f"Mission start denied: no item {int(first_seq)}"
        elif self.state == MS_COMPLETE:
            self.set_current(0)
            self._jumps = {}
        lift_off = v.begin_mission()
        self.set_state(MS_ACTIVE, in_mission=True)
        if lift_off is not None and self.items[self.current].command != mi.CMD_NAV_TAKEOFF:
            alt = v.params.get("MIS_TAKEOFF_ALT")       # PX4 climbs before the first item
            self.item, self.phase = None, "climb"
            v.ref.fly_to((lift_off[0], lift_off[1], v.home_ned[2] - alt))
            v.notify(6, f"Mission: climb to {alt:.1f} m")
            return None
        v.notify(6, f"Mission started at item {self.current}")
        self.enter(self.current, v, now_us)
        return None

    def leave(self, in_mission: bool) -> None:
        """A mode change: a started mission pauses; a mission RTL is no longer the mission's."""
        self.rtl_item = None
        if in_mission:
            self.item, self.phase = None, ""
            self.set_state(MS_PAUSED if self.state == MS_ACTIVE else self.state, in_mission=False)

    def taking_off(self) -> bool:
        return self.phase == "climb" or (self.item is not None and self.item.command == mi.CMD_NAV_TAKEOFF)

    def touchdown(self, in_mission: bool, in_rtl: bool, now_us: int | None) -> None:
        """Landed: a NAV_LAND ends the mission, a mission's NAV_RETURN_TO_LAUNCH is reached."""
        if in_mission and self.item is not None:
            self.reach(self.item.seq, now_us)
            self._end()
        elif in_rtl and self.rtl_item is not None:
            self.reach(self.rtl_item, now_us)
            self.rtl_item = None

    def _end(self) -> None:
        self.roi_ned = None
        self.set_state(MS_COMPLETE, in_mission=True)     # the executor runs only in MISSION
        self.item, self.phase = None, ""

    def _finish(self, v: MissionVehicle) -> None:
        """Past the last item: complete, loitering (PX4)."""
        self._end()
        v.hold()                                          # AUTO.LOITER where the reference can stop
        self.set_state(MS_COMPLETE, in_mission=False)
        v.notify(6, "Mission finished, loitering")

    # ------------------------------------------------------------------ the executor
    def enter(self, seq: int, v: MissionVehicle, now_us: int | None) -> None:
        """Make ``seq`` the item flown; DO_ items run at once. Ends the mission past the last item."""
        items = self.items
        for _ in range(2 * len(items) + 2):          # a DO_JUMP loop without NAV items stops here
            if not 0 <= seq < len(items):
                self._finish(v)
                return
            self.set_current(seq)
            it = items[seq]
            start, _ = COMMANDS[it.command]
            if it.command not in DO_COMMANDS:
                break
            if self._reached_us == now_us:
                self.item, self.phase = it, "next"        # run it at the next tick
                return
            seq = start(self, v, it, now_us)
        else:
            v.notify(4, "Mission: DO_JUMP loop without a position, holding")
            v.hold()
            return
        self.item, self.phase = it, "fly"
        self._yaw_wanted = False
        start(self, v, it, now_us)

    def step(self, est: StateEstimate, v: MissionVehicle, now_us: int | None) -> None:
        """At the navigator rate in MISSION: face the region of interest, verify the item flown."""
        if self._reached_us is not None and self._reached_us == now_us:
            return                            # a command reached an item this tick: one per tick
        roi = self.roi_ned
        if roi is not None:                   # face the region of interest (PX4: ROI yaw)
            dn, de = roi[0] - est.pos_ned_m[0], roi[1] - est.pos_ned_m[1]
            if math.hypot(dn, de) > ROI_MIN_M:
                v.ref.face(math.atan2(de, dn))
        if self.phase == "climb":
            if v.ref.tracker.arrived(v.ref.target_ned, tol_m=CLIMB_DONE_M, tol_vel_m_s=CLIMB_DONE_M_S):
                self.enter(self.current, v, now_us)
            return
        it = self.item
        if self.phase == "next":
            self.enter(it.seq, v, now_us)
            return
        if it is None:
            return
        _, verify = COMMANDS[it.command]
        if verify(self, v, est, it):
            self.reach(it.seq, now_us)
            self.enter(it.seq + 1, v, now_us)

    # ------------------------------------------------------------------ what the items ask (mission_commands.MissionExecutor)
    def position(self, it: MissionItem, v: MissionVehicle) -> tuple[float, float, float]:
        est = v.est
        return item_ned(it, est.origin if est is not None else None, v.home_ned, v.ref.tracker.pre_pos)

    def arrived(self, v: MissionVehicle, est: StateEstimate, it: MissionItem) -> bool:
        """At the item: the reference there, the vehicle within its acceptance radius (and heading)."""
        radius = it.params[1] if it.command == mi.CMD_NAV_WAYPOINT and finite(it.params[1]) and it.params[1] > 0 \
            else v.params.get("NAV_ACC_RAD")
        t = v.ref.target_ned
        pos = est.pos_ned_m
        if v.ref.tracker.pre_distance(t) > min(radius, 0.5):
            return False
        if math.hypot(pos[0] - t[0], pos[1] - t[1]) > radius or abs(pos[2] - t[2]) > ALT_ACC_RAD_M:
            return False
        return not self._yaw_wanted or v.ref.yaw.arrived(v.ref.yaw_sp, YAW_ERR_RAD)

    def arrive_and_hold(self, v: MissionVehicle, est: StateEstimate, it: MissionItem, hold_s: float) -> bool:
        """Arrived, then ``hold_s`` there: done."""
        if self.phase == "fly":
            if not self.arrived(v, est, it):
                return False
            self.hold_until(est.time_us + round(max(hold_s, 0.0) * 1e6))
        return self.held(est)

    def hold_until(self, time_us: int) -> None:
        self.phase, self._hold_until_us = "hold", time_us

    def held(self, est: StateEstimate) -> bool:
        return self.phase == "hold" and est.time_us >= self._hold_until_us

    def want_yaw(self) -> None:
        """The item's heading must be reached too (a waypoint's yaw)."""
        self._yaw_wanted = True

    def loiter(self) -> None:
        self.phase = "loiter"

    def landing(self) -> None:
        self.phase = "land"

    def leave_for_rtl(self, seq: int) -> None:
        """A NAV_RETURN_TO_LAUNCH: the mission is complete, the item reached at touchdown."""
        self.set_state(MS_COMPLETE, in_mission=False)
        self.item = None
        self.rtl_item = seq

    def set_roi(self, roi_ned) -> None:
        self.roi_ned = roi_ned

    def jump(self, it: MissionItem) -> int | None:
        """A DO_JUMP's target while it has repeats left (counting this one), else None."""
        target, repeat = it.params[0], it.params[1]
        done = self._jumps.get(it.seq, 0)
        if finite(target) and (not finite(repeat) or repeat < 0 or done < repeat):
            self._jumps[it.seq] = done + 1
            return int(target)
        return None

    def done(self, it: MissionItem, now_us: int | None) -> int:
        """A DO_ item done: reached, on to the next."""
        self.reach(it.seq, now_us)
        return it.seq + 1
