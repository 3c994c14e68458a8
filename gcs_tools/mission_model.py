"""A mission as the ground tools hold it, the checks an upload needs, and what counts as the
same mission (:func:`diff_missions`, to the precision the wire keeps).

A :class:`Mission` is what a vehicle stores: a list of MISSION_ITEM_INT messages numbered
from 0 (no home item, as PX4 keeps it), plus the planned home the file carried. Every file
reader (gcs_tools.mission_wpl, mission_plan, mission_files) checks every item with the
functions here before it returns, so a caller never uploads half of a bad file.

Units: items carry MAVLink units (x/y degE7 in global frames, metres * 1e4 in LOCAL_NED,
raw in MAV_FRAME_MISSION; z metres as float32). ``Mission.home`` is (lat deg, lon deg,
alt m AMSL) quantised to HOME_POSITION's degE7 and mm; a home at 0 deg, 0 deg in a file
means "none" (what Mission Planner writes when it has no home), and so does writing None.
The frame and command numbers are quadsitl_common.mission_items'.
"""
from __future__ import annotations

import math
import os
import struct
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

from pymavlink.dialects.v20 import common as mavlink

from quadsitl_common import mission_items as mi

M = mavlink

__all__ = ["Mission", "MissionFileError", "atomic_write", "check_coordinates", "check_item_fields",
           "check_number", "command_name", "diff_missions", "frame_name", "item_coordinates", "jump_param1", "make_item",
           "quantise_home", "validate_mission"]

KNOWN_COMMANDS = {v for v, e in M.enums["MAV_CMD"].items() if not e.name.endswith("ENUM_END")}
FLOAT32_MAX = 3.4028234663852886e38
INT32_MAX = 2**31 - 1


class MissionFileError(ValueError):
    """A mission file (or mission) that cannot be flown as written.

    The message names the file, where (``7`` a line of a text file, ``mission.items[3]`` an
    item of a JSON file, ``point 4`` a polyline point), the field and what is wrong, e.g.
    ``mission.waypoints:7: latitude: 95.2 is outside [-90, 90]``.
    """

    def __init__(self, source, where, field_name: str | None, problem: str):
        self.source, self.where, self.field, self.problem = str(source), where, field_name, problem
        head = str(source)
        if isinstance(where, int):
            head += f":{where}"
        elif where:
            head += f": {where}"
        super().__init__(f"{head}: " + (f"{field_name}: " if field_name else "") + problem)


@dataclass
class Mission:
    """Mission items as a vehicle stores them (seq 0..n-1) and the planned home, if any."""
    items: list = field(default_factory=list)
    home: tuple[float, float, float] | None = None     # (lat deg, lon deg, alt m AMSL; NaN: unknown)
    fence: list = field(default_factory=list)          # MISSION_ITEM_INT of MAV_MISSION_TYPE_FENCE
    rally: list = field(default_factory=list)          # MISSION_ITEM_INT of MAV_MISSION_TYPE_RALLY


# ---------------------------------------------------------------------------- items
def f32(value: float) -> float:
    """``value`` as the float32 the wire carries (NaN stays NaN, too large becomes inf)."""
    try:
        return struct.unpack("<f", struct.pack("<f", value))[0]
    except OverflowError:
        return math.copysign(math.inf, value)


def command_name(command: int) -> str:
    e = M.enums["MAV_CMD"].get(command)
    return e.name.removeprefix("MAV_CMD_") if e is not None else str(command)


def frame_name(frame: int) -> str:
    e = M.enums["MAV_FRAME"].get(frame)
    return e.name.removeprefix("MAV_FRAME_") if e is not None else str(frame)


def make_item(seq: int, command: int, lat_deg: float, lon_deg: float, alt_m: float,
              params=(0.0, 0.0, 0.0, 0.0), frame: int = mi.FRAME_GLOBAL_RELATIVE_ALT_INT,
              autocontinue: int = 1):
    """One MISSION_ITEM_INT (targets 0, mission_type 0) from file units.

    ``lat_deg``/``lon_deg`` are degrees in a global frame, north/east metres in LOCAL_NED and
    raw param5/6 in MAV_FRAME_MISSION; a float frame (GLOBAL, GLOBAL_RELATIVE_ALT) becomes
    its _INT frame. Unused NaN coordinates of a MISSION-frame item are stored as 0. Nothing
    is checked here: :func:`validate_mission` does that.
    """
    frame = mi.TO_INT_FRAME.get(frame, frame)
    per_unit = mi.xy_counts(frame)

    def count(v: float) -> int:
        if frame == mi.FRAME_MISSION and not math.isfinite(v):
            return 0
        return int(round(v * per_unit))

    p = [f32(float(v)) for v in params]
    return M.MAVLink_mission_item_int_message(0, 0, seq, frame, command, 0, int(autocontinue),
                                              p[0], p[1], p[2], p[3], count(lat_deg), count(lon_deg),
                                              f32(float(alt_m)), M.MAV_MISSION_TYPE_MISSION)


