"""The mission as navigation flies it, ArduPilot's AP_Mission: the stored items, the current item,
the DO_JUMP counters, the state and mode MISSION_CURRENT reports, and the executor that starts
and verifies each item through one table row per MAV_CMD (``COMMANDS``).

    load(items) -> enter(current) -> start(item) ... verify(item) each navigator step
                -> reach(item) -> enter(next)             past the last item: loiter (PX4)

Items (MAVLink MAV_CMD, PX4 semantics): NAV_WAYPOINT (hold param1 s, acceptance radius param2 or
NAV_ACC_RAD, yaw param4 deg, NaN faces the waypoint), NAV_LOITER_UNLIM, NAV_LOITER_TIME (param1 s),
NAV_LOITER_TURNS and NAV_LOITER_TO_ALT (reached at their position: a multicopter does not orbit
here), NAV_DELAY (param1 s where it is), NAV_LAND, NAV_TAKEOFF, NAV_RETURN_TO_LAUNCH,
DO_CHANGE_SPEED (param2 m/s), DO_JUMP (param1 target seq, param2 repeats, -1 forever),
DO_LAND_START (a marker), DO_SET_CAM_TRIGG_DIST, IMAGE_START/STOP_CAPTURE, DO_SET_ROI(_LOCATION,
_NONE), DO_SET_SERVO (no output to move: skipped, said so). Frames GLOBAL(_INT) (AMSL),
GLOBAL_RELATIVE_ALT(_INT) (above home) and LOCAL_NED. ``COMMANDS`` is also what the GCS upload
validator (gcs/missions.py) accepts: one list of what the firmware flies.

Owns only the mission's state. The GCS mission service hands it a validated mission (the
Commander's ``load_mission``) and reads ``items``, ``current``, ``state``, ``mode`` and the
reached items back; this room never touches a link or the store. What an item does to the flight
it asks of its vehicle (``MissionVehicle``, the Commander), as AP_Mission calls its vehicle's
start_command / verify_command; it never sets a mode itself.
"""
from __future__ import annotations

import math
from typing import Callable, Protocol

from quadsitl_common import mission_items as mi
from quadsitl_common.geodesy import geodetic_to_ned
from quadsitl_common.rotations import wrap_pi

from ..messages import StateEstimate
from ..storage.mission_store import MissionItem
from .trajectory import PathTracker, YawTracker

ALT_ACC_RAD_M = 0.8         # PX4 NAV_MC_ALT_RAD: vertical acceptance of a waypoint
YAW_ERR_RAD = math.radians(12.0)   # PX4 MIS_YAW_ERR: a waypoint yaw counts as reached within this
YAW_TO_WAYPOINT_MIN_M = 1.0 # a waypoint with yaw NaN this far away or more is faced
ROI_MIN_M = 1.0             # closer to the region of interest than this, the heading is kept
CLIMB_DONE_M, CLIMB_DONE_M_S = 0.3, 0.3   # the pre-mission take-off is done this close and slow
# MISSION_CURRENT.mission_state (MAVLink MISSION_STATE) and mission_mode
MS_NO_MISSION, MS_NOT_STARTED, MS_ACTIVE, MS_PAUSED, MS_COMPLETE = 1, 2, 3, 4, 5
MISSION_MODE_IN_MISSION, MISSION_MODE_SUSPENDED = 1, 2


def finite(x) -> bool:
    return x is not None and math.isfinite(x)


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


