"""Bike-path inspection planner: from a path and a height, the camera geometry, the speed, the
trigger distance and a mission that photographs the path.

The task is seed 000 (Ferreira 2020, "Projeto e implementação de Controle SMC-Integral em
Quadrirotor Visando a inspeção de Ciclovias"): ch. 1.1.2 (seed lines ~369-380) motivates flying
a camera over the Distrito Federal's bike paths to find cracks early, for preventive upkeep;
sec. 5.1.2 "Especificação" (lines ~1031-1100) turns the camera into flight limits:

* the reference camera is a GoPro HERO8 (Tabela 5.2, line ~1066): resolution 1080p-4K (video),
  photo shutter 1/2000 s;
* the smallest crack to see is 2 mm wide (first severity level, line ~1075), and at most 100 %
  of its width may be smeared during the exposure, so v_max = 2e-3 m / dt (eq. 5.24) =
  2e-3 / (1/2000) = 4 m/s (eq. 5.25);
* body rates <= 75 deg/s (line ~1043): a gimbal must keep the image still, and the rate is held
  to half of what the gimbals of Tabela 5.1 manage; ch. 6 (line ~1874) restates both limits,
  linear speed <= 4 m/s and angular rate <= 75 deg/s (1.309 rad/s), as the controller spec.

The seed gives neither the field of view nor the photo size, so this module ASSUMES: the
HERO8's "Linear" (rectilinear, distortion-corrected) photo lens with a horizontal field of view
of 86.7 deg and 12 MP photos of 4000 x 3000 px (4:3; the vertical field of view follows from the
aspect ratio), the camera looking straight down with its long side across the path, and at most
one photo each 0.5 s (the HERO8's shortest time-lapse photo interval). Every one of them can be
changed with an option. The ground is taken as flat at the height given (above home).

Geometry (pinhole camera over flat ground, nadir):
    footprint across = 2 h tan(HFOV / 2),  along = 2 h tan(VFOV / 2)
    ground sample distance GSD = across / width_px
    trigger distance d = along (1 - forward overlap)
    speed limit = min(crack / shutter  (eq. 5.24), 4 m/s (ch. 6 spec), d / shortest photo interval)

The mission: NAV_TAKEOFF to the height, DO_CHANGE_SPEED, DO_SET_CAM_TRIGG_DIST d, one
NAV_WAYPOINT per path vertex (yaw = the heading of the leg flown to it, so the image's long side
stays across the path), DO_SET_CAM_TRIGG_DIST 0, NAV_RETURN_TO_LAUNCH. Long straight legs are
NOT split: the camera triggers by distance, not at waypoints, and this vehicle's reference slows
nearly to a stop at every waypoint (firmware_py/navigation/trajectory.py), so extra vertices
would only add stops.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

from pymavlink import mavutil

from firmware_py.navigation.land import LAND_SLOW_ALT_M
from firmware_py.storage.param_table import TABLE
from quadsitl_common.geodesy import EARTH_RADIUS_M

from .polyline import PathPoint

M = mavutil.mavlink

__all__ = ["Camera", "GOPRO_HERO8_LINEAR", "InspectionLimits", "VehicleLimits", "CameraGeometry",
           "camera_geometry", "speed_limit", "SpeedLimit", "PlanError", "InspectionPlan", "plan_inspection",
           "build_mission", "path_legs", "shipped_path"]

MAX_HEIGHT_M = 120.0                # ANAC / most regulators: small drones stay below 120 m


class PlanError(ValueError):
    """A plan that cannot be made as asked; the message says which limit and why."""


# --------------------------------------------------------------------------- inputs

@dataclass(frozen=True)
class Camera:
    """A nadir camera: rectilinear lens, long side across the track."""

    name: str
    hfov_deg: float            # field of view along the image's long side (across the path)
    width_px: int              # long side
    height_px: int             # short side (along the path)
    shutter_s: float           # exposure time of a photo
    min_interval_s: float      # shortest time between two photos

    @property
    def vfov_deg(self) -> float:
        """Field of view along the short side, from the aspect ratio (rectilinear lens)."""
        half = math.atan(math.tan(math.radians(self.hfov_deg) / 2) * self.height_px / self.width_px)
        return math.degrees(2 * half)


# Seed 000 Tabela 5.2: GoPro HERO8, photo shutter 1/2000 s. Assumed (the seed gives none): the
# Linear photo lens, HFOV 86.7 deg, 4000 x 3000 px, 0.5 s between photos (see the module doc).
GOPRO_HERO8_LINEAR = Camera("GoPro HERO8 (Linear photo, 4000x3000)", hfov_deg=86.7,
                            width_px=4000, height_px=3000, shutter_s=1 / 2000, min_interval_s=0.5)


@dataclass(frozen=True)
class InspectionLimits:
    """What the inspection demands of the flight (seed 000 sec. 5.1.2 and ch. 6)."""

    crack_width_m: float = 2e-3        # smallest crack to see, first severity level (line ~1075)
    max_blur_fraction: float = 1.0     # "distorção percentual máxima de 100% da largura" (eq. 5.24)
    max_speed_m_s: float = 4.0         # controller spec, linear speed (ch. 6, line ~1874)
    max_body_rate_deg_s: float = 75.0  # controller spec, angular rate (line ~1043, ~1874)


def _firmware_default(name: str) -> float:
    """A parameter's default in the firmware's one parameter table (what it flies until set)."""
    return next(p.default for p in TABLE if p.name == name)


@dataclass(frozen=True)
class VehicleLimits:
    """The vehicle's flight limits used for the time estimate: this firmware's defaults
    (firmware_py/storage/param_table.py, PX4 names)."""

    acc_m_s2: float = _firmware_default("MPC_ACC_HOR")
    up_vel_m_s: float = _firmware_default("MPC_Z_VEL_MAX_UP")
    down_vel_m_s: float = _firmware_default("MPC_Z_VEL_MAX_DN")
    land_speed_m_s: float = _firmware_default("MPC_LAND_SPEED")     # below land_slow_alt_m
    land_slow_alt_m: float = LAND_SLOW_ALT_M     # the firmware's landing constant (not a parameter)
    yaw_rate_deg_s: float = _firmware_default("MC_YAWRATE_MAX")
    rtl_return_alt_m: float = _firmware_default("RTL_RETURN_ALT")
    xy_vel_max_m_s: float = _firmware_default("MPC_XY_VEL_MAX")


# --------------------------------------------------------------------------- maths

@dataclass(frozen=True)
class CameraGeometry:
    """One photo's ground footprint at a height, and the spacing of photos along the path."""

    height_m: float
    across_m: float            # footprint across the path
    along_m: float             # footprint along the path
    gsd_m: float               # ground sample distance (size of one pixel on the ground)
    overlap: float             # forward overlap between consecutive photos, 0..1
    trigger_distance_m: float  # distance flown between photos


