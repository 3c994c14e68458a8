"""Flight modes, the mission executor and the failsafes: the vehicle's flight state and its reference.

PX4's commander + navigator in one place. It owns the armed state and the navigation state,
answers commands with a MAV_RESULT-like outcome and a reason, and produces the Reference the
controller tracks each tick (position, velocity, acceleration, yaw, yaw rate; trajectory.py).
Two entry points, as PX4 runs its navigator slower than its position controller:
``update(est)`` every tick steps the reference toward the target (smooth at the loop rate);
``navigate(est)`` at tens of Hz (the Vehicle: 50 Hz) makes the decisions: take-off done, the
mission item reached and the next one entered, RTL phases, touchdown, failsafes, and the
speed limits from the parameters. Commands set the target at once; the reference follows it
from the next tick.

    IDLE --arm/takeoff--> TAKEOFF --> LOITER <--> MISSION / POSCTL
                 any flying state --> RTL (climb, return, land) --> IDLE (disarmed)
                 any flying state --> LAND --> IDLE (disarmed)

Mission items (MAVLink MAV_CMD, PX4 semantics): NAV_WAYPOINT (hold param1 s, acceptance radius
param2 or NAV_ACC_RAD, yaw param4 deg, NaN keeps the heading), NAV_LOITER_UNLIM, NAV_LOITER_TIME
(param1 s), NAV_LAND, NAV_TAKEOFF, NAV_RETURN_TO_LAUNCH, DO_CHANGE_SPEED (param2 m/s), DO_JUMP
(param1 target seq, param2 repeats, -1 forever); frames GLOBAL(_INT) (AMSL), GLOBAL_RELATIVE_ALT
(_INT) (above home) and LOCAL_NED. At the end of a mission the vehicle loiters (PX4), unless the
last item landed or returned.

Failsafes (each announced by ``notify`` and visible in ``nav`` and ``failsafe``): GCS link loss
(no GCS HEARTBEAT for COM_DL_LOSS_T s of the estimate's clock, once a GCS was connected, i.e.
sent two heartbeats within COM_DL_LOSS_T: a single one-off HEARTBEAT is not a link) -> RTL;
battery below BAT_LOW_THR -> RTL, below BAT_CRIT_THR -> LAND; geofence (GF_MAX_HOR_DIST,
GF_MAX_VER_DIST from home, 0 = off) -> RTL. Every timer runs on ``StateEstimate.time_us``
and is good to one navigator period.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from typing import Callable

from quadsitl_common.geodesy import geodetic_to_ned, ned_to_geodetic

from ..messages import Reference, StateEstimate
from .trajectory import PathLimits, PathTracker, YawTracker, wrap_pi

LANDED_ALT_M = 0.3          # below this height above home with no vertical speed...
LANDED_SPEED_M_S = 0.15
LANDED_TIME_S = 1.0         # ...for this long: touchdown
MAX_LAND_REF_BELOW_M = 0.5  # the land reference stops this far below home (no windup)
LAND_SLOW_ALT_M = 3.0       # above this the descent uses MPC_Z_VEL_MAX_DN, below MPC_LAND_SPEED
ALT_ACC_RAD_M = 0.8         # PX4 NAV_MC_ALT_RAD: vertical acceptance of a waypoint
LAND_ALIGN_M = 0.5          # a landing descends once the reference is this close above the spot
YAW_ACC_DEG_S2 = 60.0       # yaw acceleration of the reference
YAW_ACC_RAD_S2 = math.radians(YAW_ACC_DEG_S2)
YAW_TO_WAYPOINT_MIN_M = 1.0 # a waypoint with yaw NaN this far away or more is faced
BATTERY_DEBOUNCE_S = 2.0    # a battery level must stay below a threshold this long
MAX_DT_S = 0.1              # a paused or jumping clock counts as this much time at most
RTL_BELOW_FENCE_M = 1.0     # RTL altitude stays this far under GF_MAX_VER_DIST
SPEED_MARGIN = 0.9          # the reference flies at most 0.9 MPC_XY_VEL_MAX: tracking overshoot
                            # (a few %) keeps the vehicle itself under the limit (seed 000: 4 m/s)

READY_TEXT = "Ready for takeoff!"   # PX4 commander's words when the prearm checks first pass

# MAVLink numbers the navigator reads from mission items (common.xml)
CMD_WAYPOINT, CMD_LOITER_UNLIM, CMD_LOITER_TIME, CMD_RTL, CMD_LAND, CMD_TAKEOFF = 16, 17, 19, 20, 21, 22
CMD_DO_JUMP, CMD_DO_CHANGE_SPEED, CMD_DO_LAND_START, CMD_DO_SET_CAM_TRIGG_DIST = 177, 178, 189, 206
CMD_LOITER_TURNS, CMD_LOITER_TO_ALT, CMD_DELAY = 18, 31, 93
CMD_DO_SET_SERVO, CMD_DO_SET_ROI_LOCATION, CMD_DO_SET_ROI_NONE, CMD_DO_SET_ROI = 183, 195, 197, 201
CMD_IMAGE_START_CAPTURE, CMD_IMAGE_STOP_CAPTURE = 2000, 2001
ROI_MODE_NONE, ROI_MODE_LOCATION = 0, 3       # MAV_ROI of the deprecated DO_SET_ROI's param1
DO_COMMANDS = (CMD_DO_CHANGE_SPEED, CMD_DO_JUMP, CMD_DO_LAND_START, CMD_DO_SET_CAM_TRIGG_DIST, CMD_DO_SET_SERVO,
               CMD_DO_SET_ROI_LOCATION, CMD_DO_SET_ROI_NONE, CMD_DO_SET_ROI, CMD_IMAGE_START_CAPTURE,
               CMD_IMAGE_STOP_CAPTURE)
FRAME_GLOBAL, FRAME_LOCAL_NED, FRAME_GLOBAL_REL, FRAME_GLOBAL_INT, FRAME_GLOBAL_REL_INT = 0, 1, 3, 5, 6
AMSL_FRAMES = {FRAME_GLOBAL, FRAME_GLOBAL_INT}
POSITION_COMMANDS = (CMD_WAYPOINT, CMD_LOITER_UNLIM, CMD_LOITER_TIME, CMD_LAND, CMD_TAKEOFF, CMD_LOITER_TURNS,
                     CMD_LOITER_TO_ALT)
ROI_MIN_M = 1.0             # closer to the region of interest than this, the heading is kept
CAPTURE_MIN_INTERVAL_S = 0.1   # a camera takes at most 10 photos/s (and a CAMERA_TRIGGER each)
# MISSION_CURRENT.mission_state (MAVLink MISSION_STATE) and mission_mode
MS_NO_MISSION, MS_NOT_STARTED, MS_ACTIVE, MS_PAUSED, MS_COMPLETE = 1, 2, 3, 4, 5
MISSION_MODE_IN_MISSION, MISSION_MODE_SUSPENDED = 1, 2
# MAV_LANDED_STATE
LANDED_ON_GROUND, LANDED_IN_AIR, LANDED_TAKEOFF, LANDED_LANDING = 1, 2, 3, 4


class NavState(Enum):
    IDLE = "idle"               # on the ground (armed or not)
    TAKEOFF = "takeoff"         # AUTO.TAKEOFF
    LOITER = "loiter"           # AUTO.LOITER (PX4 "Hold")
    HOLD = "loiter"             # alias of LOITER (the first commander's name)
    MISSION = "mission"         # AUTO.MISSION
    RTL = "rtl"                 # AUTO.RTL
    LAND = "land"               # AUTO.LAND
    POSCTL = "posctl"           # POSCTL: without sticks it holds position, like LOITER
    ALTCTL = "altctl"           # ALTCTL: a programmed attitude held, altitude held (seed 001 sec. 6.2)


# NAV_DLL_ACT and GF_ACTION values (PX4 numbering) -> what the failsafe does
DLL_ACTIONS = {0: None, 1: NavState.LOITER, 2: NavState.RTL, 3: NavState.LAND}
GF_ACTIONS = {0: None, 1: "warn", 2: NavState.LOITER, 3: NavState.RTL}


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


def _finite(x) -> bool:
    return x is not None and math.isfinite(x)


class Commander:
    """Modes, missions and failsafes.

    Parameters
    ----------
    params : Params
        Read by ``navigate`` and the commands (MPC_*, NAV_ACC_RAD, RTL_RETURN_ALT, COM_DL_LOSS_T,
        BAT_*, GF_*, ...), never by the per-tick ``update``.
    notify : callable(severity, text)
        STATUSTEXT to the ground (MAV_SEVERITY numbers).
    missions : MissionService or None
        The mission in force (`mission`, `current`, `set_current`, `item_reached`, and the
        `mission_state`/`mission_mode` attributes the navigator keeps); None: no missions.
    attitude_capable : callable() -> bool
        Whether the controller in force can hold a programmed attitude (a gain table with
        attitude6 entries); attitude hold is refused otherwise.
    controller_problem : callable() -> str or None
        Why the controller cannot fly (no gain table), a prearm failure; None when it can.
    """

    MAX_HOLD_TILT_RAD = math.radians(30.0)

    def __init__(self, params, notify: Callable[[int, str], None], missions=None,
                 attitude_capable: Callable[[], bool] = lambda: False,
                 controller_problem: Callable[[], str | None] = lambda: None):
        self.params = params
        self.attitude_capable = attitude_capable
        self.controller_problem = controller_problem
        self.attitude_sp: tuple[float, float, float] = (0.0, 0.0, 0.0)
        self.notify = notify          # (MAV_SEVERITY, text) -> STATUSTEXT
        self.missions = missions
        self.armed = False
        self.nav = NavState.IDLE
        # the mode chosen on the ground (PX4 keeps it): LOITER, POSCTL or MISSION, shown while IDLE
        self.ground_mode = NavState.LOITER
        self.home_ned: tuple[float, float, float] | None = None
        self.target_ned = (0.0, 0.0, 0.0)
        self.yaw_sp = 0.0
        self.tracker = PathTracker()
        self.yaw = YawTracker()
        self.est: StateEstimate | None = None
        self.landed = True
        self.failsafe: str | None = None
        self._ready_said = False
        self._landed_for_s = 0.0
        self._last_us: int | None = None          # estimate time of the last update (tick)
        self._nav_us: int | None = None           # ... and of the last navigate
        self._landing = False             # in the descent of LAND, RTL or a mission NAV_LAND
        self._land_ne = (0.0, 0.0)
        self._cruise_m_s: float | None = None       # DO_CHANGE_SPEED; None: MPC_XY_VEL_MAX
        self._rtl_phase = ""              # "climb", "return", "land"
        self._rtl_alt_d = 0.0
        self._rtl_mission_seq: int | None = None    # RTL started by a mission item
        # mission executor
        self._item = None                 # the MissionItem being flown
        self._item_phase = ""             # "climb" (pre-mission take-off), "fly", "hold", "land", "loiter"
        self._hold_until_us = 0
        self._yaw_wanted = False
        self._jumps: dict[int, int] = {}  # DO_JUMP seq -> jumps made
        self._reached_us: int | None = None   # tick of the last MISSION_ITEM_REACHED
        # camera trigger by distance (DO_SET_CAM_TRIGG_DIST): photos taken so far and when
        self.trigger_dist_m = 0.0
        self.camera_triggers: list[int] = []      # time_us of each photo; services send CAMERA_TRIGGER
        self._last_photo_ned: tuple[float, float, float] | None = None
        # camera by time (IMAGE_START_CAPTURE): period, photos left (None: until stopped), next one
        self._capture_period_us: int | None = None
        self._captures_left: int | None = None
        self._next_capture_us = 0
        self._roi_ned: tuple[float, float, float] | None = None   # DO_SET_ROI_LOCATION: faced while flying
        # failsafes
        self._last_gcs_us: int | None = None
        self._gcs_link_up = False         # two GCS heartbeats within COM_DL_LOSS_T were seen
        self._link_lost = False
        self._battery = -1.0
        self._battery_low_since: int | None = None
        self._battery_crit_since: int | None = None
        self._battery_level = 0           # 0 ok, 1 low acted on, 2 critical acted on
        self._fence_breached = False
        if missions is not None:
            missions.on_mission_changed = self._on_mission_changed
            missions.on_current_set = self._on_current_set
            self._set_mission_state(MS_NOT_STARTED)
        # what the reference flies within (parameters, cruise speed, landing): refreshed by navigate
        self._lim = self._limits()
        self._yaw_rate_max_rad_s = math.radians(params.get("MC_YAWRATE_MAX"))

    # ------------------------------------------------------------------ views
    @property
    def mode(self) -> NavState:
        """The flight mode a GCS sees: the navigation state, or on the ground the chosen mode."""
        return self.ground_mode if self.nav is NavState.IDLE else self.nav

    @property
    def flying(self) -> bool:
        return self.armed and self.nav is not NavState.IDLE

    @property
    def home_geodetic(self) -> tuple[float, float, float] | None:
        """Home (lat deg, lon deg, alt m AMSL); before arming, where the vehicle stands."""
        est = self.est
        if est is None or est.origin is None:
            return None
        home = self.home_ned if self.home_ned is not None else est.pos_ned_m
        return ned_to_geodetic(*home, est.origin)

    def landed_state(self) -> int:
        """MAV_LANDED_STATE: 1 on ground, 2 in air, 3 taking off, 4 landing."""
        if not self.flying:
            return LANDED_ON_GROUND
        if self._landing and math.hypot(self._land_ne[0] - self.tracker.pre_pos[0],
                                        self._land_ne[1] - self.tracker.pre_pos[1]) < LAND_ALIGN_M:
            return LANDED_LANDING           # descending (moving over the spot counts as in air)
        if self.nav is NavState.TAKEOFF or (self.nav is NavState.MISSION and (
                self._item_phase == "climb" or (self._item is not None and self._item.command == CMD_TAKEOFF))):
            return LANDED_TAKEOFF
        return LANDED_IN_AIR

    # ------------------------------------------------------------------ commands
    def prearm_failure(self) -> str | None:
        est = self.est
        if est is None or not est.valid:
            return "Preflight Fail: estimator not ready (no attitude or position yet)"
        if est.origin is None:
            return "Preflight Fail: no GPS fix, home not set"
        if 0.0 <= self._battery < self.params.get("BAT_LOW_THR"):
            return f"Preflight Fail: battery low ({self._battery * 100:.0f} %)"
        return self.controller_problem()

    def arm(self, force: bool = False) -> CommandResult:
        if self.armed:
            return CommandResult(Outcome.ACCEPTED, "already armed")
        if not force:
            why = self.prearm_failure()
            if why is None and self.ground_mode is NavState.MISSION:   # PX4: the mode must be able to run
                m = self.missions
                why = "Arming denied: no mission" if m is None or not m.mission else self.mission_infeasible()
            if why:
                self.notify(3, why)
                return CommandResult(Outcome.DENIED, why)
        est = self.est
        self.armed = True
        self.nav = NavState.IDLE
        self.landed = True
        pos = est.pos_ned_m if est is not None else (0.0, 0.0, 0.0)
        self.home_ned = pos
        self.target_ned = pos
        self.yaw_sp = est.euler_rad[2] if est is not None else 0.0
        self.tracker.reset(pos)
        self.yaw.reset(self.yaw_sp)
        self._cruise_m_s = None
        self._landing = False
        self.failsafe = None
        self._battery_level = 0
        self._fence_breached = False
        self.notify(6, "Armed")
        if self.ground_mode is NavState.MISSION:        # PX4: arming in AUTO.MISSION starts it
            self.ground_mode = NavState.LOITER
            started = self.mission_start()
            if started.outcome is not Outcome.ACCEPTED:
                self.notify(4, started.reason or "Mission start failed")
        return CommandResult(Outcome.ACCEPTED)

    def disarm(self, force: bool = False) -> CommandResult:
        if not self.armed:
            return CommandResult(Outcome.ACCEPTED, "already disarmed")
        if not force and not self.landed:
            why = "Disarming denied: not landed"
            self.notify(4, why)
            return CommandResult(Outcome.DENIED, why)
        self._leave_mission()
        self.ground_mode = NavState.POSCTL if self.nav is NavState.POSCTL else NavState.LOITER
        self.set_trigger_distance(0.0)
        self.stop_capture()
        self._roi_ned = None
        self.armed = False
        self.nav = NavState.IDLE
        self.landed = True
        self._landing = False
        self.notify(6, "Disarmed")
        return CommandResult(Outcome.ACCEPTED)

    def takeoff(self, altitude_m: float | None = None) -> CommandResult:
        """Climb to ``altitude_m`` above home (None/NaN: MIS_TAKEOFF_ALT) and loiter there."""
        if not self.armed:
            return CommandResult(Outcome.DENIED, "Takeoff denied: disarmed")
        alt = self.params.get("MIS_TAKEOFF_ALT") if not _finite(altitude_m) else altitude_m
        if not 0.5 <= alt <= 1000.0:
            return CommandResult(Outcome.DENIED, f"Takeoff denied: altitude {alt:g} m outside 0.5..1000 m")
        self._leave_mission()
        self._landing = False
        start = self._lift_off()
        self.target_ned = (start[0], start[1], self.home_ned[2] - alt)
        self.nav = NavState.TAKEOFF
        self.notify(6, f"Takeoff to {alt:.1f} m")
        return CommandResult(Outcome.ACCEPTED)

    def land(self) -> CommandResult:
        if not self.armed:
            return CommandResult(Outcome.DENIED, "Land denied: disarmed")
        if self.nav is NavState.IDLE:
            return CommandResult(Outcome.ACCEPTED, "already landed")
        self._leave_mission()
        self._start_landing(self._stop_point()[:2])
        self.nav = NavState.LAND
        self.notify(6, "Landing")
        return CommandResult(Outcome.ACCEPTED)

    def hold(self, nav: NavState = NavState.LOITER) -> CommandResult:
        """AUTO.LOITER (or POSCTL) at the point where the reference can stop."""
        if not self.armed or self.nav is NavState.IDLE:
            self.ground_mode = nav                  # PX4 takes the mode on the ground and keeps it
            return CommandResult(Outcome.ACCEPTED, "on ground")
        self._leave_mission()
        self._landing = False
        self.target_ned = self._stop_point()
        self.nav = nav
        return CommandResult(Outcome.ACCEPTED)

    def attitude_hold(self, roll_rad: float, pitch_rad: float, yaw_rad: float) -> CommandResult:
        """Hold a programmed attitude at the present altitude (seed 001 sec. 6.2, "referencias
        programaveis" of the attitude): the horizontal position is not held, as in PX4's ALTCTL."""
        if not self.flying:
            return CommandResult(Outcome.DENIED, "attitude hold denied: not flying")
        if not all(_finite(v) for v in (roll_rad, pitch_rad, yaw_rad)):
            return CommandResult(Outcome.DENIED, "attitude hold denied: angles must be finite")
        if max(abs(roll_rad), abs(pitch_rad)) > self.MAX_HOLD_TILT_RAD:
            return CommandResult(Outcome.DENIED, "attitude hold denied: tilt above 30 deg")
        if not self.attitude_capable():
            return CommandResult(Outcome.DENIED, "attitude hold denied: no attitude6 gain entries")
        if self.nav is not NavState.ALTCTL:
            self._leave_mission()
            self._landing = False
            self.target_ned = self._stop_point()
        self.attitude_sp = (float(roll_rad), float(pitch_rad), math.remainder(float(yaw_rad), 2 * math.pi))
        self.nav = NavState.ALTCTL
        return CommandResult(Outcome.ACCEPTED)

    def rtl(self) -> CommandResult:
        if not self.flying:
            return CommandResult(Outcome.DENIED, "RTL denied: not flying")
        self._leave_mission()
        self._start_rtl()
        self.notify(6, "Returning to launch")
        return CommandResult(Outcome.ACCEPTED)

    def mission_infeasible(self) -> str | None:
        """Why the stored mission must not be flown, or None (PX4's FeasibilityChecker, the checks
        that matter here): the first position item within MIS_DIST_1WP of the vehicle (a swapped
        lat/lon lands thousands of km away), no item below home (the ground is there), and none
        outside a geofence whose action would break the mission off."""
        m, est = self.missions, self.est
        if m is None or not m.mission or est is None or est.origin is None:
            return None               # no position yet: checked again at the start
        here = est.pos_ned_m
        home_d = self.home_ned[2] if self.home_ned is not None else here[2]
        home_alt_amsl = est.origin[2] - home_d
        max_1wp = self.params.get("MIS_DIST_1WP")
        # a fence that would break the mission off (GF_ACTION hold or return) must not be crossed
        acting = GF_ACTIONS.get(int(self._param_or_zero("GF_ACTION"))) in (NavState.LOITER, NavState.RTL)
        fence_hor = self._param_or_zero("GF_MAX_HOR_DIST") if acting else 0.0
        fence_ver = self._param_or_zero("GF_MAX_VER_DIST") if acting else 0.0
        home_ne = self.home_ned[:2] if self.home_ned is not None else here[:2]
        first = True
        for it in m.mission:
            if it.command not in POSITION_COMMANDS:
                continue
            if it.frame == FRAME_LOCAL_NED:
                n, e, d = self._item_ned(it)
                height = home_d - d
            else:
                height = (it.z - home_alt_amsl if it.frame in AMSL_FRAMES else it.z) if _finite(it.z) else 0.0
                n, e = home_ne
                if _finite(it.x) and _finite(it.y) and (it.x, it.y) != (0.0, 0.0):
                    n, e, _ = geodetic_to_ned(it.x, it.y, 0.0, est.origin)
            if it.command != CMD_LAND and height < 0.0:
                return f"Mission rejected: item {it.seq} is {-height:.1f} m below home"
            if fence_hor > 0 and math.hypot(n - home_ne[0], e - home_ne[1]) > fence_hor:
                return f"Mission rejected: geofence violation for item {it.seq} ({fence_hor:g} m from home)"
            if fence_ver > 0 and height > fence_ver:
                return f"Mission rejected: geofence violation for item {it.seq} ({fence_ver:g} m above home)"
            if first and it.frame != FRAME_LOCAL_NED and _finite(it.x) and _finite(it.y) \
                    and (it.x, it.y) != (0.0, 0.0):
                first = False
                dist = math.hypot(n - here[0], e - here[1])      # n, e: this item, from above
                # on the ground only: a mission resumed far along its path is fine
                if max_1wp > 0 and dist >= max_1wp and not self.flying:
                    return f"Mission rejected: first waypoint too far away: {dist:.0f} m, {max_1wp:.0f} max"
        return None

    def mission_start(self, first_seq: int | None = None) -> CommandResult:
        m = self.missions
        if m is None or not m.mission:
            return CommandResult(Outcome.DENIED, "Mission start denied: no mission")
        why = self.mission_infeasible()
        if why:
            return CommandResult(Outcome.DENIED, why)
        if not self.armed:
            return CommandResult(Outcome.DENIED, "Mission start denied: disarmed")
        if first_seq is not None and _finite(first_seq) and first_seq >= 0:
            if not m.set_current(int(first_seq)):
                return CommandResult(Outcome.DENIED, f"Mission start denied: no item {int(first_seq)}")
        elif getattr(m, "mission_state", None) == MS_COMPLETE:
            m.set_current(0)
            self._jumps = {}
        if not self.flying:
            start = self._lift_off()
            self.nav = NavState.MISSION
            self._set_mission_state(MS_ACTIVE)
            if m.mission[m.current].command != CMD_TAKEOFF:
                alt = self.params.get("MIS_TAKEOFF_ALT")       # PX4 climbs before the first item
                self._item, self._item_phase = None, "climb"
                self.target_ned = (start[0], start[1], self.home_ned[2] - alt)
                self.notify(6, f"Mission: climb to {alt:.1f} m")
                return CommandResult(Outcome.ACCEPTED)
        else:
            self._landing = False
            self.nav = NavState.MISSION
            self._set_mission_state(MS_ACTIVE)
        self.notify(6, f"Mission started at item {m.current}")
        self._enter_item(m.current)
        return CommandResult(Outcome.ACCEPTED)

    def set_mode(self, nav: NavState) -> CommandResult:
        """DO_SET_MODE: LOITER, MISSION, RTL, LAND, TAKEOFF or POSCTL."""
        if nav is NavState.LOITER or nav is NavState.POSCTL:
            return self.hold(nav)
        if nav is NavState.MISSION:
            if not self.armed:                      # PX4: AUTO.MISSION on the ground, flown at arming
                m = self.missions
                if m is None or not m.mission:
                    why = "Mission mode denied: no mission"
                    self.notify(4, why)
                    return CommandResult(Outcome.DENIED, why)
                why = self.mission_infeasible()
                if why:
                    self.notify(4, why)
                    return CommandResult(Outcome.DENIED, why)
                self.ground_mode = NavState.MISSION
                return CommandResult(Outcome.ACCEPTED)
            return self.mission_start()
        if nav is NavState.RTL:
            return self.rtl()
        if nav is NavState.LAND:
            return self.land()
        if nav is NavState.TAKEOFF:
            return self.takeoff(None)
        return CommandResult(Outcome.DENIED, f"mode {nav.name} cannot be commanded")

    def set_mission_current(self, seq: int, reset: bool = False) -> CommandResult:
        """DO_SET_MISSION_CURRENT; ``reset`` (its param2) also restarts the DO_JUMP counters."""
        m = self.missions
        if m is None or not _finite(seq) or not m.set_current(int(seq)):
            return CommandResult(Outcome.DENIED, f"Mission item {seq} not in list")
        if reset:
            self._jumps = {}
        if self.nav is not NavState.MISSION and getattr(m, "mission_state", None) == MS_COMPLETE:
            self._set_mission_state(MS_PAUSED)        # a new start goes on from this item
        self._on_current_set(int(seq))
        return CommandResult(Outcome.ACCEPTED)

    def change_speed(self, speed_m_s: float) -> CommandResult:
        """Cruise speed [m/s], at most MPC_XY_VEL_MAX; <= 0 or NaN: back to MPC_XY_VEL_MAX."""
        if not _finite(speed_m_s) or speed_m_s <= 0.0:
            self._cruise_m_s = None
        else:
            self._cruise_m_s = min(speed_m_s, self.params.get("MPC_XY_VEL_MAX"))
        return CommandResult(Outcome.ACCEPTED)

    def reposition(self, lat_deg: float, lon_deg: float, alt_amsl_m: float, yaw_rad: float) -> CommandResult:
        """Fly to a point (NaN fields keep the current target's) and loiter there."""
        est = self.est
        if not self.flying:
            return CommandResult(Outcome.DENIED, "Reposition denied: not flying")
        if est is None or est.origin is None:
            return CommandResult(Outcome.DENIED, "Reposition denied: no global position")
        n, e, d = self._stop_point()
        if _finite(lat_deg) and _finite(lon_deg):
            n, e, _ = geodetic_to_ned(lat_deg, lon_deg, 0.0, est.origin)
        if _finite(alt_amsl_m):
            d = est.origin[2] - alt_amsl_m
        self._leave_mission()
        self._landing = False
        self.target_ned = (n, e, d)
        if _finite(yaw_rad):
            self.yaw_sp = wrap_pi(yaw_rad)
        self.nav = NavState.LOITER
        return CommandResult(Outcome.ACCEPTED)

    # ------------------------------------------------------------------ inputs
    def gcs_heartbeat(self, now_us: int) -> None:
        """A GCS HEARTBEAT arrived (firmware clock)."""
        if self._last_gcs_us is None or now_us > self._last_gcs_us:
            if self._last_gcs_us is not None and now_us - self._last_gcs_us <= \
                    self.params.get("COM_DL_LOSS_T") * 1_000_000:
                self._gcs_link_up = True      # a heartbeat stream, not a one-off: a GCS is connected
            self._last_gcs_us = now_us
        if self._link_lost:
            self._link_lost = False
            self.notify(6, "GCS link regained")
            if self.failsafe == "GCS link lost":
                self.failsafe = None

    def battery(self, remaining_fraction: float) -> None:
        """State of charge 0..1 of the emptiest pack; negative if unknown."""
        self._battery = remaining_fraction if _finite(remaining_fraction) else -1.0

    # ------------------------------------------------------------------ every tick
    def update(self, est: StateEstimate) -> Reference | None:
        """The Reference to track this tick, or None (motors idle): the reference steps toward
        the target every tick, so it stays smooth whatever rate the target changes at."""
        dt = 0.0 if self._last_us is None else (est.time_us - self._last_us) * 1e-6
        dt = min(max(dt, 0.0), MAX_DT_S)      # a paused or jumping clock never yanks the reference
        self._last_us = est.time_us
        self.est = est
        if not self.flying or dt <= 0.0:
            return None
        self._camera_step(est)
        tracker = self.tracker
        tracker.step(self.target_ned, self._lim, dt)
        self.yaw.step(self.yaw_sp, self._yaw_rate_max_rad_s, YAW_ACC_RAD_S2, dt)
        if self.nav is NavState.ALTCTL:
            # the horizontal position is not held: the reference follows the vehicle (and the
            # yaw reference its heading), so any exit (hold, land, a failsafe) brakes from here
            tracker.follow_horizontal(est.pos_ned_m, est.vel_ned_m_s)
            self.target_ned = (est.pos_ned_m[0], est.pos_ned_m[1], self.target_ned[2])
            self.yaw.reset(est.euler_rad[2])
            self.yaw_sp = est.euler_rad[2]
            return Reference(tracker.pos, tracker.vel, tracker.acc, self.attitude_sp[2],
                             0.0, attitude_rad=self.attitude_sp)
        return Reference(tracker.pos, tracker.vel, tracker.acc, self.yaw.yaw, self.yaw.rate)

    # ------------------------------------------------------------------ at the navigator rate
    def navigate(self, est: StateEstimate) -> None:
        """Advance the navigation state: the prearm "Ready" text, take-off done, mission items,
        RTL phases, touchdown and the failsafes; then the limits ``update`` flies within."""
        dt = 0.0 if self._nav_us is None else min(max((est.time_us - self._nav_us) * 1e-6, 0.0), MAX_DT_S)
        self._nav_us = est.time_us
        self.est = est
        if not self._ready_said and not self.armed and self.prearm_failure() is None:
            self._ready_said = True
            self.notify(6, READY_TEXT)      # PX4 says so once; launchers wait for it
        if self.flying:
            self._check_failsafes(est)
            if self.nav is NavState.MISSION:
                self._mission_step(est)
            elif self.nav is NavState.RTL:
                self._rtl_step(est)
            if self._landing and self.flying:
                self._land_step(est, dt)
            if self.nav is NavState.TAKEOFF and self.tracker.arrived(self.target_ned):
                # a take-off from POSCTL on the ground ends in POSCTL, else in AUTO.LOITER
                self.nav = NavState.POSCTL if self.ground_mode is NavState.POSCTL else NavState.LOITER
                self.notify(6, "Takeoff complete, holding")
        # after the decisions: a parameter change, DO_CHANGE_SPEED or a landing's slower
        # descent is flown from the next tick
        self._lim = self._limits()
        self._yaw_rate_max_rad_s = math.radians(self.params.get("MC_YAWRATE_MAX"))

    # ------------------------------------------------------------------ internals: motion
    def _limits(self) -> PathLimits:
        p = self.params.get
        vmax = p("MPC_XY_VEL_MAX") * SPEED_MARGIN
        cruise = vmax if self._cruise_m_s is None else min(self._cruise_m_s, vmax)
        down = p("MPC_Z_VEL_MAX_DN")
        if self._landing and self.home_ned is not None and \
                self.home_ned[2] - self.tracker.pre_pos[2] < LAND_SLOW_ALT_M:
            down = p("MPC_LAND_SPEED")
        return PathLimits(cruise, p("MPC_Z_VEL_MAX_UP"), down, p("MPC_ACC_HOR"), vmax)

    def _stop_point(self):
        return self.tracker.stopping_point(self.params.get("MPC_ACC_HOR"))

    def _lift_off(self):
        """From the ground: the reference starts where the vehicle is. Returns that point."""
        est = self.est
        if self.nav is NavState.IDLE:
            start = est.pos_ned_m if est is not None else self.home_ned
            self.tracker.reset(start)
            self.yaw.reset(est.euler_rad[2] if est is not None else self.yaw_sp)
            self.yaw_sp = self.yaw.yaw
            self.landed = False
            return start
        return self.tracker.pre_pos

    def _start_landing(self, ne) -> None:
        self._landing = True
        self._landed_for_s = 0.0
        self._land_ne = (ne[0], ne[1])
        self._land_target()

    def _land_target(self) -> bool:
        """Move over the landing spot at this height, then descend; True once over it."""
        n, e = self._land_ne
        pre = self.tracker.pre_pos
        over = math.hypot(n - pre[0], e - pre[1]) < LAND_ALIGN_M
        self.target_ned = (n, e, self.home_ned[2] + MAX_LAND_REF_BELOW_M if over else pre[2])
        return over

    def _land_step(self, est: StateEstimate, dt: float) -> None:
        """The landing target; at touchdown (LANDED_TIME_S on the ground) disarm."""
        over = self._land_target()
        height = self.home_ned[2] - est.pos_ned_m[2]
        if over and height < LANDED_ALT_M and abs(est.vel_ned_m_s[2]) < LANDED_SPEED_M_S:
            self._landed_for_s += dt
        else:
            self._landed_for_s = 0.0
        if self._landed_for_s < LANDED_TIME_S:
            return
        self.landed = True
        self.notify(6, "Landing detected")
        if self.nav is NavState.MISSION and self._item is not None:
            self._reach(self._item.seq)
            self._finish_mission(loiter=False)
        elif self.nav is NavState.RTL and self._rtl_mission_seq is not None:
            self._reach(self._rtl_mission_seq)
            self._rtl_mission_seq = None
        self.disarm()

    # ------------------------------------------------------------------ internals: RTL
    def _start_rtl(self) -> None:
        est = self.est
        hd = self.home_ned[2]
        height = hd - (est.pos_ned_m[2] if est is not None else self.tracker.pre_pos[2])
        alt = self.params.get("RTL_RETURN_ALT")
        fence_v = self._param_or_zero("GF_MAX_VER_DIST")
        if fence_v > 0.0:
            alt = min(alt, fence_v - RTL_BELOW_FENCE_M)
        self._rtl_alt_d = hd - max(height, alt)
        self._landing = False
        self._rtl_phase = "climb"
        n, e, _ = self._stop_point()
        self.target_ned = (n, e, self._rtl_alt_d)
        self.nav = NavState.RTL

    def _rtl_step(self, est: StateEstimate) -> None:
        hn, he, hd = self.home_ned
        if self._rtl_phase == "climb":
            if self.tracker.pre_distance(self.target_ned) < 0.05 and \
                    abs(est.pos_ned_m[2] - self._rtl_alt_d) < ALT_ACC_RAD_M:
                self._rtl_phase = "return"
                self.target_ned = (hn, he, self._rtl_alt_d)
        elif self._rtl_phase == "return":
            self.target_ned = (hn, he, self._rtl_alt_d)
            if self.tracker.pre_distance(self.target_ned) < 0.05 and \
                    math.hypot(est.pos_ned_m[0] - hn, est.pos_ned_m[1] - he) < self.params.get("NAV_ACC_RAD"):
                self._rtl_phase = "land"
                self._start_landing((hn, he))
                self.notify(6, "RTL: landing at home")

    def _camera_step(self, est: StateEstimate) -> None:
        """A photo every trigger_dist_m of flown (3-D) distance, as PX4's camera_trigger in distance
        mode; and every capture period while an IMAGE_START_CAPTURE runs."""
        if self._capture_period_us is not None and est.time_us >= self._next_capture_us:
            self.camera_triggers.append(est.time_us)
            self._next_capture_us = est.time_us + self._capture_period_us
            if self._captures_left is not None:
                self._captures_left -= 1
                if self._captures_left <= 0:
                    self._capture_period_us = None
        if self.trigger_dist_m <= 0.0:
            return
        if self._last_photo_ned is None or math.dist(est.pos_ned_m, self._last_photo_ned) >= self.trigger_dist_m:
            self._last_photo_ned = est.pos_ned_m
            self.camera_triggers.append(est.time_us)

    def start_capture(self, interval_s: float, count: float) -> CommandResult:
        """IMAGE_START_CAPTURE: ``count`` photos (0: until stopped) ``interval_s`` apart, the first
        now; one photo when count is 1 or there is no interval."""
        if not (_finite(interval_s) and (interval_s == 0.0 or interval_s >= CAPTURE_MIN_INTERVAL_S)
                and _finite(count) and count >= 0):
            return CommandResult(Outcome.DENIED, f"Image capture denied: interval {interval_s} s "
                                                 f"(0 or >= {CAPTURE_MIN_INTERVAL_S:g}), count {count}")
        if count == 1 or interval_s <= 0.0:
            self.camera_triggers.append(self._last_us or 0)
            return CommandResult(Outcome.ACCEPTED)
        self._capture_period_us = round(interval_s * 1e6)
        self._captures_left = int(count) or None
        self._next_capture_us = self._last_us or 0        # the first at the next tick
        return CommandResult(Outcome.ACCEPTED)

    def stop_capture(self) -> CommandResult:
        self._capture_period_us = None
        return CommandResult(Outcome.ACCEPTED)

    def set_trigger_distance(self, dist_m: float) -> None:
        """0 stops; a positive distance takes the first photo now, like PX4."""
        self.trigger_dist_m = dist_m if _finite(dist_m) and dist_m > 0.0 else 0.0
        self._last_photo_ned = None

    def land_start(self) -> CommandResult:
        """DO_LAND_START: fly the mission from its DO_LAND_START marker (PX4); denied without one."""
        m = self.missions
        items = m.mission if m is not None else ()
        seq = next((it.seq for it in items if it.command == CMD_DO_LAND_START), None)
        if seq is None:
            return CommandResult(Outcome.DENIED, "Land start denied: no DO_LAND_START in the mission")
        if not self.flying:
            return CommandResult(Outcome.DENIED, "Land start denied: not flying")
        return self.mission_start(seq)

    # ------------------------------------------------------------------ internals: missions
    def _set_mission_state(self, state: int) -> None:
        m = self.missions
        if m is None:
            return
        if hasattr(m, "mission_state"):
            m.mission_state = state
        if hasattr(m, "mission_mode"):
            m.mission_mode = MISSION_MODE_IN_MISSION if self.nav is NavState.MISSION else MISSION_MODE_SUSPENDED

    def _leave_mission(self) -> None:
        """Any mode change away from MISSION pauses a started mission."""
        self._rtl_mission_seq = None
        if self.nav is NavState.MISSION:
            self.nav = NavState.LOITER
            self._item, self._item_phase = None, ""
            if getattr(self.missions, "mission_state", None) == MS_ACTIVE:
                self._set_mission_state(MS_PAUSED)
            else:
                self._set_mission_state(getattr(self.missions, "mission_state", MS_NOT_STARTED))

    def _on_mission_changed(self, mission) -> None:
        self._jumps = {}
        self._roi_ned = None              # the old mission's region of interest is not the new one's
        why = self.mission_infeasible() if mission else None
        if why:
            self.notify(2, why)       # PX4 checks on upload too, and says so at once
        if self.nav is NavState.MISSION:
            if mission and why:
                self.hold()
            elif mission:
                self._enter_item(self.missions.current)
            else:
                self.hold()
                self.notify(4, "Mission cleared: holding")

    def _on_current_set(self, seq: int) -> None:
        if self.nav is not NavState.MISSION and getattr(self.missions, "mission_state", None) == MS_COMPLETE:
            self._set_mission_state(MS_PAUSED)
        if self.nav is NavState.MISSION and self._item_phase != "climb":
            self._enter_item(seq)

    def _reach(self, seq: int) -> None:
        """MISSION_ITEM_REACHED(seq). The mission service announces one item per tick, so the
        executor reaches at most one item per tick (a DO_ item after a waypoint waits one tick)."""
        self.missions.item_reached(seq)
        self._reached_us = self._last_us

    def _item_ned(self, it):
        """An item's position in the NED frame; missing coordinates keep the current target's."""
        est = self.est
        n, e, d = self.tracker.pre_pos
        x, y, z = it.x, it.y, it.z
        if it.frame == FRAME_LOCAL_NED:
            return (x if _finite(x) else n, y if _finite(y) else e, z if _finite(z) else d)
        origin = est.origin if est is not None else None
        if origin is not None and _finite(x) and _finite(y) and (x, y) != (0.0, 0.0):
            n, e, _ = geodetic_to_ned(x, y, 0.0, origin)
        if _finite(z):
            if it.frame in AMSL_FRAMES:
                d = (origin[2] if origin is not None else 0.0) - z
            else:
                d = self.home_ned[2] - z
        return n, e, d

    def _enter_item(self, seq: int) -> None:
        """Make ``seq`` the item flown; DO_ items run at once. Ends the mission past the last item."""
        m = self.missions
        items = m.mission
        for _ in range(2 * len(items) + 2):          # a DO_JUMP loop without NAV items stops here
            if not 0 <= seq < len(items):
                self._finish_mission(loiter=True)
                return
            m.set_current(seq)
            it = items[seq]
            if it.command in DO_COMMANDS and self._reached_us == self._last_us:
                self._item, self._item_phase = it, "next"        # run it at the next tick
                return
            if it.command == CMD_DO_CHANGE_SPEED:
                speed = it.params[1]
                if _finite(speed) and speed > 0:
                    self.change_speed(speed)
                elif _finite(speed) and speed == -2:
                    self.change_speed(math.nan)
                self._reach(seq)
                seq += 1
                continue
            if it.command == CMD_DO_SET_CAM_TRIGG_DIST:
                self.set_trigger_distance(it.params[0])
                self._reach(seq)
                seq += 1
                continue
            if it.command == CMD_DO_LAND_START:       # a marker: nothing to do when flown through
                self._reach(seq)
                seq += 1
                continue
            if it.command in (CMD_DO_SET_ROI_LOCATION, CMD_DO_SET_ROI_NONE, CMD_DO_SET_ROI):
                located = it.command == CMD_DO_SET_ROI_LOCATION or (
                    it.command == CMD_DO_SET_ROI and it.params[0] == ROI_MODE_LOCATION)
                self._roi_ned = self._item_ned(it) if located else None
                self._reach(seq)
                seq += 1
                continue
            if it.command in (CMD_IMAGE_START_CAPTURE, CMD_IMAGE_STOP_CAPTURE):
                if it.command == CMD_IMAGE_START_CAPTURE:
                    self.start_capture(it.params[1], it.params[2])
                else:
                    self.stop_capture()
                self._reach(seq)
                seq += 1
                continue
            if it.command == CMD_DO_SET_SERVO:        # the outputs are the four motors: none to set
                self.notify(6, f"Mission: servo {it.params[0]:g} is no output here, item {seq} skipped")
                self._reach(seq)
                seq += 1
                continue
            if it.command == CMD_DO_JUMP:
                target, repeat = it.params[0], it.params[1]
                done = self._jumps.get(seq, 0)
                if _finite(target) and (not _finite(repeat) or repeat < 0 or done < repeat):
                    self._jumps[seq] = done + 1
                    seq = int(target)
                    continue
                self._reach(seq)
                seq += 1
                continue
            break
        else:
            self.notify(4, "Mission: DO_JUMP loop without a position, holding")
            self.hold()
            return
        self._item, self._item_phase = it, "fly"
        self._yaw_wanted = False
        if it.command == CMD_DELAY:                   # hold where we are for param1 s
            self._item_phase = "hold"
            self._hold_until_us = (self._last_us or 0) + round(max(it.params[0], 0.0) * 1e6)
            return
        if it.command == CMD_RTL:
            self.nav = NavState.LOITER          # leave MISSION for RTL (PX4 shows AUTO.RTL)
            self._set_mission_state(MS_COMPLETE)
            self._item = None
            self._start_rtl()
            self._rtl_mission_seq = it.seq
            self.notify(6, "Mission: returning to launch")
            return
        n, e, d = self._item_ned(it)
        if it.command == CMD_TAKEOFF:
            pn, pe, _ = self.tracker.pre_pos
            n, e = pn, pe                        # PX4 climbs straight up
            if d > self.tracker.pre_pos[2]:      # already above the item's altitude
                d = self.tracker.pre_pos[2]
        if it.command == CMD_LAND:
            self._item_phase = "land"
            self._start_landing((n, e))
            return
        if self._roi_ned is not None:
            pass                                     # the region of interest decides the heading
        elif it.command == CMD_WAYPOINT and _finite(it.params[3]):
            self.yaw_sp = wrap_pi(math.radians(it.params[3]))
            self._yaw_wanted = True
        elif it.command == CMD_WAYPOINT:
            # yaw NaN (MAVSDK's and QGC's default): face the waypoint, as PX4 does (MPC_YAW_MODE 0);
            # a short hop keeps the heading (a bearing over a metre or less is noise)
            pn, pe, _ = self.target_ned
            if math.hypot(n - pn, e - pe) > YAW_TO_WAYPOINT_MIN_M:
                self.yaw_sp = math.atan2(e - pe, n - pn)
        self.target_ned = (n, e, d)

    def _item_reached(self, est: StateEstimate) -> bool:
        it = self._item
        radius = it.params[1] if it.command == CMD_WAYPOINT and _finite(it.params[1]) and it.params[1] > 0 \
            else self.params.get("NAV_ACC_RAD")
        t = self.target_ned
        pos = est.pos_ned_m
        if self.tracker.pre_distance(t) > min(radius, 0.5):
            return False
        if math.hypot(pos[0] - t[0], pos[1] - t[1]) > radius or abs(pos[2] - t[2]) > ALT_ACC_RAD_M:
            return False
        return not self._yaw_wanted or self.yaw.arrived(self.yaw_sp, math.radians(12.0))   # PX4 MIS_YAW_ERR

    def _mission_step(self, est: StateEstimate) -> None:
        if self._reached_us is not None and self._reached_us == self._last_us:
            return                            # a command reached an item this tick: one per tick
        m = self.missions
        roi = self._roi_ned
        if roi is not None:                   # face the region of interest (PX4: ROI yaw)
            dn, de = roi[0] - est.pos_ned_m[0], roi[1] - est.pos_ned_m[1]
            if math.hypot(dn, de) > ROI_MIN_M:
                self.yaw_sp = math.atan2(de, dn)
        if self._item_phase == "climb":
            if self.tracker.arrived(self.target_ned, tol_m=0.3, tol_vel_m_s=0.3):
                self._enter_item(m.current)
            return
        it = self._item
        if self._item_phase == "next":
            self._enter_item(it.seq)
            return
        if it is None or self._item_phase in ("land", "loiter"):
            return
        if self._item_phase == "fly":
            if not self._item_reached(est):
                return
            if it.command == CMD_LOITER_UNLIM:
                self._item_phase = "loiter"          # stays on this item until told otherwise
                return
            hold_s = it.params[0] if it.command in (CMD_WAYPOINT, CMD_LOITER_TIME) and _finite(it.params[0]) \
                else 0.0
            self._hold_until_us = est.time_us + round(max(hold_s, 0.0) * 1e6)
            self._item_phase = "hold"
        if self._item_phase == "hold" and est.time_us >= self._hold_until_us:
            self._reach(it.seq)
            self._enter_item(it.seq + 1)

    def _finish_mission(self, loiter: bool) -> None:
        self._roi_ned = None
        self._set_mission_state(MS_COMPLETE)
        self._item, self._item_phase = None, ""
        if loiter:
            self.nav = NavState.LOITER
            self.target_ned = self._stop_point()
            self._set_mission_state(MS_COMPLETE)
            self.notify(6, "Mission finished, loitering")

    # ------------------------------------------------------------------ internals: failsafes
    def _param_or_zero(self, name: str) -> float:
        try:
            return float(self.params.get(name))
        except (KeyError, ValueError):
            return 0.0

    def _act(self, why: str, action: NavState | str | None) -> None:
        """A failsafe whose action is a parameter: a mode, "warn" (STATUSTEXT only) or None (off)."""
        if action is None:
            return
        if action == "warn":
            self.notify(4, f"Failsafe: {why} (warning only)")
        elif action is NavState.LOITER:
            self.failsafe = why
            self.hold()
            self.notify(2, f"Failsafe: {why}, holding")
        else:
            self._trigger(why, action)

    def _trigger(self, why: str, action: NavState, severity: int = 2) -> None:
        self.failsafe = why
        if action is NavState.LAND:
            if self.nav is not NavState.LAND:
                self._leave_mission()
                self._start_landing(self._stop_point()[:2])
                self.nav = NavState.LAND
            self.notify(severity, f"Failsafe: {why}, landing")
        else:
            if self.nav not in (NavState.RTL, NavState.LAND):
                self._leave_mission()
                self._start_rtl()
            self.notify(severity, f"Failsafe: {why}, returning to launch")

    def _check_failsafes(self, est: StateEstimate) -> None:
        p = self.params.get
        now = est.time_us
        # GCS link loss
        if self._gcs_link_up and not self._link_lost and \
                now - self._last_gcs_us > p("COM_DL_LOSS_T") * 1_000_000:
            self._link_lost = True
            self._act("GCS link lost", DLL_ACTIONS.get(int(p("NAV_DLL_ACT"))))
        # battery (debounced)
        b = self._battery
        crit = 0.0 <= b < p("BAT_CRIT_THR")
        low = 0.0 <= b < p("BAT_LOW_THR")
        self._battery_crit_since = (self._battery_crit_since if self._battery_crit_since is not None else now) \
            if crit else None
        self._battery_low_since = (self._battery_low_since if self._battery_low_since is not None else now) \
            if low else None
        debounce = BATTERY_DEBOUNCE_S * 1_000_000
        if crit and self._battery_level < 2 and now - self._battery_crit_since >= debounce:
            self._battery_level = 2
            self._trigger(f"battery critical ({b * 100:.0f} %)", NavState.LAND, severity=1)
        elif low and self._battery_level < 1 and now - self._battery_low_since >= debounce:
            self._battery_level = 1
            self._trigger(f"battery low ({b * 100:.0f} %)", NavState.RTL)
        # geofence: distance and height from home
        gh, gv = self._param_or_zero("GF_MAX_HOR_DIST"), self._param_or_zero("GF_MAX_VER_DIST")
        hn, he, hd = self.home_ned
        n, e, d = est.pos_ned_m
        out = (gh > 0.0 and math.hypot(n - hn, e - he) > gh) or (gv > 0.0 and hd - d > gv)
        if out and not self._fence_breached:
            self._fence_breached = True
            self._act("geofence breached", GF_ACTIONS.get(int(p("GF_ACTION"))))
        elif not out:
            self._fence_breached = False
