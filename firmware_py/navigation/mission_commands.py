"""What each mission item does: one row per MAV_CMD, ``COMMANDS = {MAV_CMD: (start, verify)}``,
as ArduPilot's vehicle answers AP_Mission's start_command / verify_command.

A NAV_ item's ``start`` sets the flight up (a target, a landing, a return) and its ``verify``
says, at each navigator step, whether it is done; a DO_ item has no verify: it is done when
started and its ``start`` returns the seq to go on with (the next one, or a DO_JUMP's target).
The table is also what the GCS upload validator accepts (gcs/missions.py): one list of what the
firmware flies. LOITER_TURNS and LOITER_TO_ALT are reached at their position and altitude (a
multicopter does not orbit here); DO_SET_SERVO has no output to move (the outputs are the
motors) and is skipped, said so. CONDITION_YAW (ArduPilot copter missions) turns in place and
is done when the heading is reached.

The rows hold no state: they ask the mission (``MissionExecutor``, mission.py) and the vehicle
flying it (``ItemVehicle``, the Commander) through the narrow views below, and never set a mode.
"""
from __future__ import annotations

import math
from typing import Callable, Protocol

from quadsitl_common import mission_items as mi
from quadsitl_common.rotations import wrap_pi

from ..messages import StateEstimate
from .reference import ReferenceGenerator
from .trajectory import finite
from .yaw import yaw_target

YAW_TO_WAYPOINT_MIN_M = 1.0 # a waypoint with yaw NaN this far away or more is faced


class MissionItem(Protocol):
    """A stored item as navigation reads it (the storage's and the GCS service's MissionItem)."""
    seq: int
    frame: int                         # MAV_FRAME
    command: int                       # MAV_CMD
    params: tuple[float, float, float, float]
    z: float                           # altitude [m] by frame; LOCAL_NED: down [m]

    @property
    def x(self) -> float: ...          # latitude [deg] (global frames), north [m] (LOCAL_NED)

    @property
    def y(self) -> float: ...


class ItemVehicle(Protocol):
    """What an item may ask of the vehicle flying it (the Commander)."""
    ref: ReferenceGenerator            # where to fly (fly_to) and where the reference is

    def notify(self, severity: int, text: str) -> None: ...
    def change_speed(self, speed_m_s: float) -> object: ...
    def set_trigger_distance(self, dist_m: float) -> None: ...
    def start_capture(self, interval_s: float, count: float) -> object: ...
    def stop_capture(self) -> object: ...
    def mission_rtl(self) -> None: ...                 # leave MISSION for RTL
    def start_landing(self, ne) -> None: ...           # land at ne, still in MISSION


class MissionExecutor(Protocol):
    """What an item may ask of the mission executing it (mission.Mission)."""
    phase: str
    roi_ned: tuple[float, float, float] | None

    def position(self, it: MissionItem, v: ItemVehicle) -> tuple[float, float, float]: ...
    def arrived(self, v: ItemVehicle, est: StateEstimate, it: MissionItem) -> bool: ...
    def arrive_and_hold(self, v: ItemVehicle, est: StateEstimate, it: MissionItem, hold_s: float) -> bool: ...
    def hold_until(self, time_us: int) -> None: ...
    def held(self, est: StateEstimate) -> bool: ...
    def want_yaw(self) -> None: ...
    def loiter(self) -> None: ...
    def landing(self) -> None: ...
    def leave_for_rtl(self, seq: int) -> None: ...
    def set_roi(self, roi_ned) -> None: ...
    def jump(self, it: MissionItem) -> int | None: ...
    def done(self, it: MissionItem, now_us: int | None) -> int: ...


# ---------------------------------------------------------------------- NAV_ items: start, verify
def _start_position(m: MissionExecutor, v: ItemVehicle, it: MissionItem, now_us) -> None:
    v.ref.fly_to(m.position(it, v))


def _start_waypoint(m: MissionExecutor, v: ItemVehicle, it: MissionItem, now_us) -> None:
    n, e, d = m.position(it, v)
    yaw = None
    if m.roi_ned is not None:
        pass                                     # the region of interest decides the heading
    elif finite(it.params[3]):
        yaw = wrap_pi(math.radians(it.params[3]))
        m.want_yaw()
    else:
        # yaw NaN (MAVSDK's and QGC's default): face the waypoint, as PX4 does (MPC_YAW_MODE 0);
        # a short hop keeps the heading (a bearing over a metre or less is noise)
        pn, pe, _ = v.ref.target_ned
        if math.hypot(n - pn, e - pe) > YAW_TO_WAYPOINT_MIN_M:
            yaw = math.atan2(e - pe, n - pn)
    v.ref.fly_to((n, e, d), yaw)


def _start_takeoff(m: MissionExecutor, v: ItemVehicle, it: MissionItem, now_us) -> None:
    _, _, d = m.position(it, v)
    pn, pe, pd = v.ref.tracker.pre_pos
    if d > pd:                                   # already above the item's altitude
        d = pd
    v.ref.fly_to((pn, pe, d))                        # PX4 climbs straight up