class MissionVehicle(Protocol):
    """What the executor may read and ask of the vehicle flying the mission (the Commander)."""
    tracker: PathTracker               # read: where the reference is
    yaw: YawTracker                    # read: whether the heading has arrived
    target_ned: tuple[float, float, float]
    yaw_sp: float
    home_ned: tuple[float, float, float] | None
    est: StateEstimate | None
    params: object                     # .get(name): NAV_ACC_RAD

    def notify(self, severity: int, text: str) -> None: ...
    def fly_to(self, target_ned, yaw_rad: float | None = None) -> None: ...
    def face(self, yaw_rad: float) -> None: ...
    def change_speed(self, speed_m_s: float) -> object: ...
    def set_trigger_distance(self, dist_m: float) -> None: ...
    def start_capture(self, interval_s: float, count: float) -> object: ...
    def stop_capture(self) -> object: ...
    def hold(self) -> object: ...
    def mission_rtl(self) -> None: ...                 # leave MISSION for RTL
    def mission_land(self, ne) -> None: ...            # land at ne, still in MISSION
    def mission_finished(self) -> None: ...            # loiter where the reference can stop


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
    def load(self, items, current_seq: int = 0) -> None:
        """A new mission (validated by the GCS service, or from the store at boot)."""
        self.items = tuple(items)
        self.current = current_seq if current_seq < len(self.items) else 0
        self.state = MS_NOT_STARTED
        self._jumps = {}
        self.roi_ned = None              # the old mission's region of interest is not the new one's

    def set_current(self, seq: int) -> bool:
        """Make item ``seq`` current; False (nothing changed) if there is no such item."""
        if not 0 <= seq < len(self.items):
            return False
        self.current = seq
        return True

    def restart(self) -> None:
        """From the first item, the DO_JUMP counters reset (a new start of a completed mission)."""
        self.set_current(0)
        self._jumps = {}

    def reset_jumps(self) -> None:
        self._jumps = {}

    def set_state(self, state: int, in_mission: bool) -> None:
        self.state = state
        self.mode = MISSION_MODE_IN_MISSION if in_mission else MISSION_MODE_SUSPENDED

    def reach(self, seq: int, now_us: int | None) -> None:
        """MISSION_ITEM_REACHED(seq). The mission service announces one item per tick, so the
        executor reaches at most one item per tick (a DO_ item after a waypoint waits one tick)."""
        self.last_reached = seq
        self.reached_serial += 1
        self._reached_us = now_us

    # ------------------------------------------------------------------ leaving and ending
    def leave(self, in_mission: bool) -> None:
        """A mode change: a started mission pauses; a mission RTL is no longer the mission's."""
        self.rtl_item = None
        if in_mission:
            self.item, self.phase = None, ""
            self.set_state(MS_PAUSED if self.state == MS_ACTIVE else self.state, in_mission=False)

    def climb_first(self) -> None:
        """PX4 climbs to MIS_TAKEOFF_ALT before a first item that is not a take-off."""
        self.item, self.phase = None, "climb"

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
        v.mission_finished()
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
                v.face(math.atan2(de, dn))
        if self.phase == "climb":
            if v.tracker.arrived(v.target_ned, tol_m=CLIMB_DONE_M, tol_vel_m_s=CLIMB_DONE_M_S):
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

    def position(self, it: MissionItem, v: MissionVehicle) -> tuple[float, float, float]:
        est = v.est
        return item_ned(it, est.origin if est is not None else None, v.home_ned, v.tracker.pre_pos)

    def _arrived(self, v: MissionVehicle, est: StateEstimate, it: MissionItem) -> bool:
        radius = it.params[1] if it.command == mi.CMD_NAV_WAYPOINT and finite(it.params[1]) and it.params[1] > 0 \
            else v.params.get("NAV_ACC_RAD")
        t = v.target_ned
        pos = est.pos_ned_m
        if v.tracker.pre_distance(t) > min(radius, 0.5):
            return False
        if math.hypot(pos[0] - t[0], pos[1] - t[1]) > radius or abs(pos[2] - t[2]) > ALT_ACC_RAD_M:
            return False
        return not self._yaw_wanted or v.yaw.arrived(v.yaw_sp, YAW_ERR_RAD)

    def _arrive_and_hold(self, v: MissionVehicle, est: StateEstimate, it: MissionItem, hold_s: float) -> bool:
        if self.phase == "fly":
            if not self._arrived(v, est, it):
                return False
            self._hold_until_us = est.time_us + round(max(hold_s, 0.0) * 1e6)
            self.phase = "hold"
        return self.phase == "hold" and est.time_us >= self._hold_until_us

    def _done(self, it: MissionItem, now_us: int | None) -> int:
        """A DO_ item done: reached, on to the next."""
        self.reach(it.seq, now_us)
        return it.seq + 1