def make_geo_item(seq: int, mission_type: int, command: int, lat_deg: float, lon_deg: float,
                  alt_m: float = 0.0, param1: float = 0.0, frame: int = mi.FRAME_GLOBAL_INT):
    """One fence or rally MISSION_ITEM_INT (targets 0) as QGroundControl sends them: polygon
    vertices and circles in MAV_FRAME_GLOBAL(_INT) with the vertex count or radius in param1,
    rally points relative to home."""
    return M.MAVLink_mission_item_int_message(0, 0, seq, frame, command, 0, 1, f32(float(param1)),
                                              0.0, 0.0, 0.0, int(round(lat_deg * 1e7)),
                                              int(round(lon_deg * 1e7)), f32(float(alt_m)), mission_type)


def item_coordinates(item) -> tuple[float, float]:
    """x, y of an item in file units (degrees, metres or raw)."""
    per_unit = mi.xy_counts(item.frame)    # dividing by 1e7 is exact where multiplying by 1e-7 is not
    return item.x / per_unit, item.y / per_unit


def check_number(value, source, where, name: str, *, allow_nan: bool = True) -> float:
    """A finite float (or NaN where allowed), or a MissionFileError naming the field."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise MissionFileError(source, where, name, f"{value!r} is not a number")
    v = float(value)
    if math.isnan(v) and allow_nan:
        return v
    if not math.isfinite(v):
        raise MissionFileError(source, where, name, f"{v!r} is not a finite number")
    return v


def check_coordinates(x: float, y: float, z: float, frame: int, source, where) -> None:
    """Coordinates of a point (file units): finite, latitude/longitude in range in a global
    frame, x/y within MISSION_ITEM_INT's int32 (a MAV_FRAME_MISSION item may leave x, y and z
    NaN: unused, sent as 0)."""
    frame = mi.TO_INT_FRAME.get(frame, frame)
    if frame == mi.FRAME_MISSION:
        for v, name in zip((x, y, z), ("x (param5)", "y (param6)", "z (param7)")):
            check_number(v, source, where, name)
        names = ("x (param5)", "y (param6)", "z (param7)")
    else:
        names = ("latitude", "longitude", "altitude") if frame in mi.INT_GLOBAL_FRAMES else ("x", "y", "z")
        for v, name in zip((x, y, z), names):
            check_number(v, source, where, name, allow_nan=False)
    if frame in mi.INT_GLOBAL_FRAMES:
        if not -90.0 <= x <= 90.0:
            raise MissionFileError(source, where, "latitude", f"{x:g} is outside [-90, 90]")
        if not -180.0 <= y <= 180.0:
            raise MissionFileError(source, where, "longitude", f"{y:g} is outside [-180, 180]")
    for v, name in zip((x, y), names):
        if math.isfinite(v) and abs(round(v * mi.xy_counts(frame))) > INT32_MAX:
            unit = " m" if frame == mi.FRAME_LOCAL_NED else ""
            raise MissionFileError(source, where, name, f"{v:g}{unit} does not fit MISSION_ITEM_INT (int32)")
    if math.isfinite(z) and abs(z) > FLOAT32_MAX:
        raise MissionFileError(source, where, names[2], f"{z:g} does not fit a float32")


def check_item_fields(frame: int, command: int, params, source, where) -> None:
    """Frame, command and params of one item (the coordinates: :func:`check_coordinates`)."""
    if frame not in mi.MISSION_FRAMES:
        name = frame_name(frame)
        raise MissionFileError(source, where, "frame", f"{frame}{f' ({name})' if name != str(frame) else ''} is not one of "
                               "GLOBAL(0), LOCAL_NED(1), MISSION(2), GLOBAL_RELATIVE_ALT(3), "
                               "GLOBAL_INT(5), GLOBAL_RELATIVE_ALT_INT(6)")
    if command not in KNOWN_COMMANDS:
        raise MissionFileError(source, where, "command", f"{command} is not a known MAV_CMD")
    for k, v in enumerate(params, start=1):
        v = check_number(v, source, where, f"param{k}")
        if abs(v) > FLOAT32_MAX:
            raise MissionFileError(source, where, f"param{k}", f"{v:g} does not fit a float32")


def validate_mission(mission: Mission, source="mission", where=None) -> None:
    """Check every item of ``mission`` as an upload needs it; raise on the first bad one.

    ``where(i)`` names item i in messages (a file line, ``mission.items[i]``); by default
    ``item i``. Checks: seq 0..n-1, mission_type 0, known MAV_CMD, an allowed frame, finite
    params (NaN allowed: "not set"), latitude/longitude in range and finite, DO_JUMP targets
    inside the mission.
    """
    where = where or (lambda i: f"item {i}")
    n = len(mission.items)
    for i, it in enumerate(mission.items):
        w = where(i)
        if it.seq != i:
            raise MissionFileError(source, w, "seq", f"{it.seq}, expected {i}")
        if it.mission_type != M.MAV_MISSION_TYPE_MISSION:
            raise MissionFileError(source, w, "mission_type", f"{it.mission_type} is not a mission item (0)")
        check_item_fields(it.frame, it.command, (it.param1, it.param2, it.param3, it.param4), source, w)
        x, y = item_coordinates(it)
        check_coordinates(x, y, it.z, it.frame, source, w)
        if it.frame == mi.FRAME_MISSION:
            check_number(it.z, source, w, "z (param7)", allow_nan=False)
        if it.command == mi.CMD_DO_JUMP:
            target = it.param1
            if not (math.isfinite(target) and target == int(target) and 0 <= target < n):
                raise MissionFileError(source, w, "param1 (DO_JUMP target)",
                                       f"{target:g} is not an item of this mission (0..{n - 1})")
    if mission.home is not None:
        lat, lon, alt = mission.home
        check_coordinates(lat, lon, alt, mi.FRAME_GLOBAL, source, "home")


def quantise_home(lat_deg: float, lon_deg: float, alt_m: float) -> tuple[float, float, float] | None:
    """A home as HOME_POSITION carries it (degE7, mm); 0 deg, 0 deg means no home."""
    if lat_deg == 0.0 and lon_deg == 0.0:
        return None
    alt = round(alt_m * 1000.0) / 1000.0 if math.isfinite(alt_m) else math.nan    # NaN: unknown
    return (round(lat_deg * 1e7) / 1e7, round(lon_deg * 1e7) / 1e7, alt)


def atomic_write(path, text: str) -> None:
    """Write ``text`` to ``path`` via a temporary file, so a failure leaves the old file whole."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent or ".")
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as f:
            f.write(text)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)           # mkstemp makes 0600; a mission file is as any other
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def jump_param1(item, offset: int) -> float:
    """A DO_JUMP's param1 (its target seq) shifted by ``offset``, as a file numbers items;
    any other item's param1 unchanged."""
    return item.param1 + offset if item.command == mi.CMD_DO_JUMP else item.param1