def _start_land(m: MissionExecutor, v: ItemVehicle, it: MissionItem, now_us) -> None:
    n, e, _ = m.position(it, v)
    m.landing()
    v.start_landing((n, e))


def _start_delay(m: MissionExecutor, v: ItemVehicle, it: MissionItem, now_us) -> None:
    m.hold_until((now_us or 0) + round(max(it.params[0], 0.0) * 1e6))   # where we are, param1 s


def _start_rtl(m: MissionExecutor, v: ItemVehicle, it: MissionItem, now_us) -> None:
    m.leave_for_rtl(it.seq)                      # complete: PX4 shows AUTO.RTL
    v.mission_rtl()
    v.notify(6, "Mission: returning to launch")


def _start_condition_yaw(m: MissionExecutor, v: ItemVehicle, it: MissionItem, now_us) -> None:
    # ArduPilot copter's CONDITION_YAW: param1 angle, param3 direction, param4 relative; the
    # position target is kept and the item is done when the heading is (2 deg). A bad item is
    # said and passed over (the upload does not check its parameters).
    target, why = yaw_target(v.ref.yaw_sp, it.params[0], it.params[2], it.params[3])
    if why:
        v.notify(4, f"Mission: item {it.seq} CONDITION_YAW skipped: {why}")
        return
    v.ref.face(target)


def _verify_heading(m: MissionExecutor, v: ItemVehicle, est: StateEstimate, it: MissionItem) -> bool:
    return v.ref.yaw.arrived(v.ref.yaw_sp)


def _verify_hold_param1(m: MissionExecutor, v: ItemVehicle, est: StateEstimate, it: MissionItem) -> bool:
    return m.arrive_and_hold(v, est, it, it.params[0] if finite(it.params[0]) else 0.0)


def _verify_position(m: MissionExecutor, v: ItemVehicle, est: StateEstimate, it: MissionItem) -> bool:
    return m.arrive_and_hold(v, est, it, 0.0)


def _verify_loiter_unlim(m: MissionExecutor, v: ItemVehicle, est: StateEstimate, it: MissionItem) -> bool:
    if m.phase == "fly" and m.arrived(v, est, it):
        m.loiter()                               # stays on this item until told otherwise
    return False


def _verify_delay(m: MissionExecutor, v: ItemVehicle, est: StateEstimate, it: MissionItem) -> bool:
    return m.held(est)


def _verify_never(m: MissionExecutor, v: ItemVehicle, est: StateEstimate, it: MissionItem) -> bool:
    return False                                 # NAV_LAND ends at touchdown


# ---------------------------------------------------------------------- DO_ items: start only
def _do_change_speed(m: MissionExecutor, v: ItemVehicle, it: MissionItem, now_us) -> int:
    speed = it.params[1]
    if finite(speed) and speed > 0:
        v.change_speed(speed)
    elif finite(speed) and speed == -2:
        v.change_speed(math.nan)
    return m.done(it, now_us)


def _do_trigger_distance(m: MissionExecutor, v: ItemVehicle, it: MissionItem, now_us) -> int:
    v.set_trigger_distance(it.params[0])
    return m.done(it, now_us)


def _do_land_start(m: MissionExecutor, v: ItemVehicle, it: MissionItem, now_us) -> int:
    return m.done(it, now_us)                   # a marker: nothing to do when flown through


def _do_roi(m: MissionExecutor, v: ItemVehicle, it: MissionItem, now_us) -> int:
    located = it.command == mi.CMD_DO_SET_ROI_LOCATION or (
        it.command == mi.CMD_DO_SET_ROI and it.params[0] == mi.ROI_LOCATION)
    m.set_roi(m.position(it, v) if located else None)
    return m.done(it, now_us)


def _do_start_capture(m: MissionExecutor, v: ItemVehicle, it: MissionItem, now_us) -> int:
    v.start_capture(it.params[1], it.params[2])
    return m.done(it, now_us)


def _do_stop_capture(m: MissionExecutor, v: ItemVehicle, it: MissionItem, now_us) -> int:
    v.stop_capture()
    return m.done(it, now_us)


def _do_servo(m: MissionExecutor, v: ItemVehicle, it: MissionItem, now_us) -> int:
    # the outputs are the four motors: none to set
    v.notify(6, f"Mission: servo {it.params[0]:g} is no output here, item {it.seq} skipped")
    return m.done(it, now_us)


def _do_jump(m: MissionExecutor, v: ItemVehicle, it: MissionItem, now_us) -> int:
    target = m.jump(it)
    return m.done(it, now_us) if target is None else target


Start = Callable[..., "int | None"]     # (mission, vehicle, item, now_us) -> next seq (DO_) or None (NAV_)
Verify = Callable[..., bool]           # (mission, vehicle, estimate, item) -> the item is done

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
    mi.CMD_CONDITION_YAW: (_start_condition_yaw, _verify_heading),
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
