"""The flight commands a ground station sends, carried out on the commander (PX4's commander and
navigator handling of vehicle_command): take-off, land, hold, attitude hold, the seed's circle,
DO_ORBIT, RTL, go-to (DO_REPOSITION), DO_CHANGE_SPEED, DO_CHANGE_ALTITUDE, CONDITION_YAW,
DO_SET_HOME and DO_LAND_START.

Each function takes the ``Commander`` (``c``) and returns a ``CommandResult``; the commander keeps
the one-line entry points (its API) and the state. A refusal names the argument or the state
(the GCS sends it as a STATUSTEXT); a value PX4 adjusts instead of refusing (a take-off below
MIS_TAKEOFF_ALT, an orbit velocity above the acceleration limit) is adjusted and said.
"""
from __future__ import annotations

import math

from quadsitl_common.geodesy import geodetic_to_ned
from quadsitl_common.rotations import wrap_pi

from .circle import Circle, circle_refusal
from .modes import CommandResult, NavState, Outcome
from .orbit import Orbit, orbit_refusal
from .reference import attitude_refusal
from .trajectory import finite
from .yaw import rate_refusal, yaw_target

MAX_TAKEOFF_M = 1000.0
MIN_CLEARANCE_M = 0.5       # a take-off lower than this above home is raised to MIS_TAKEOFF_ALT
MAX_ALT_ABOVE_HOME_M = 1000.0
MAX_GOTO_M = 10_000.0       # a go-to, an orbit centre or a new home farther than this is a typo, not a flight


def denied(why: str) -> CommandResult:
    return CommandResult(Outcome.DENIED, why)


def takeoff(c, altitude_m: float | None) -> CommandResult:
    """Climb to ``altitude_m`` above home and loiter. None/NaN takes MIS_TAKEOFF_ALT ("Using minimum
    takeoff altitude", info, as PX4's navigator). An altitude below MIN_CLEARANCE_M (below home: an
    AMSL altitude meant relative, as MAVProxy's ``takeoff 5`` sends param7 = 5) is raised to
    MIS_TAKEOFF_ALT and said (critical), as PX4's Takeoff::set_takeoff_position raises it. One
    difference: PX4 raises anything below MIS_TAKEOFF_ALT; here 0.5 m up to it is flown as asked
    (the seed's flights hover at 2 m). Already higher: stay there (PX4)."""
    if not c.armed:
        return denied("Takeoff denied: disarmed")
    min_alt = c.params.get("MIS_TAKEOFF_ALT")
    if not finite(altitude_m):
        alt = min_alt
        c.notify(6, f"Using minimum takeoff altitude: {min_alt:.2f} m")
    elif altitude_m > MAX_TAKEOFF_M:
        return denied(f"Takeoff denied: altitude {altitude_m:g} m above home beyond {MAX_TAKEOFF_M:g} m")
    elif altitude_m < MIN_CLEARANCE_M:
        alt = max(min_alt, MIN_CLEARANCE_M)
        c.notify(2, f"Using minimum takeoff altitude: {alt:.2f} m (asked {altitude_m:.1f} m above home)")
    else:
        alt = altitude_m
    start = c._lift_off()
    target_d = c.home_ned[2] - alt
    if target_d > start[2]:                 # NED: already above the take-off altitude
        target_d = start[2]
        c.notify(2, "Already higher than takeoff altitude")
    c._switch(NavState.TAKEOFF, (start[0], start[1], target_d))
    c.notify(6, f"Takeoff to {c.home_ned[2] - target_d:.1f} m")
    return CommandResult(Outcome.ACCEPTED, f"Takeoff to {c.home_ned[2] - target_d:.1f} m")


def land(c) -> CommandResult:
    if not c.armed:
        return denied("Land denied: disarmed")
    if c.nav is NavState.IDLE:
        return CommandResult(Outcome.ACCEPTED, "already landed")
    c._enter_land()
    c.notify(6, "Landing")
    return CommandResult(Outcome.ACCEPTED)


def hold(c, nav: NavState) -> CommandResult:
    """AUTO.LOITER (or POSCTL) at the point where the reference can stop; FOLLOW: follow.py."""
    if nav is NavState.FOLLOW:
        return c.follow.enter(c)
    if not c.armed or c.nav is NavState.IDLE:
        c.ground_mode = nav                  # PX4 takes the mode on the ground and keeps it
        return CommandResult(Outcome.ACCEPTED, "on ground")
    c._switch(nav, c.ref.stop_point())
    return CommandResult(Outcome.ACCEPTED)