# ---------------------------------------------------------------------- NAV_ items: start, verify
def _start_position(m: Mission, v: MissionVehicle, it: MissionItem, now_us) -> None:
    v.fly_to(m.position(it, v))


def _start_waypoint(m: Mission, v: MissionVehicle, it: MissionItem, now_us) -> None:
    n, e, d = m.position(it, v)
    yaw = None
    if m.roi_ned is not None:
        pass                                     # the region of interest decides the heading
    elif finite(it.params[3]):
        yaw = wrap_pi(math.radians(it.params[3]))
        m._yaw_wanted = True
    else:
        # yaw NaN (MAVSDK's and QGC's default): face the waypoint, as PX4 does (MPC_YAW_MODE 0);
        # a short hop keeps the heading (a bearing over a metre or less is noise)
        pn, pe, _ = v.target_ned
        if math.hypot(n - pn, e - pe) > YAW_TO_WAYPOINT_MIN_M:
            yaw = math.atan2(e - pe, n - pn)
    v.fly_to((n, e, d), yaw)


def _start_takeoff(m: Mission, v: MissionVehicle, it: MissionItem, now_us) -> None:
    _, _, d = m.position(it, v)
    pn, pe, pd = v.tracker.pre_pos
    if d > pd:                                   # already above the item's altitude
        d = pd
    v.fly_to((pn, pe, d))                        # PX4 climbs straight up


def _start_land(m: Mission, v: MissionVehicle, it: MissionItem, now_us) -> None:
    n, e, _ = m.position(it, v)
    m.phase = "land"
    v.mission_land((n, e))


def _start_delay(m: Mission, v: MissionVehicle, it: MissionItem, now_us) -> None:
    m.phase = "hold"                             # hold where we are for param1 s
    m._hold_until_us = (now_us or 0) + round(max(it.params[0], 0.0) * 1e6)


def _start_rtl(m: Mission, v: MissionVehicle, it: MissionItem, now_us) -> None:
    m.set_state(MS_COMPLETE, in_mission=False)   # leaves MISSION for RTL (PX4 shows AUTO.RTL)
    m.item = None
    v.mission_rtl()
    m.rtl_item = it.seq
    v.notify(6, "Mission: returning to launch")


def _verify_hold_param1(m: Mission, v: MissionVehicle, est: StateEstimate, it: MissionItem) -> bool:
    return m._arrive_and_hold(v, est, it, it.params[0] if finite(it.params[0]) else 0.0)


def _verify_position(m: Mission, v: MissionVehicle, est: StateEstimate, it: MissionItem) -> bool:
    return m._arrive_and_hold(v, est, it, 0.0)


def _verify_loiter_unlim(m: Mission, v: MissionVehicle, est: StateEstimate, it: MissionItem) -> bool:
    if m.phase == "fly" and m._arrived(v, est, it):
        m.phase = "loiter"                       # stays on this item until told otherwise
    return False


def _verify_delay(m: Mission, v: MissionVehicle, est: StateEstimate, it: MissionItem) -> bool:
    return est.time_us >= m._hold_until_us


def _verify_never(m: Mission, v: MissionVehicle, est: StateEstimate, it: MissionItem) -> bool:
    return False                                 # NAV_LAND ends at touchdown


# ---------------------------------------------------------------------- DO_ items: start only
def _do_change_speed(m: Mission, v: MissionVehicle, it: MissionItem, now_us) -> int:
    speed = it.params[1]
    if finite(speed) and speed > 0:
        v.change_speed(speed)
    elif finite(speed) and speed == -2:
        v.change_speed(math.nan)
    return m._done(it, now_us)


def _do_trigger_distance(m: Mission, v: MissionVehicle, it: MissionItem, now_us) -> int:
    v.set_trigger_distance(it.params[0])
    return m._done(it, now_us)


def _do_land_start(m: Mission, v: MissionVehicle, it: MissionItem, now_us) -> int:
    return m._done(it, now_us)                   # a marker: nothing to do when flown through