def camera_geometry(camera: Camera, height_m: float, overlap: float) -> CameraGeometry:
    """Footprint, GSD and trigger distance of a nadir ``camera`` at ``height_m`` over flat ground.

    across = 2 h tan(HFOV/2), along = 2 h tan(VFOV/2), GSD = across / width_px,
    trigger distance = along (1 - overlap).
    """
    if not (math.isfinite(height_m) and 0 < height_m <= MAX_HEIGHT_M):
        raise PlanError(f"height {height_m:g} m is outside (0, {MAX_HEIGHT_M:g}] m")
    if not (math.isfinite(overlap) and 0 <= overlap < 1):
        raise PlanError(f"forward overlap {overlap:g} is outside [0, 1): at 1 the camera would never move on")
    across = 2 * height_m * math.tan(math.radians(camera.hfov_deg) / 2)
    along = 2 * height_m * math.tan(math.radians(camera.vfov_deg) / 2)
    return CameraGeometry(height_m, across, along, across / camera.width_px, overlap, along * (1 - overlap))


@dataclass(frozen=True)
class SpeedLimit:
    """The fastest ground speed the inspection allows, and each bound with its reason."""

    speed_m_s: float
    reason: str                                  # the binding bound
    bounds: tuple[tuple[float, str], ...]        # every bound, (m/s, why)


