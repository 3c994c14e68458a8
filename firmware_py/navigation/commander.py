"""Arming, flight modes and the flight state: PX4's commander, composing the navigation rooms.

It owns the armed state, the navigation state (NavState) and home, answers commands with an
outcome and a reason, and says where the reference flies: ``update(est)`` every tick steps the
reference toward the target (a command sets it at once, flown from the next tick); ``navigate(est)``
at the navigator rate (50 Hz) decides: take-off done, mission items, RTL phases, touchdown, failsafes.

    IDLE --arm/takeoff--> TAKEOFF --> LOITER <--> MISSION / POSCTL / ORBIT (the seed's circle, circle.py,
                                                                          or DO_ORBIT, orbit.py)
                 any flying state --> RTL (climb, return, land) --> IDLE (disarmed)
                 any flying state --> LAND --> IDLE (disarmed)

The rooms (reference, mission, feasibility, preflight, failsafe, rtl, land, camera, circle, orbit)
return decisions and the commander acts on them; it touches no link (a GCS service hands it the
mission). The GCS-facing flight commands (take-off, land, hold, orbit, go-to, altitude, yaw, home)
are carried out in flight_commands.py; the commander keeps their entry points and the state.
"""
from __future__ import annotations

from typing import Callable

from quadsitl_common.geodesy import ned_to_geodetic
from quadsitl_common.px4_sitl import READY_TEXT

from ..messages import Reference, StateEstimate
from .camera import Camera
from . import flight_commands as fc, follow
from .circle import DEFAULT_PERIOD_S, DEFAULT_RADIUS_M, DEFAULT_RISE_M, Circle
from .failsafe import Action, Failsafe, FailsafeMonitor
from .feasibility import mission_infeasible
from .land import Landing, landed_state
from .manual import ManualControl
from .mission import MS_NOT_STARTED, Mission
from .offboard import Offboard
from .modes import CommandResult, NavState, Outcome
from .preflight import prearm_failure
from .orbit import Orbit
from .reference import ReferenceGenerator
from .rtl import ReturnToLaunch
from .trajectory import clamped_dt_s