def _do_roi(m: Mission, v: MissionVehicle, it: MissionItem, now_us) -> int:
    located = it.command == mi.CMD_DO_SET_ROI_LOCATION or (
        it.command == mi.CMD_DO_SET_ROI and it.params[0] == mi.ROI_LOCATION)
    m.roi_ned = m.position(it, v) if located else None
    return m._done(it, now_us)


def _do_start_capture(m: Mission, v: MissionVehicle, it: MissionItem, now_us) -> int:
    v.start_capture(it.params[1], it.params[2])
    return m._done(it, now_us)


def _do_stop_capture(m: Mission, v: MissionVehicle, it: MissionItem, now_us) -> int:
    v.stop_capture()
    return m._done(it, now_us)


def _do_servo(m: Mission, v: MissionVehicle, it: MissionItem, now_us) -> int:
    # the outputs are the four motors: none to set
    v.notify(6, f"Mission: servo {it.params[0]:g} is no output here, item {it.seq} skipped")
    return m._done(it, now_us)


def _do_jump(m: Mission, v: MissionVehicle, it: MissionItem, now_us) -> int:
    target, repeat = it.params[0], it.params[1]
    done = m._jumps.get(it.seq, 0)
    if finite(target) and (not finite(repeat) or repeat < 0 or done < repeat):
        m._jumps[it.seq] = done + 1
        return int(target)
    return m._done(it, now_us)


Start = Callable[[Mission, MissionVehicle, MissionItem, "int | None"], "int | None"]
Verify = Callable[[Mission, MissionVehicle, StateEstimate, MissionItem], bool]

# MAV_CMD -> (start, verify). A NAV_ item's start sets the flight up and its verify says when it
# is done; a DO_ item (verify None) is done when started, its start returning the next seq.
COMMANDS: dict[int, tuple[Start, Verify | None]] = {
    mi.CMD_NAV_WAYPOINT: (_start_waypoint, _verify_hold_param1),
    mi.CMD_NAV_LOITER_UNLIM: (_start_position, _verify_loiter_unlim),
    mi.CMD_NAV_LOITER_TURNS: (_start_position, _verify_position),
    mi.CMD_NAV_LOITER_TIME: (_start_position, _verify_hold_param1),
    mi.CMD_NAV_RETURN_TO_LAUNCH: (_start_rtl, _verify_never),
    mi.CMD_NAV_LAND: (_start_land, _verify_never),
    mi.CMD_NAV_TAKEOFF: (_start_takeoff, _verify_position),
    mi.CMD_NAV_LOITER_TO_ALT: (_start_position, _verify_position),
    mi.CMD_NAV_DELAY: (_start_delay, _verify_delay),
    mi.CMD_DO_JUMP: (_do_jump, None),
    mi.CMD_DO_CHANGE_SPEED: (_do_change_speed, None),
    mi.CMD_DO_SET_SERVO: (_do_servo, None),
    mi.CMD_DO_LAND_START: (_do_land_start, None),
    mi.CMD_DO_SET_ROI_LOCATION: (_do_roi, None),
    mi.CMD_DO_SET_ROI_NONE: (_do_roi, None),
    mi.CMD_DO_SET_ROI: (_do_roi, None),
    mi.CMD_DO_SET_CAM_TRIGG_DIST: (_do_trigger_distance, None),
    mi.CMD_IMAGE_START_CAPTURE: (_do_start_capture, None),
    mi.CMD_IMAGE_STOP_CAPTURE: (_do_stop_capture, None),
}
DO_COMMANDS = frozenset(cmd for cmd, (_, verify) in COMMANDS.items() if verify is None)
# the items with a position: feasibility checks them, the upload validator wants one
POSITION_COMMANDS = frozenset({mi.CMD_NAV_WAYPOINT, mi.CMD_NAV_LOITER_UNLIM, mi.CMD_NAV_LOITER_TIME,
                               mi.CMD_NAV_LAND, mi.CMD_NAV_TAKEOFF, mi.CMD_NAV_LOITER_TURNS,
                               mi.CMD_NAV_LOITER_TO_ALT})
