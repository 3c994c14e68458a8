"""Mission files: read QGC WPL 110, QGroundControl .plan and polylines into a Mission.

    QGC WPL 110   gcs_tools.mission_wpl (also writes it)
    .plan         gcs_tools.mission_plan (also writes it)
    polyline      GeoJSON LineString or CSV of points (gcs_tools.polyline): NAV_TAKEOFF,
                  one NAV_WAYPOINT per point, NAV_RETURN_TO_LAUNCH, altitudes above home.

The format is read from the content, never from the file name. The Mission and its checks
are gcs_tools.mission_model's.
"""
from __future__ import annotations

import json
import math
import re
from pathlib import Path

from quadsitl_common import mission_items as mi

from .file_limits import MISSION_FILE_MAX_BYTES, read_bytes_limited

from .mission_model import (Mission, MissionFileError, check_coordinates, check_number, command_name, make_item,
                            validate_mission)
from .mission_plan import read_plan
from .mission_wpl import read_wpl

__all__ = ["check_flown", "detect_format", "read_mission", "where_in_file"]


def detect_format(text: str) -> str:
    """``"wpl"``, ``"plan"``, ``"geojson"`` or ``"csv"`` from a file's text (not its name)."""
    body = text.lstrip("\ufeff \t\r\n")
    if body.startswith("QGC WPL"):
        return "wpl"
    if body.startswith("{") or body.startswith("["):
        try:
            doc = json.loads(body)
        except ValueError:
            return "json"                   # not valid JSON: reported by read_mission
        # any QGC file (fileType Plan, GeoFence, ...) is read as a plan, which names a wrong fileType
        return "plan" if isinstance(doc, dict) and "fileType" in doc else "geojson"
    return "csv"


def read_mission(path, *, alt_m: float | None = None) -> Mission:
    """Read a QGC WPL 110, QGroundControl .plan, GeoJSON or CSV polyline file as a Mission.

    Parameters
    ----------
    path : str or Path
        The file; its format is read from its content.
    alt_m : float, optional
        Altitude above home [m] of polyline points that carry none (required then);
        ignored by WPL and .plan files, whose items have their own.

    Raises
    ------
    MissionFileError
        Naming the file, line or item, field and problem; nothing is returned partially.
    """
    path = Path(path)
    try:
        raw = read_bytes_limited(path, MISSION_FILE_MAX_BYTES, "mission file",
                                 lambda reason: MissionFileError(path, None, None, reason))
    except OSError as exc:
        raise MissionFileError(path, None, None, f"cannot read: {exc.strerror or exc}") from exc
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise MissionFileError(path, None, None, f"not a text file (byte {exc.start} is not UTF-8)") from exc
    if not text.strip():
        raise MissionFileError(path, None, None, "the file is empty")
    kind = detect_format(text)
    if kind == "wpl":
        mission, where = read_wpl(path, text)
    elif kind in ("plan", "json"):
        mission, where = read_plan(path, text)
    else:
        mission, where = _read_polyline(path, alt_m)
    validate_mission(mission, path, where)
    check_flown(mission, path, where)
    return mission


def check_flown(mission: Mission, source="mission", where=None) -> None:
    """Refuse, in one error, every item whose command the firmware does not fly.

    Files written for ArduPilot (Mission Planner's WPL) mix commands flown here with ones that
    are not (DO_SET_RELAY, CONDITION_DELAY, NAV_SPLINE_WAYPOINT...). The vehicle would refuse
    the first of them mid-upload with MAV_MISSION_UNSUPPORTED; naming them all before anything
    is sent lets the user fix the file in one pass. The list is the navigator's own table.
    """
    from firmware_py.navigation.mission_commands import COMMANDS   # what the navigator flies
    where = where or (lambda i: f"item {i}")
    bad = [(i, it.command) for i, it in enumerate(mission.items) if it.command not in COMMANDS]
    if not bad:
        return
    listed = "; ".join(f"{_place(where(i))}: {cmd} ({command_name(cmd)})" for i, cmd in bad)
    n = len(bad)
    raise MissionFileError(source, None, "command", f"{n} item{'s' if n > 1 else ''} with a command "
                           f"this firmware does not fly: {listed}")