def attitude_hold(c, roll_rad: float, pitch_rad: float, yaw_rad: float) -> CommandResult:
    """A programmed attitude at the present altitude (seed 001 sec. 6.2), as PX4's ALTCTL."""
    why = "not flying" if not c.flying else attitude_refusal(roll_rad, pitch_rad, yaw_rad) or \
        (None if c.attitude_capable() else "the controller cannot hold an attitude")
    if why:
        return denied(f"attitude hold denied: {why}")
    if c.nav is not NavState.ALTCTL:
        c._switch(NavState.ALTCTL, c.ref.stop_point())
    c.ref.attitude_sp = (float(roll_rad), float(pitch_rad), wrap_pi(float(yaw_rad)))
    return CommandResult(Outcome.ACCEPTED)


def circle(c, radius_m: float, period_s: float, rise_m: float) -> CommandResult:
    """ORBIT as seed 000's test circle (with its step) around where the reference holds."""
    why = circle_refusal(c.flying, c.nav, radius_m, period_s, rise_m)
    if why:
        return denied(f"circle: {why}")
    c._circle = Circle.around(c.ref, radius_m, period_s, rise_m)
    c._switch(NavState.ORBIT, c.ref.tracker.pos)
    return CommandResult(Outcome.ACCEPTED)


def orbit(c, radius_m: float, velocity_m_s: float, yaw_behaviour: float,
          lat_deg: float, lon_deg: float, alt_amsl_m: float) -> CommandResult:
    """MAV_CMD_DO_ORBIT as PX4's FlightTaskOrbit (orbit.py): NaN radius, velocity, yaw behaviour
    keep the running orbit's (else PX4's defaults), NaN centre: where the reference holds, NaN
    altitude: the present one. The vehicle flies to the circle first, then around it."""
    est = c.est
    if not c.flying:
        return denied("Orbit denied: take off first")
    # PX4 switches to Orbit from any flying mode (a take-off, a landing or a return included)
    if est is None or est.origin is None:
        return CommandResult(Outcome.TEMPORARILY_REJECTED, "Orbit denied: no global position")
    prev = c._circle if isinstance(c._circle, Orbit) and c.nav is NavState.ORBIT else None
    here = c.ref.stop_point()
    if finite(lat_deg) != finite(lon_deg):
        return denied("Orbit denied: centre needs both latitude and longitude (or neither)")
    centre = geodetic_to_ned(lat_deg, lon_deg, 0.0, est.origin)[:2] if finite(lat_deg) else here[:2]
    down = est.origin[2] - alt_amsl_m if finite(alt_amsl_m) else here[2]
    why = orbit_refusal(radius_m, velocity_m_s, yaw_behaviour, centre, down, here, c.home_ned, MAX_GOTO_M)
    if why:
        return denied(f"Orbit denied: {why}")
    o = Orbit.command(prev, centre, down, radius_m, velocity_m_s, yaw_behaviour, c.ref, c.params)
    c._switch(NavState.ORBIT, c.ref.target_ned)
    c._circle = o
    if o.limited_text:
        c.notify(4, o.limited_text)
    return CommandResult(Outcome.ACCEPTED, o.describe())


def rtl(c) -> CommandResult:
    if not c.flying:
        return denied("RTL denied: not flying")
    c._leave_mission()
    c._start_rtl()
    c.notify(6, "Returning to launch")
    return CommandResult(Outcome.ACCEPTED)


def reposition(c, lat_deg: float, lon_deg: float, alt_amsl_m: float, yaw_rad: float) -> CommandResult:
    """Fly to a point (NaN fields keep the stop point's) and loiter there (PX4: AUTO.LOITER)."""
    est = c.est
    why = "not flying" if not c.flying else "no global position" if est is None or est.origin is None else ""
    if why:
        return denied(f"Reposition denied: {why}")
    target = c.ref.point_at(lat_deg, lon_deg, alt_amsl_m, est.origin)
    why = _target_refusal(c, target)
    if why:
        return denied(f"Reposition denied: {why}")
    c._switch(NavState.LOITER, target, wrap_pi(yaw_rad) if finite(yaw_rad) else None)
    return CommandResult(Outcome.ACCEPTED)