def speed_limit(camera: Camera, geometry: CameraGeometry,
                limits: InspectionLimits = InspectionLimits()) -> SpeedLimit:
    """The largest speed that keeps the photos sharp and the flight inside the seed's spec.

    Motion blur (seed 000 eq. 5.24): during the exposure dt the ground moves v dt, which must
    stay below the allowed smear of the smallest crack: v <= f w / dt (= 2e-3 / (1/2000) =
    4 m/s, eq. 5.25). The controller spec caps the speed at 4 m/s (ch. 6). The camera takes at
    most one photo per min_interval_s, so v <= trigger distance / min_interval_s.
    """
    blur = limits.max_blur_fraction * limits.crack_width_m / camera.shutter_s
    bounds = (
        (blur, f"motion blur: {limits.crack_width_m * 1e3:g} mm crack, "
               f"{limits.max_blur_fraction:.0%} smear at shutter 1/{1 / camera.shutter_s:.0f} s (seed 000 eq. 5.24)"),
        (limits.max_speed_m_s, f"inspection speed spec {limits.max_speed_m_s:g} m/s (seed 000 ch. 6)"),
        (geometry.trigger_distance_m / camera.min_interval_s,
         f"one photo per {camera.min_interval_s:g} s every {geometry.trigger_distance_m:.2f} m"),
    )
    speed, reason = min(bounds, key=lambda b: b[0])
    return SpeedLimit(speed, reason, bounds)


def max_height_for_gsd(camera: Camera, gsd_m: float) -> float:
    """The height at which one pixel covers ``gsd_m`` of ground (inverse of camera_geometry)."""
    return gsd_m * camera.width_px / (2 * math.tan(math.radians(camera.hfov_deg) / 2))


def distance_bearing(a: PathPoint | tuple[float, float], b: PathPoint | tuple[float, float]) -> tuple[float, float]:
    """Great-circle distance [m] and initial bearing [deg, 0 = north, clockwise] from a to b, on the
    sphere of quadsitl_common.geodesy (the radius the plant's GPS and the firmware project with)."""
    lat1, lon1 = _latlon(a)
    lat2, lon2 = _latlon(b)
    p1, p2 = math.radians(lat1), math.radians(lat2)
    dp, dl = p2 - p1, math.radians(lon2 - lon1)
    h = math.sin(dp / 2) ** 2 + math.cos(p1) * math.cos(p2) * math.sin(dl / 2) ** 2
    dist = 2 * EARTH_RADIUS_M * math.asin(min(1.0, math.sqrt(h)))
    bearing = math.degrees(math.atan2(math.sin(dl) * math.cos(p2),
                                      math.cos(p1) * math.sin(p2) - math.sin(p1) * math.cos(p2) * math.cos(dl)))
    return dist, bearing % 360.0


def _latlon(p) -> tuple[float, float]:
    return (p.lat_deg, p.lon_deg) if isinstance(p, PathPoint) else (float(p[0]), float(p[1]))


def path_legs(points: list[PathPoint]) -> list[tuple[float, float]]:
    """(length m, bearing deg) of each leg of the path."""
    return [distance_bearing(a, b) for a, b in zip(points, points[1:])]


def _stop_to_stop_s(length_m: float, speed_m_s: float, acc_m_s2: float) -> float:
    """Time to fly ``length_m`` from rest to rest with a trapezoidal speed profile."""
    if length_m <= 0:
        return 0.0
    if length_m <= speed_m_s ** 2 / acc_m_s2:        # never reaches cruise: triangle
        return 2 * math.sqrt(length_m / acc_m_s2)
    return length_m / speed_m_s + speed_m_s / acc_m_s2


def _turn_deg(a_deg: float, b_deg: float) -> float:
    return abs((b_deg - a_deg + 180.0) % 360.0 - 180.0)


# --------------------------------------------------------------------------- the plan

@dataclass(frozen=True)
class InspectionPlan:
    points: list[PathPoint]
    waypoint_alts_m: list[float]              # per point, relative to home
    home: tuple[float, float, float]          # lat deg, lon deg, alt m AMSL
    camera: Camera
    geometry: CameraGeometry
    limit: SpeedLimit
    speed_m_s: float
    speed_reason: str
    legs: list[tuple[float, float]]           # (length m, bearing deg)
    path_length_m: float
    photo_count: int
    time_takeoff_s: float
    time_path_s: float                        # home -> first vertex -> ... -> last vertex
    time_return_s: float                      # RTL: climb, return, descend and land
    warnings: tuple[str, ...] = field(default=())
    home_alt_known: bool = True               # False: a 2-D path and no --home altitude

    @property
    def flight_time_s(self) -> float:
        return self.time_takeoff_s + self.time_path_s + self.time_return_s