# ---------------------------------------------------------------------------- comparing
def _same_float(a: float, b: float) -> bool:
    a, b = f32(a), f32(b)
    return a == b or (math.isnan(a) and math.isnan(b))


def _xy_diff(x, y, f: str, label: str) -> str:
    """An x/y difference in the file's units: degrees in global frames (the wire's degE7 / 1e7),
    else the raw value (LOCAL_NED metres * 1e4, MISSION-frame params)."""
    vx, vy = int(getattr(x, f)), int(getattr(y, f))
    if all(mi.TO_INT_FRAME.get(m.frame, m.frame) in mi.INT_GLOBAL_FRAMES for m in (x, y)):
        return f"{label} {vx / 1e7:.7f} != {vy / 1e7:.7f}"
    return f"{f} {vx} != {vy}"


def diff_missions(a, b, names: tuple[str, str] = ("file", "vehicle")) -> list[str]:
    """What differs between two missions (Mission or item lists), one line per field.

    Compared to the precision the wire keeps (degE7, float32): seq, frame (GLOBAL and
    GLOBAL_INT count as the same, likewise the relative-altitude pair), command,
    autocontinue, param1..4 (NaN equals NaN), x, y, z. ``current`` and the targets are
    not part of a mission, nor is the home (a vehicle keeps its own). Empty when equal.
    """
    ia = a.items if isinstance(a, Mission) else list(a)
    ib = b.items if isinstance(b, Mission) else list(b)
    out = []
    if len(ia) != len(ib):
        out.append(f"count: {names[0]} has {len(ia)} items, {names[1]} has {len(ib)}")
    for x, y in zip(ia, ib):
        diffs = []
        for f in ("seq", "command", "autocontinue"):
            if int(getattr(x, f)) != int(getattr(y, f)):
                diffs.append(f"{f} {getattr(x, f)} != {getattr(y, f)}")
        for f, label in (("x", "lat"), ("y", "lon")):
            if int(getattr(x, f)) != int(getattr(y, f)):
                diffs.append(_xy_diff(x, y, f, label))
        fx, fy = (mi.TO_INT_FRAME.get(m.frame, m.frame) for m in (x, y))
        if fx != fy:
            diffs.append(f"frame {frame_name(x.frame)} != {frame_name(y.frame)}")
        for f in ("param1", "param2", "param3", "param4", "z"):
            if not _same_float(getattr(x, f), getattr(y, f)):
                diffs.append(f"{f} {f32(getattr(x, f)):g} != {f32(getattr(y, f)):g}")
        if diffs:
            out.append(f"item {x.seq} ({command_name(x.command)}): " + ", ".join(diffs)
                       + f"  [{names[0]} != {names[1]}]")
    return out