def _place(w) -> str:
    return f"line {w}" if isinstance(w, int) else str(w)


def _read_polyline(path: Path, alt_m: float | None):
    """Take-off, one waypoint per point, RTL. A point's own altitude is AMSL (RFC 7946 for GeoJSON,
    and the planner reads it the same way), flown in the GLOBAL_INT frame; a point without one
    flies ``alt_m`` above home (GLOBAL_RELATIVE_ALT_INT)."""
    from gcs_tools.polyline import PolylineError, read_polyline   # written alongside; CSV/GeoJSON parsing
    try:
        points = read_polyline(path)
    except PolylineError as exc:
        raise _rewrap(path, str(exc)) from None
    if not points:
        raise MissionFileError(path, None, None, "no points")
    if alt_m is not None:
        check_number(alt_m, "--alt", None, "altitude", allow_nan=False)

    def alt_of(k, pt):
        a = pt.alt_m if pt.alt_m is not None else alt_m
        if a is None:
            raise MissionFileError(path, f"point {k}", "altitude", "not in the file: give one (--alt M)")
        return a

    nan = math.nan
    alts = [alt_of(k, pt) for k, pt in enumerate(points)]
    frames = [mi.FRAME_GLOBAL_RELATIVE_ALT_INT if pt.alt_m is None else mi.FRAME_GLOBAL_INT
              for pt in points]
    first = points[0]
    items = [make_item(0, mi.CMD_NAV_TAKEOFF, first.lat_deg, first.lon_deg, alts[0], (0, 0, 0, nan),
                       frame=frames[0])]
    for k, (pt, a, frame) in enumerate(zip(points, alts, frames)):
        check_coordinates(pt.lat_deg, pt.lon_deg, a, frame, path, f"point {k}")
        # yaw NaN: keep the heading mode (QGC writes the same), acceptance radius 0: NAV_ACC_RAD
        items.append(make_item(k + 1, mi.CMD_NAV_WAYPOINT, pt.lat_deg, pt.lon_deg, a, (0, 0, 0, nan),
                               frame=frame))
    items.append(make_item(len(items), mi.CMD_NAV_RETURN_TO_LAUNCH, 0, 0, 0, frame=mi.FRAME_MISSION))
    n = len(points)

    def where(i):
        return "take-off at point 0" if i == 0 else (f"point {i - 1}" if i <= n else "return to launch")
    return Mission(items, None), where


def _rewrap(path: Path, text: str) -> MissionFileError:
    """A PolylineError's ``file:line: field: problem`` text as a MissionFileError."""
    rest, where = text, None
    if text.startswith(str(path)):
        rest = text[len(str(path)):]
        m = re.match(r":(\d+): ", rest)
        if m:
            where, rest = int(m.group(1)), rest[m.end():]
        else:
            rest = rest.removeprefix(":").strip()
    return MissionFileError(path, where, None, rest)


def where_in_file(path, seq: int) -> str | None:
    """Where the vehicle's item ``seq`` (as uploaded from ``path``) is in the file, for messages:
    the WPL line (its seq column is seq + 1: line 0 is home), the .plan item, the polyline point."""
    path = Path(path)
    try:
        text = read_bytes_limited(path, MISSION_FILE_MAX_BYTES, "mission file",
                                  lambda reason: MissionFileError(path, None, None, reason)
                                  ).decode("utf-8-sig", errors="replace")
        kind = detect_format(text)
    except (OSError, MissionFileError):
        return None
    if kind == "wpl":
        for number, line in enumerate(text.splitlines(), start=1):
            fields = line.split("\t") if "\t" in line else line.split()
            if number > 1 and fields and fields[0].strip() == str(seq + 1):
                return f"{path.name}:{number}"
        return None
    if kind == "plan":
        return f"{path.name}: mission.items[{seq}]"
    return f"{path.name}: point {seq - 1}" if seq >= 1 else f"{path.name}: take-off at point 0"