class Commander:
    """Arming, modes and the flight state. ``params``: read by ``navigate`` and the commands, never
    by ``update``; ``notify(severity, text)``: STATUSTEXT; ``attitude_capable()``: the controller can
    hold a programmed attitude; ``controller_problem()``: why it cannot fly (prearm), or None."""

    def __init__(self, params, notify: Callable[[int, str], None],
                 attitude_capable: Callable[[], bool] = lambda: False,
                 controller_problem: Callable[[], str | None] = lambda: None):
        self.params = params
        self.attitude_capable = attitude_capable
        self.controller_problem = controller_problem
        self.notify = notify          # (MAV_SEVERITY, text) -> STATUSTEXT
        self.armed = False
        self.nav = NavState.IDLE
        # the mode chosen on the ground (PX4 keeps it): LOITER, POSCTL or MISSION, shown while IDLE
        self.ground_mode = NavState.LOITER
        self.home_ned: tuple[float, float, float] | None = None
        self.est: StateEstimate | None = None
        self.landed = True
        self._ready_said = False
        self._last_us: int | None = None          # estimate time of the last update (tick)
        self._nav_us: int | None = None           # ... and of the last navigate
        # the rooms
        self.ref = ReferenceGenerator(params)
        self.mission = Mission()
        self.camera = Camera()
        self.failsafes = FailsafeMonitor()
        self._rtl, self._land, self.follow = ReturnToLaunch(), Landing(), follow.Follow()   # follow: FOLLOW_TARGET
        self.rtl_room = self._rtl           # the GCS mission service hands it the rally points
        self._circle: Circle | Orbit | None = None     # ORBIT's circle: the seed's or DO_ORBIT's
        self.offboard = Offboard(attitude_capable)      # OFFBOARD's setpoints (the GCS hands them over)
        self.home_set = False                     # DO_SET_HOME gave home: arming keeps it (PX4 manual_home)
        self.manual = ManualControl()             # the joystick: sticks, stick arming, RC loss (manual.py)
        self.mission.set_state(MS_NOT_STARTED, in_mission=False)

    # ------------------------------------------------------------------ views
    @property
    def mode(self) -> NavState:
        """The flight mode a GCS sees: the navigation state, or on the ground the chosen mode."""
        return self.ground_mode if self.nav is NavState.IDLE else self.nav

    @property
    def flying(self) -> bool:
        return self.armed and self.nav is not NavState.IDLE

    @property
    def failsafe(self) -> str | None:
        """The failsafe in force (why), None when none."""
        return self.failsafes.reason

    @property
    def camera_triggers(self) -> list[int]:
        """time_us of each photo not yet announced; the GCS services send and clear them."""
        return self.camera.triggers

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
        taking_off = self.nav is NavState.TAKEOFF or (self.nav is NavState.MISSION and self.mission.taking_off())
        return landed_state(self.flying, self._land.descending(self.ref.tracker.pre_pos), taking_off)

    # ------------------------------------------------------------------ commands
    def prearm_failure(self) -> str | None:
        """Why arming would fail now (preflight.py), None when it would pass."""
        return prearm_failure(self.est, self.failsafes.battery_fraction, self.params, self.controller_problem)

    def arm(self, force: bool = False) -> CommandResult:
        if self.armed:
            return CommandResult(Outcome.ACCEPTED, "already armed")
        if not force:
            why = self.prearm_failure()
            if why is None and self.ground_mode is NavState.MISSION:   # PX4: the mode must be able to run
                why = self._mission_refusal("Arming denied: no mission")
            if why:
                self.notify(3, why)
                return CommandResult(Outcome.DENIED, why)
        est = self.est
        self.armed, self.nav, self.landed = True, NavState.IDLE, True
        pos = est.pos_ned_m if est is not None else (0.0, 0.0, 0.0)
        if not self.home_set or self.home_ned is None:
            self.home_ned = pos
        self.ref.reset(pos, est.euler_rad[2] if est is not None else 0.0)
        self._land.stop()
        self.failsafes.rearm()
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
        self.camera.stop()
        self.mission.roi_ned = None
        self.armed, self.nav, self.landed = False, NavState.IDLE, True
        self._land.stop()
        self.notify(6, "Disarmed")
        return CommandResult(Outcome.ACCEPTED)

    def takeoff(self, altitude_m: float | None = None) -> CommandResult:
        """Climb to ``altitude_m`` above home (None/NaN or below it: MIS_TAKEOFF_ALT, as PX4) and loiter."""
        return fc.takeoff(self, altitude_m)

    def land(self) -> CommandResult:
        return fc.land(self)

    def hold(self, nav: NavState = NavState.LOITER) -> CommandResult:
        """AUTO.LOITER (or POSCTL) at the point where the reference can stop."""
        return fc.hold(self, nav)

    def attitude_hold(self, roll_rad: float, pitch_rad: float, yaw_rad: float) -> CommandResult:
        """Hold a programmed attitude at the present altitude (seed 001 sec. 6.2), as PX4's ALTCTL."""
        return fc.attitude_hold(self, roll_rad, pitch_rad, yaw_rad)

    def circle(self, radius_m: float = DEFAULT_RADIUS_M, period_s: float = DEFAULT_PERIOD_S,
               rise_m: float = DEFAULT_RISE_M) -> CommandResult:
        """ORBIT: seed 000's test circle around where the reference holds, until another command (circle.py)."""
        return fc.circle(self, radius_m, period_s, rise_m)

    def orbit(self, radius_m: float, velocity_m_s: float, yaw_behaviour: float,
              lat_deg: float, lon_deg: float, alt_amsl_m: float) -> CommandResult:
        """DO_ORBIT as PX4 (orbit.py): NaN keeps the running orbit's value or takes PX4's default."""
        return fc.orbit(self, radius_m, velocity_m_s, yaw_behaviour, lat_deg, lon_deg, alt_amsl_m)

    def rtl(self) -> CommandResult:
        return fc.rtl(self)

    def mission_infeasible(self) -> str | None:
        """Why the stored mission must not be flown, or None (feasibility.py)."""
        return mission_infeasible(self.mission.items, self.est, self.home_ned, self.ref.tracker.pre_pos,
                                  self.params, self.flying, self.failsafes.fence)

    def _mission_refusal(self, no_mission: str) -> str | None:
        return no_mission if not self.mission.items else self.mission_infeasible()

    def mission_start(self, first_seq: int | None = None) -> CommandResult:
        """MISSION_START: from ``first_seq`` or where the mission stands (mission.py)."""
        why = self.mission.start(first_seq, self, self._last_us)
        return CommandResult(Outcome.DENIED, why) if why else CommandResult(Outcome.ACCEPTED)

    def set_mode(self, nav: NavState) -> CommandResult:
        """DO_SET_MODE: LOITER, MISSION, RTL, LAND, TAKEOFF or POSCTL."""
        if nav is NavState.ALTCTL:                          # by stick, where the law holds an attitude
            return self.manual.enter_altctl(self, self._last_us or 0)
        if nav in (NavState.LOITER, NavState.POSCTL, NavState.FOLLOW):     # FOLLOW: follow.py
            return self.hold(nav)
        if nav is NavState.MISSION and not self.armed:      # PX4: AUTO.MISSION on the ground, flown at arming
            why = self._mission_refusal("Mission mode denied: no mission")
            if why:
                self.notify(4, why)
                return CommandResult(Outcome.DENIED, why)
            self.ground_mode = NavState.MISSION
            return CommandResult(Outcome.ACCEPTED)
        enter = {NavState.MISSION: self.mission_start, NavState.RTL: self.rtl, NavState.LAND: self.land,
                 NavState.TAKEOFF: self.takeoff, NavState.OFFBOARD: lambda: self.offboard.enter(self)}.get(nav)
        return enter() if enter else CommandResult(Outcome.DENIED, f"mode {nav.name} cannot be commanded")

    def set_mission_current(self, seq: int, reset: bool = False) -> CommandResult:
        """DO_SET_MISSION_CURRENT / MISSION_SET_CURRENT; ``reset``: the DO_JUMP counters too (mission.py)."""
        if not self.mission.select(seq, reset, self, self._last_us):
            return CommandResult(Outcome.DENIED, f"Mission item {seq} not in list")
        return CommandResult(Outcome.ACCEPTED)

    def load_mission(self, items, current_seq: int = 0) -> None:
        """A new mission, validated by the GCS mission service (or read from the store at boot)."""
        self.mission.load(items, current_seq, self, self._last_us)

    def change_speed(self, speed_m_s: float) -> CommandResult:
        """Cruise speed [m/s], at most MPC_XY_VEL_MAX; <= 0 or NaN: back to MPC_XY_VEL_MAX."""
        self.ref.change_speed(speed_m_s)
        return CommandResult(Outcome.ACCEPTED)

    def reposition(self, lat_deg: float, lon_deg: float, alt_amsl_m: float, yaw_rad: float) -> CommandResult:
        """Fly to a point (NaN fields keep the current target's) and loiter there."""
        return fc.reposition(self, lat_deg, lon_deg, alt_amsl_m, yaw_rad)

    def change_altitude(self, alt_amsl_m: float) -> CommandResult:
        """DO_CHANGE_ALTITUDE: the same horizontal target at ``alt_amsl_m``, held in LOITER."""
        return fc.change_altitude(self, alt_amsl_m)

    def condition_yaw(self, angle_deg: float, rate_deg_s: float, direction: float, relative: float) -> CommandResult:
        """CONDITION_YAW (yaw.py): an absolute heading or a relative turn, the position kept."""
        return fc.condition_yaw(self, angle_deg, rate_deg_s, direction, relative)

    def set_home(self, use_current: bool, lat_deg: float, lon_deg: float, alt_amsl_m: float) -> CommandResult:
        """DO_SET_HOME: here (``use_current``) or the point; kept at arming, as PX4's manual home."""
        return fc.set_home(self, use_current, lat_deg, lon_deg, alt_amsl_m)

    def land_start(self) -> CommandResult:
        """DO_LAND_START: fly the mission from its DO_LAND_START marker (PX4); denied without one."""
        return fc.land_start(self)

    # ------------------------------------------------------------------ camera (camera.py)
    def start_capture(self, interval_s: float, count: float) -> CommandResult:
        """IMAGE_START_CAPTURE: ``count`` photos (0: until stopped) ``interval_s`` apart."""
        why = self.camera.start_capture(interval_s, count, self._last_us or 0)
        return CommandResult(Outcome.DENIED, why) if why else CommandResult(Outcome.ACCEPTED)

    def stop_capture(self) -> CommandResult:
        self.camera.stop_capture()
        return CommandResult(Outcome.ACCEPTED)

    def set_trigger_distance(self, dist_m: float) -> None:
        """DO_SET_CAM_TRIGG_DIST: 0 stops; a positive distance takes the first photo now, like PX4."""
        self.camera.set_trigger_distance(dist_m)

    def manual_control(self, sticks, now_us: int) -> None:
        """A valid MANUAL_CONTROL (manual.Sticks, firmware clock): flown at the navigator rate."""
        self.manual.input(self, sticks, now_us)

    def gcs_heartbeat(self, now_us: int) -> None:
        """A GCS HEARTBEAT arrived (firmware clock)."""
        if self.failsafes.heartbeat(now_us, self.params.get("COM_DL_LOSS_T")):
            self.notify(6, "GCS link regained")

    def battery(self, remaining_fraction: float) -> None:
        """State of charge 0..1 of the emptiest pack; negative if unknown."""
        self.failsafes.battery(remaining_fraction)

    # ------------------------------------------------------------------ every tick, at the navigator rate
    def update(self, est: StateEstimate) -> Reference | None:
        """This tick's Reference, a step toward the target (smooth whatever rate it changes at); None: idle."""
        dt, self._last_us, self.est = clamped_dt_s(self._last_us, est.time_us), est.time_us, est
        if not self.flying or dt <= 0.0:
            return None
        self.camera.step(est)
        if self.nav is NavState.ORBIT:
            return self._circle.step(self.ref, est, dt)
        if self.nav is NavState.OFFBOARD:
            return self.offboard.step(self.ref, est, dt)
        return self.ref.step(est, dt, hold_attitude=self.nav is NavState.ALTCTL)

    def navigate(self, est: StateEstimate) -> None:
        """The decisions: "Ready", failsafes, mission items, RTL, touchdown, take-off done; the limits."""
        dt, self._nav_us, self.est = clamped_dt_s(self._nav_us, est.time_us), est.time_us, est
        if not self._ready_said and not self.armed and self.prearm_failure() is None:
            self._ready_said = True
            self.notify(6, READY_TEXT)      # PX4 says so once; launchers wait for it
        self.manual.step(self, est, dt)     # stick arming, RC loss, the sticks in POSCTL / ALTCTL
        if self.flying:
            for failsafe in self.failsafes.check(est, self.params, self.home_ned):
                self._act(failsafe)
            if self.nav is NavState.MISSION:
                self.mission.step(est, self, self._last_us)
            elif self.nav is NavState.RTL:
                self._rtl_step(est)
            elif self.nav is NavState.OFFBOARD:
                self.offboard.watch(self)
            elif self.nav is NavState.FOLLOW:
                self.follow.step(self, est)
            if self._land.active and self.flying:
                self._land_step(est, dt)
            if self.nav is NavState.TAKEOFF and self.ref.tracker.arrived(self.ref.target_ned):
                # a take-off from POSCTL on the ground ends in POSCTL, else in AUTO.LOITER
                self.nav = NavState.POSCTL if self.ground_mode is NavState.POSCTL else NavState.LOITER
                self.notify(6, "Takeoff complete, holding")
        # after the decisions: a parameter change, DO_CHANGE_SPEED or a landing's slower
        # descent is flown from the next tick
        self.ref.refresh_limits(self._land.slow(self.home_ned, self.ref.tracker.pre_pos))

    # ------------------------------------------------------------------ what the mission asks (mission.MissionVehicle)
    @property
    def in_mission(self) -> bool:
        return self.nav is NavState.MISSION

    def begin_mission(self):
        """Into AUTO.MISSION; from the ground, the lift-off point (else None)."""
        start = None if self.flying else self._lift_off()
        if start is None:
            self._land.stop()
        self.nav = NavState.MISSION
        return start

    def mission_rtl(self) -> None:
        self.nav = NavState.LOITER          # leave MISSION for RTL (PX4 shows AUTO.RTL)
        self._start_rtl()

    # ------------------------------------------------------------------ internals: mode switches, landing, RTL, failsafes
    def _lift_off(self):
        """From the ground: the reference starts where the vehicle is. Returns that point."""
        est, ref = self.est, self.ref
        if self.nav is NavState.IDLE:
            start = est.pos_ned_m if est is not None else self.home_ned
            ref.lift_off(start, est.euler_rad[2] if est is not None else ref.yaw_sp)
            self.landed = False
            return start
        return ref.tracker.pre_pos

    def _switch(self, nav: NavState, target_ned, yaw_rad: float | None = None) -> None:
        """Into ``nav`` flying to ``target_ned``: a mission pauses, a landing stops."""
        self._leave_mission()
        self._land.stop()
        self.ref.fly_to(target_ned, yaw_rad)
        self.nav = nav

    def _enter_land(self) -> None:
        """AUTO.LAND where the reference can stop."""
        self._leave_mission()
        self.start_landing(self.ref.stop_point()[:2])
        self.nav = NavState.LAND

    def _leave_mission(self) -> None:
        """Any mode change away from MISSION pauses a started mission."""
        in_mission = self.nav is NavState.MISSION
        if in_mission:
            self.nav = NavState.LOITER
        self.mission.leave(in_mission)

    def start_landing(self, ne) -> None:
        """Land at ``ne`` (north, east [m]) keeping the mode (LAND, RTL, a mission's NAV_LAND)."""
        self._land.start(ne, self.ref, self.home_ned[2])

    def _land_step(self, est: StateEstimate, dt: float) -> None:
        """The landing; at touchdown (LANDED_TIME_S on the ground) disarm."""
        if not self._land.step(est, self.ref, self.home_ned[2], dt):
            return
        self.landed = True
        self.notify(6, "Landing detected")
        self.mission.touchdown(self.nav is NavState.MISSION, self.nav is NavState.RTL, self._last_us)
        self.disarm()

    def _start_rtl(self) -> None:
        self._land.stop()
        self._rtl.start(self.est, self.ref, self.home_ned, self.params)
        self.nav = NavState.RTL

    def _rtl_step(self, est: StateEstimate) -> None:
        if self._rtl.step(est, self.ref, self.home_ned, self.params.get("NAV_ACC_RAD")):
            self.start_landing(self._rtl.dest_ne or self.home_ned[:2])   # home or the rally point
            self.notify(6, f"RTL: landing at {self._rtl.destination}")

    def _act(self, failsafe: Failsafe) -> None:
        """Do what the failsafe monitor decided (hold, return, land or only warn) and say so."""
        if failsafe.action is Action.HOLD:
            self.hold()
        elif failsafe.action is Action.LAND and self.nav is not NavState.LAND:
            self._enter_land()
        elif failsafe.action is Action.RTL and self.nav not in (NavState.RTL, NavState.LAND):
            self._leave_mission()
            self._start_rtl()
        self.notify(4 if failsafe.action is Action.WARN else failsafe.severity, failsafe.text)