def plan_inspection(points: list[PathPoint], height_m: float, overlap: float, *,
                    speed_m_s: float | None = None, home: tuple[float, float, float] | None = None,
                    camera: Camera = GOPRO_HERO8_LINEAR, limits: InspectionLimits = InspectionLimits(),
                    vehicle: VehicleLimits = VehicleLimits()) -> InspectionPlan:
    """Plan the inspection of ``points`` at ``height_m`` above home with forward ``overlap``.

    ``speed_m_s`` None flies as fast as the limits allow (the seed wants the inspection done
    in the least time, sec. 5.1.2); a speed above the limit raises PlanError with the reason.
    ``home`` (lat, lon, alt AMSL or None) defaults to the first path point (its altitude, or
    0 m, reported as unknown).

    Heights: when every point has an altitude (AMSL, of the path surface) the waypoints keep
    ``height_m`` above the PATH (relative altitude h + alt_i - home alt), so the footprint and
    the GSD stay the same on a slope; otherwise they fly at ``height_m`` above home.
    """
    if len(points) < 2:
        raise PlanError(f"a path needs at least 2 points, got {len(points)}")
    geometry = camera_geometry(camera, height_m, overlap)
    limit = speed_limit(camera, geometry, limits)
    if speed_m_s is None:
        speed, why = limit.speed_m_s, f"the limit: {limit.reason}"
    else:
        if not (math.isfinite(speed_m_s) and speed_m_s > 0):
            raise PlanError(f"speed {speed_m_s:g} m/s must be a positive number")
        over = [(v, r) for v, r in limit.bounds if speed_m_s > v + 1e-9]
        if over:
            v, r = min(over, key=lambda b: b[0])      # the tightest; on a tie the first (blur)
            raise PlanError(f"speed {speed_m_s:g} m/s is above the limit {v:.2f} m/s: {r}")
        speed, why = speed_m_s, "as asked (--speed)"
    if home is not None and home[2] is None:             # --home LAT,LON: the first point's altitude, if any
        home = (home[0], home[1], points[0].alt_m)
    home_alt_known = (home[2] if home is not None else points[0].alt_m) is not None
    if home is not None and home[2] is None:
        home = (home[0], home[1], 0.0)
    if home is None:
        home = (points[0].lat_deg, points[0].lon_deg, points[0].alt_m if points[0].alt_m is not None else 0.0)
    legs = path_legs(points)
    length = sum(d for d, _ in legs)
    warnings = []
    if geometry.gsd_m > limits.crack_width_m:
        warnings.append(f"one pixel covers {geometry.gsd_m * 1e3:.1f} mm: a {limits.crack_width_m * 1e3:g} mm crack "
                        f"spans under one pixel above {max_height_for_gsd(camera, limits.crack_width_m):.1f} m")
    alts = [p.alt_m for p in points if p.alt_m is not None]
    if len(alts) == len(points):
        wp_alts = [height_m + a - home[2] for a in alts]        # follow the path's surface
        if min(wp_alts) <= 0.5:
            raise PlanError(f"at {height_m:g} m above the path a waypoint is {min(wp_alts):.1f} m above home: "
                            f"the path's altitudes are AMSL, so give --home with its altitude")
        if max(wp_alts) > MAX_HEIGHT_M:
            raise PlanError(f"a waypoint would be {max(wp_alts):.0f} m above home: the home altitude "
                            f"{home[2]:g} m and the path's altitudes (AMSL) disagree")
    else:
        wp_alts = [height_m] * len(points)
        if alts and max(alts) - min(alts) > 0.1 * height_m:
            warnings.append(f"only some points have an altitude; the mission flies at a constant {height_m:g} m "
                            f"above home over ground that varies by {max(alts) - min(alts):.1f} m")
    short = [i for i, (d, _) in enumerate(legs) if d < 0.5]
    if short:
        warnings.append(f"legs {', '.join(str(i + 1) for i in short)} are shorter than 0.5 m (repeated vertex?)")

    # Time estimate: stop-and-go at every vertex (the reference slows nearly to rest there), the
    # yaw turning to the next leg's heading while flying it.
    yaw_rate = min(vehicle.yaw_rate_deg_s, limits.max_body_rate_deg_s)
    t_takeoff = _stop_to_stop_s(height_m, vehicle.up_vel_m_s, vehicle.acc_m_s2)
    first_dist, first_bearing = distance_bearing(home, points[0])
    t_path = _stop_to_stop_s(first_dist, speed, vehicle.acc_m_s2)
    heading = first_bearing if first_dist > 0.5 else legs[0][1]
    for d, bearing in legs:
        t_path += max(_stop_to_stop_s(d, speed, vehicle.acc_m_s2), _turn_deg(heading, bearing) / yaw_rate)
        heading = bearing
    rtl_alt = max(height_m, vehicle.rtl_return_alt_m)
    back, _ = distance_bearing(points[-1], home)
    slow = min(vehicle.land_slow_alt_m, rtl_alt)
    t_return = (_stop_to_stop_s(rtl_alt - height_m, vehicle.up_vel_m_s, vehicle.acc_m_s2)
                + _stop_to_stop_s(back, min(speed, vehicle.xy_vel_max_m_s), vehicle.acc_m_s2)
                + (rtl_alt - slow) / vehicle.down_vel_m_s + slow / vehicle.land_speed_m_s)
    photos = int(math.floor(length / geometry.trigger_distance_m)) + 1
    return InspectionPlan(list(points), wp_alts, tuple(home), camera, geometry, limit, speed, why, legs, length, photos,
                          t_takeoff, t_path, t_return, tuple(warnings), home_alt_known)