def change_altitude(c, alt_amsl_m: float) -> CommandResult:
    """MAV_CMD_DO_CHANGE_ALTITUDE: hold the horizontal target, fly to ``alt_amsl_m``. In a mission
    (PX4 changes the loiter altitude and leaves MISSION), or orbiting, the vehicle holds."""
    est = c.est
    if not c.flying:
        return denied("Change altitude denied: not flying")
    if est is None or est.origin is None:
        return CommandResult(Outcome.TEMPORARILY_REJECTED, "Change altitude denied: no global position")
    if not finite(alt_amsl_m):
        return denied("Change altitude denied: altitude not set")
    n, e, _ = c.ref.stop_point() if c.nav is not NavState.LOITER else c.ref.target_ned
    target = (n, e, est.origin[2] - alt_amsl_m)
    why = _target_refusal(c, target)
    if why:
        return denied(f"Change altitude denied: {why}")
    c._switch(NavState.LOITER if c.nav is not NavState.POSCTL else NavState.POSCTL, target)
    return CommandResult(Outcome.ACCEPTED, f"Changing altitude to {c.home_ned[2] - target[2]:.1f} m above home")


def condition_yaw(c, angle_deg: float, rate_deg_s: float, direction: float, relative: float) -> CommandResult:
    """MAV_CMD_CONDITION_YAW (yaw.py): turn to an absolute heading or by a relative angle; the
    position target is kept. Rate 0/NaN: MC_YAWRATE_MAX; a rate is capped there."""
    if not c.flying:
        return denied("Yaw denied: not flying")
    if c.nav in (NavState.TAKEOFF, NavState.LAND, NavState.ORBIT, NavState.ALTCTL):
        return denied(f"Yaw denied: not in {c.nav.name}")
    target, why = yaw_target(c.ref.yaw_sp, angle_deg, direction, relative)
    why = why or rate_refusal(rate_deg_s)
    if why:
        return denied(f"Yaw denied: {why}")
    c.ref.face(target)
    return CommandResult(Outcome.ACCEPTED, f"Yaw to {math.degrees(target) % 360:.0f} deg")


def set_home(c, use_current: bool, lat_deg: float, lon_deg: float, alt_amsl_m: float) -> CommandResult:
    """MAV_CMD_DO_SET_HOME: param1 1 the current position, else the given point (NaN altitude:
    the present home's). RTL returns there; a geofence measures from there."""
    est = c.est
    if est is None or est.origin is None:
        return CommandResult(Outcome.TEMPORARILY_REJECTED, "Set home denied: no global position")
    if use_current:
        c.home_ned = tuple(est.pos_ned_m)
    else:
        if not (finite(lat_deg) and finite(lon_deg) and abs(lat_deg) <= 90.0 and abs(lon_deg) <= 180.0):
            return denied(f"Set home denied: {lat_deg}, {lon_deg} is not a position")
        n, e, _ = geodetic_to_ned(lat_deg, lon_deg, 0.0, est.origin)
        home_d = c.home_ned[2] if c.home_ned is not None else est.pos_ned_m[2]
        d = est.origin[2] - alt_amsl_m if finite(alt_amsl_m) else home_d
        if math.hypot(n - est.pos_ned_m[0], e - est.pos_ned_m[1]) > MAX_GOTO_M:
            return denied(f"Set home denied: more than {MAX_GOTO_M / 1000:g} km away")
        c.home_ned = (n, e, d)
    c.home_set = True
    return CommandResult(Outcome.ACCEPTED, "Home position set")


def land_start(c) -> CommandResult:
    """DO_LAND_START: fly the mission from its DO_LAND_START marker (PX4); denied without one."""
    seq = c.mission.land_start_seq()
    why = "no DO_LAND_START in the mission" if seq is None else None if c.flying else "not flying"
    return denied(f"Land start denied: {why}") if why else c.mission_start(seq)


def _target_refusal(c, target_ned) -> str | None:
    """A target far away or deep below home is a typo (an altitude meant relative, a swapped
    coordinate), not a flight: refused rather than flown."""
    n, e, d = c.ref.tracker.pre_pos
    if math.hypot(target_ned[0] - n, target_ned[1] - e) > MAX_GOTO_M:
        return f"target more than {MAX_GOTO_M / 1000:g} km away"
    above_home = c.home_ned[2] - target_ned[2]
    if above_home < 0.0:
        return f"altitude {above_home:.1f} m, below home"
    if above_home > MAX_ALT_ABOVE_HOME_M:
        return f"altitude {above_home:.0f} m above home beyond {MAX_ALT_ABOVE_HOME_M:g} m"
    return None
