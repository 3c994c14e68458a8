"""The MAV_CMDs of scripted flight beyond missions, read as PX4 reads them and handed to the
commander: DO_ORBIT, DO_CHANGE_ALTITUDE, CONDITION_YAW, DO_SET_HOME, and the camera's
SET_CAMERA_MODE and DO_DIGICAM_CONTROL. ``FlightCommands.table()`` joins VehicleCommands' table.

Frames: COMMAND_LONG carries global coordinates as lat/lon degrees and AMSL altitude (PX4);
COMMAND_INT names its frame, and a frame these commands cannot take (a local one) is DENIED,
said in a STATUSTEXT. NaN is "not set" as MAVSDK sends it; infinities and out-of-range values are
refused with the value named, never flown.
"""
from __future__ import annotations

import math

from quadsitl_common.mavlink_udp import mavlink

from ..navigation.modes import CommandResult, Outcome
from .views import CommanderView, VehicleView

M = mavlink
AMSL_FRAMES = (M.MAV_FRAME_GLOBAL, M.MAV_FRAME_GLOBAL_INT)
RELATIVE_FRAMES = (M.MAV_FRAME_GLOBAL_RELATIVE_ALT, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)
CAMERA_MODES = {0: "image", 1: "video", 2: "image survey"}    # CAMERA_MODE


def _denied(why: str) -> CommandResult:
    return CommandResult(Outcome.DENIED, why)


def _inf(*values) -> bool:
    return any(v is not None and math.isinf(v) for v in values)


class FlightCommands:
    """Orbit, altitude, yaw, home and camera commands: checked and translated, then the commander's."""

    def __init__(self, commander: CommanderView, view: VehicleView):
        self.commander, self.view = commander, view
        self.camera_mode = 0                    # SET_CAMERA_MODE: only photos are taken whatever it is

    def table(self) -> dict:
        return {M.MAV_CMD_DO_ORBIT: self.orbit,
                M.MAV_CMD_DO_CHANGE_ALTITUDE: self.change_altitude,
                M.MAV_CMD_CONDITION_YAW: self.condition_yaw,
                M.MAV_CMD_DO_SET_HOME: self.set_home,
                M.MAV_CMD_SET_CAMERA_MODE: self.set_camera_mode,
                M.MAV_CMD_DO_DIGICAM_CONTROL: self.digicam_control}

    def _amsl(self, alt: float, frame: int | None, what: str) -> tuple[float, str | None]:
        """The altitude AMSL of ``alt`` given in ``frame`` (None: COMMAND_LONG, AMSL as PX4), or why not."""
        if frame is None or frame in AMSL_FRAMES or math.isnan(alt):
            return alt, None
        if frame in RELATIVE_FRAMES:
            home = self.view.home_altitude_amsl()
            if home is None:
                return math.nan, f"{what} denied: home not set"
            return alt + home, None
        return math.nan, f"{what} denied: frame {frame} not supported (a global frame)"

    def orbit(self, c, ls, now) -> CommandResult:
        """DO_ORBIT: param1 radius (sign: direction), param2 velocity, param3 ORBIT_YAW_BEHAVIOUR,
        param5/6 (or x/y) the centre, param7 (or z) its altitude; NaN: as PX4 (navigation/orbit.py)."""
        radius, velocity, yaw_b, _, lat, lon, alt = c.p
        if c.frame is not None and c.frame not in AMSL_FRAMES + RELATIVE_FRAMES:
            return _denied(f"Orbit denied: frame {c.frame} not supported (a global frame)")
        if _inf(lat, lon, alt):
            return _denied("Orbit denied: centre not a number")
        if not (math.isnan(lat) or abs(lat) <= 90.0) or not (math.isnan(lon) or abs(lon) <= 180.0):
            return _denied(f"Orbit denied: centre {lat:g}, {lon:g} not a position")
        # PX4 reads the altitude as AMSL whatever the global frame (FlightTaskOrbit: alt0 - param7),
        # and MAVSDK's do_orbit relies on it: its absolute altitude rides in COMMAND_INT's default
        # frame, GLOBAL_RELATIVE_ALT
        if c.frame is None and lat == 0.0 and lon == 0.0:
            lat = lon = math.nan                # COMMAND_LONG 0, 0: "not set" (a GCS that sends zeros)
        return self.commander.orbit(radius, velocity, yaw_b, lat, lon, alt)

    def change_altitude(self, c, ls, now) -> CommandResult:
        """DO_CHANGE_ALTITUDE: param1 the altitude; its frame is COMMAND_INT's, or param2 in a
        COMMAND_LONG (PX4: 0 = MAV_FRAME_GLOBAL, AMSL; NaN the same)."""
        alt, frame_p = c.p[0], c.p[1]
        frame = c.frame
        if frame is None and not math.isnan(frame_p):
            if _inf(frame_p) or frame_p != int(frame_p):
                return _denied(f"Change altitude denied: param2 {frame_p} is not a MAV_FRAME")
            frame = int(frame_p)
        if _inf(alt) or math.isnan(alt):
            return _denied(f"Change altitude denied: altitude {alt}")
        amsl, why = self._amsl(alt, frame, "Change altitude")
        return _denied(why) if why else self.commander.change_altitude(amsl)

    def condition_yaw(self, c, ls, now) -> CommandResult:
        angle, rate, direction, relative = c.p[:4]
        return self.commander.condition_yaw(angle, rate, direction, relative)

    def set_home(self, c, ls, now) -> CommandResult:
        """DO_SET_HOME: param1 1 the current position; else param5/6 (x/y) and param7 (z)."""
        use_current, lat, lon, alt = c.p[0], c.p[4], c.p[5], c.p[6]
        if use_current not in (0.0, 1.0):
            return _denied(f"Set home denied: param1 {use_current} is neither 0 nor 1")
        if use_current == 1.0:
            return self.commander.set_home(True, math.nan, math.nan, math.nan)
        if c.frame is not None and c.frame not in AMSL_FRAMES + RELATIVE_FRAMES:
            return _denied(f"Set home denied: frame {c.frame} not supported (a global frame)")
        if _inf(alt):
            return _denied(f"Set home denied: altitude {alt}")
        alt, why = self._amsl(alt, c.frame, "Set home")
        return _denied(why) if why else self.commander.set_home(False, lat, lon, alt)

    def set_camera_mode(self, c, ls, now) -> CommandResult:
        """SET_CAMERA_MODE: param2 CAMERA_MODE; photos are what this camera takes in any of them."""
        mode = c.p[1]
        if math.isnan(mode) or mode not in CAMERA_MODES:
            return _denied(f"Camera mode {mode} not 0 (image), 1 (video) or 2 (survey)")
        self.camera_mode = int(mode)
        return CommandResult(Outcome.ACCEPTED, f"Camera mode {CAMERA_MODES[self.camera_mode]}")

    def digicam_control(self, c, ls, now) -> CommandResult:
        """DO_DIGICAM_CONTROL as PX4's camera_trigger: param5 1 shoots one photo (a CAMERA_TRIGGER);
        the other fields (session, zoom, focus) have nothing to move and are accepted."""
        shoot = c.p[4]
        if _inf(shoot):
            return _denied(f"Digicam control: param5 {shoot}")
        if not math.isnan(shoot) and round(shoot) == 1:
            return self.commander.start_capture(0.0, 1.0)
        return CommandResult(Outcome.ACCEPTED)