def build_mission(plan: InspectionPlan):
    """The plan as a :class:`gcs_tools.mission_model.Mission` (relative-altitude frame)."""
    from . import mission_model as mm      # written alongside; imported here so the maths stand alone

    h = plan.geometry.height_m
    home_lat, home_lon, _ = plan.home
    items = []

    def add(command, lat, lon, alt, params):
        items.append(mm.make_item(len(items), command, lat, lon, alt, params=params))

    def add_do(command, params):            # DO_ items carry no position: MAV_FRAME_MISSION, as QGC saves them
        items.append(mm.make_item(len(items), command, 0.0, 0.0, 0.0, params=params, frame=M.MAV_FRAME_MISSION))

    add(M.MAV_CMD_NAV_TAKEOFF, home_lat, home_lon, h, (0.0, 0.0, 0.0, math.nan))
    add_do(M.MAV_CMD_DO_CHANGE_SPEED, (1.0, plan.speed_m_s, -1.0, 0.0))     # 1: ground speed; -1: throttle unchanged
    # param1 distance, param2 shutter integration time (0: camera's own), param3 1: one photo at once
    add_do(M.MAV_CMD_DO_SET_CAM_TRIGG_DIST, (round(plan.geometry.trigger_distance_m, 3), 0.0, 1.0, 0.0))
    first_dist, first_bearing = distance_bearing(plan.home, plan.points[0])
    headings = [first_bearing if first_dist > 0.5 else plan.legs[0][1]] + [b for _, b in plan.legs]
    for point, alt, yaw_deg in zip(plan.points, plan.waypoint_alts_m, headings):
        # param1 hold 0 s, param2 acceptance radius (0: NAV_ACC_RAD), param4 yaw: the leg's heading
        add(M.MAV_CMD_NAV_WAYPOINT, point.lat_deg, point.lon_deg, round(alt, 2), (0.0, 0.0, 0.0, round(yaw_deg, 2)))
    add_do(M.MAV_CMD_DO_SET_CAM_TRIGG_DIST, (0.0, 0.0, 0.0, 0.0))           # 0: stop triggering
    add_do(M.MAV_CMD_NAV_RETURN_TO_LAUNCH, (0.0, 0.0, 0.0, 0.0))
    return mm.Mission(items, plan.home)


# --------------------------------------------------------------------------- shipped data

def shipped_path() -> Path:
    """The sample bike path shipped with the package (Eixo Monumental, Brasília), as a Path."""
    ref = resources.files("gcs_tools") / "data" / "bike_path.geojson"
    return Path(str(ref))
