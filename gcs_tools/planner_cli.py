"""``quadsitl plan``: a bike-path inspection mission written as .plan and .waypoints, with a summary.

    quadsitl plan PATH --alt 10 --overlap 0.7 [--speed M_S] [--out BASENAME]

The geometry, the limits and the mission are gcs_tools.planner's (its doc says what is assumed).
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from .mission_model import MissionFileError, validate_mission
from .mission_plan import write_plan
from .mission_wpl import write_wpl
from .planner import GOPRO_HERO8_LINEAR, Camera, InspectionPlan, PlanError, build_mission, plan_inspection, shipped_path
from .polyline import PolylineError, read_polyline

__all__ = ["register", "summary"]


def summary(plan: InspectionPlan) -> str:
    """The one-screen text the ``plan`` subcommand prints."""
    g, c = plan.geometry, plan.camera
    lines = [
        f"path        {len(plan.points)} vertices, {len(plan.legs)} legs, {plan.path_length_m:.0f} m"
        f" (legs {min(d for d, _ in plan.legs):.0f}-{max(d for d, _ in plan.legs):.0f} m)",
        f"home        {plan.home[0]:.7f}, {plan.home[1]:.7f}, "
        + (f"{plan.home[2]:g} m" if plan.home_alt_known else "altitude unknown (0 m in the files)")
        + f"; height {g.height_m:g} m above "
        + ("the path (follows its altitudes)" if plan.waypoint_alts_m[0] != g.height_m
           or len(set(plan.waypoint_alts_m)) > 1 else "home"),
        f"camera      {c.name}, HFOV {c.hfov_deg:g} x VFOV {c.vfov_deg:.1f} deg, shutter 1/{1 / c.shutter_s:.0f} s",
        f"footprint   {g.across_m:.2f} m across x {g.along_m:.2f} m along; {g.gsd_m * 1e3:.1f} mm per pixel",
        f"trigger     every {g.trigger_distance_m:.2f} m ({g.overlap:.0%} forward overlap): {plan.photo_count} photos",
        f"speed       {plan.speed_m_s:.2f} m/s, {plan.speed_reason}",
    ]
    for v, r in plan.limit.bounds:
        lines.append(f"  limit     {v:6.2f} m/s  {r}")
    lines.append(f"time        {plan.flight_time_s / 60:.1f} min estimated (take-off {plan.time_takeoff_s:.0f} s, "
                 f"path {plan.time_path_s:.0f} s, return and land {plan.time_return_s:.0f} s)")
    lines += [f"warning     {w}" for w in plan.warnings]
    return "\n".join(lines)


def register(sub) -> None:
    """Add ``plan`` to the ``quadsitl`` subcommands."""
    p = sub.add_parser("plan", help="plan a bike-path inspection mission (.plan and .waypoints)",
                       description="Plan a camera inspection of a path (GeoJSON LineString or lat,lon CSV): "
                                   "footprint, trigger distance and speed from the camera (seed 000 sec. 5.1.2), "
                                   "written as BASENAME.plan (QGroundControl) and BASENAME.waypoints (QGC WPL 110).")
    p.add_argument("path", help="the path: GeoJSON or CSV (lat,lon[,alt]); 'sample' for the shipped bike path")
    p.add_argument("--alt", type=float, default=10.0, help="flight height above home, m (default 10)")
    p.add_argument("--overlap", type=float, default=0.7, help="forward overlap of consecutive photos, 0..1 (default 0.7)")
    p.add_argument("--speed", type=float, default=None, help="ground speed, m/s (default: the fastest allowed)")
    p.add_argument("--out", default=None, help="output BASENAME (default: the path's file name without suffix)")
    p.add_argument("--home", default=None, metavar="LAT,LON[,ALT]",
                   help="home position (default: the first path point; ALT AMSL, m); "
                        "write --home=-15.79,-47.88 when LAT is negative")
    cam = p.add_argument_group("camera (defaults: GoPro HERO8, Linear photo; see `pydoc gcs_tools.planner`)")
    d = GOPRO_HERO8_LINEAR
    cam.add_argument("--hfov", type=float, default=d.hfov_deg, help=f"horizontal field of view, deg (default {d.hfov_deg:g})")
    cam.add_argument("--image-size", default=f"{d.width_px}x{d.height_px}", metavar="WxH",
                     help=f"photo size in pixels (default {d.width_px}x{d.height_px})")
    cam.add_argument("--shutter", type=float, default=1 / d.shutter_s, metavar="1/S",
                     help=f"shutter speed as the denominator, 1/S s (default {1 / d.shutter_s:.0f})")
    cam.add_argument("--photo-interval", type=float, default=d.min_interval_s,
                     help=f"shortest time between photos, s (default {d.min_interval_s:g})")
    p.set_defaults(func=run)


def _fail(message: str) -> int:
    print(f"quadsitl plan: error: {message}", file=sys.stderr)
    return 1


def run(args: argparse.Namespace) -> int:
    path = shipped_path() if args.path == "sample" else Path(args.path)
    try:
        camera = _camera_from_args(args)
        home = _parse_home(args.home) if args.home else None
        points = read_polyline(path)
        plan = plan_inspection(points, args.alt, args.overlap, speed_m_s=args.speed, home=home, camera=camera)
    except (PolylineError, PlanError) as exc:
        return _fail(str(exc))
    base = Path(args.out) if args.out else Path(path.stem)
    plan_file, wpl_file = base.with_name(base.name + ".plan"), base.with_name(base.name + ".waypoints")
    try:
        mission = build_mission(plan)
        validate_mission(mission)
    except MissionFileError as exc:
        return _fail(f"the mission is not valid: {exc}")
    for target, write in ((plan_file, lambda f: write_plan(f, mission, hover_speed_m_s=plan.speed_m_s,
                                                           cruise_speed_m_s=plan.speed_m_s)),
                          (wpl_file, lambda f: write_wpl(f, mission))):
        # (QGC estimates the flight time from the .plan's speeds: they are the planned one)
        try:
            write(target)
        except OSError as exc:
            return _fail(f"cannot write {target}: {exc.strerror or exc}")
    print(summary(plan))
    print(f"mission     {len(mission.items)} items -> {plan_file}, {wpl_file}")
    return 0


def _camera_from_args(args) -> Camera:
    try:
        w, h = (int(v) for v in args.image_size.lower().split("x"))
    except ValueError:
        raise PlanError(f"--image-size {args.image_size!r}: expected WIDTHxHEIGHT in pixels, e.g. 4000x3000") from None
    if w <= 0 or h <= 0:
        raise PlanError(f"--image-size {args.image_size!r}: both sides must be positive")
    if not (0 < args.hfov < 180):
        raise PlanError(f"--hfov {args.hfov:g}: a rectilinear lens has a field of view in (0, 180) deg")
    if not (math.isfinite(args.shutter) and args.shutter > 0):
        raise PlanError(f"--shutter {args.shutter:g}: give the denominator S of 1/S s, e.g. 2000")
    if not (math.isfinite(args.photo_interval) and args.photo_interval > 0):
        raise PlanError(f"--photo-interval {args.photo_interval:g}: must be a positive number of seconds")
    name = GOPRO_HERO8_LINEAR.name if (args.hfov, w, h) == (GOPRO_HERO8_LINEAR.hfov_deg, GOPRO_HERO8_LINEAR.width_px,
                                                            GOPRO_HERO8_LINEAR.height_px) else f"camera {w}x{h}"
    return Camera(name, args.hfov, max(w, h), min(w, h), 1 / args.shutter, args.photo_interval)


def _parse_home(text: str) -> tuple[float, float, float]:
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise PlanError(f"--home {text!r}: expected LAT,LON[,ALT] in degrees and metres") from None
    if len(values) not in (2, 3) or not all(math.isfinite(v) for v in values):
        raise PlanError(f"--home {text!r}: expected LAT,LON[,ALT] in degrees and metres")
    if not (-90 <= values[0] <= 90 and -180 <= values[1] <= 180):
        raise PlanError(f"--home {text!r}: latitude or longitude out of range")
    return (values[0], values[1], values[2] if len(values) == 3 else None)
