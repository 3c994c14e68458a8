"""QGC WPL 110 mission files (the layout of pymavlink.mavwp): read and write.

Tab-separated lines ``seq current frame command p1 p2 p3 p4 x y z autocontinue``; the first
line, seq 0, is the planned home, not an item (QGroundControl, Mission Planner). File seq k
is vehicle seq k-1, and a DO_JUMP's param1 counts file lines the same way, so it is shifted
too (QGC PlanManager::writeMissionItems does the same for PX4). Files keep the float frames
(GLOBAL, GLOBAL_RELATIVE_ALT); items carry the _INT ones.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from quadsitl_common import mission_items as mi

from .mission_model import (Mission, MissionFileError, atomic_write, check_coordinates, check_item_fields,
                            command_name, jump_param1, make_item, quantise_home, validate_mission)

__all__ = ["WPL_HEADER", "read_wpl", "wpl_text", "write_wpl"]

WPL_HEADER = "QGC WPL 110"
WPL_FIELDS = ("seq", "current", "frame", "command", "param1", "param2", "param3", "param4",
              "x", "y", "z", "autocontinue")


def read_wpl(path: Path, text: str):
    """The Mission in WPL ``text`` and where(i), the file line of item i for messages."""
    lines = text.splitlines()
    header = lines[0].strip() if lines else ""
    if header != WPL_HEADER:
        raise MissionFileError(path, 1, None, f"{header!r}: only {WPL_HEADER!r} is read")
    items, line_of, jumps, home = [], [], [], None
    first = True
    for lineno, line in enumerate(lines[1:], start=2):
        line = line.strip()
        if not line or line.startswith("#"):        # comments, as mavwp skips them
            continue
        cols = line.split()
        if len(cols) != len(WPL_FIELDS):
            raise MissionFileError(path, lineno, None, f"{len(cols)} fields, expected 12 "
                                   f"({' '.join(WPL_FIELDS)})")
        v = {}
        for name, col in zip(WPL_FIELDS, cols):
            if name in ("seq", "current", "frame", "command", "autocontinue"):
                try:
                    v[name] = int(col)
                except ValueError:
                    raise MissionFileError(path, lineno, name, f"{col!r} is not an integer") from None
            else:
                try:
                    v[name] = float(col)
                except ValueError:
                    raise MissionFileError(path, lineno, _coord_name(name, v.get("frame")),
                                           f"{col!r} is not a number") from None
        if v["autocontinue"] not in (0, 1):
            raise MissionFileError(path, lineno, "autocontinue", f"{v['autocontinue']} is not 0 or 1")
        if first and v["seq"] == 0:
            # the planned home: NAV_WAYPOINT (Mission Planner, QGC) or 0 (old Mission Planner).
            # Anything else is an item numbered from 0: QGC would silently drop it as home.
            if v["command"] not in (0, mi.CMD_NAV_WAYPOINT):
                raise MissionFileError(path, lineno, "command", f"{v['command']} ({command_name(v['command'])}) "
                                       "on line seq 0, which QGC WPL 110 keeps for the planned home "
                                       "(a NAV_WAYPOINT): add a home line and number the items from 1")
            check_coordinates(v["x"], v["y"], v["z"], mi.FRAME_GLOBAL, path, lineno)
            home = quantise_home(v["x"], v["y"], v["z"])
            first = False
            continue
        expected = len(items) + 1
        if first:
            first = False
            if v["seq"] != 1:
                raise MissionFileError(path, lineno, "seq", f"{v['seq']}, expected 0 (the home line) or 1")
        elif v["seq"] != expected:
            raise MissionFileError(path, lineno, "seq", f"{v['seq']}, expected {expected}")
        params = [v["param1"], v["param2"], v["param3"], v["param4"]]
        check_item_fields(v["frame"], v["command"], params, path, lineno)
        if v["command"] == mi.CMD_DO_JUMP:
            jumps.append((lineno, params[0]))
            params[0] -= 1                                 # file seq (home is 0) -> vehicle seq
        check_coordinates(v["x"], v["y"], v["z"], v["frame"], path, lineno)
        items.append(make_item(len(items), v["command"], v["x"], v["y"],
                               v["z"] if math.isfinite(v["z"]) else 0.0, params,
                               v["frame"], v["autocontinue"]))
        line_of.append(lineno)
    for lineno, target in jumps:       # in file numbering, which is what the user wrote
        if not (math.isfinite(target) and target == int(target) and 1 <= target <= len(items)):
            raise MissionFileError(path, lineno, "param1 (DO_JUMP target)",
                                   f"{target:g} is not an item line's seq (1..{len(items)})")
    return Mission(items, home), (lambda i: line_of[i])


def _coord_name(name: str, frame) -> str:
    if name in ("x", "y", "z") and mi.TO_INT_FRAME.get(frame, frame) in mi.INT_GLOBAL_FRAMES:
        return {"x": "latitude", "y": "longitude", "z": "altitude"}[name]
    return name


def _fmt(v: float) -> str:
    """Shortest text that reads back as the same float32 (so files round-trip exactly)."""
    if math.isnan(v):
        return "nan"
    if v == int(v) and abs(v) < 1e15:
        return str(int(v))
    return str(np.float32(v))         # numpy prints the shortest text unique to that float32


def _file_xy(item) -> tuple[str, str]:
    if item.frame in mi.INT_GLOBAL_FRAMES:
        return f"{item.x / 1e7:.7f}", f"{item.y / 1e7:.7f}"
    if item.frame == mi.FRAME_LOCAL_NED:
        return f"{item.x / 1e4:.4f}", f"{item.y / 1e4:.4f}"
    return str(item.x), str(item.y)


def wpl_text(mission: Mission) -> str:
    """The QGC WPL 110 text of ``mission``: home as line seq 0 (zeros without a home)."""
    lat, lon, alt = mission.home if mission.home is not None else (0.0, 0.0, 0.0)
    rows = [f"{WPL_HEADER}", f"0\t1\t0\t16\t0\t0\t0\t0\t{lat:.7f}\t{lon:.7f}\t{alt:.3f}\t1"]
    for it in mission.items:
        x, y = _file_xy(it)
        params = (jump_param1(it, 1), it.param2, it.param3, it.param4)
        rows.append("\t".join([str(it.seq + 1), "0", str(mi.TO_FLOAT_FRAME.get(it.frame, it.frame)), str(it.command),
                               *(_fmt(p) for p in params), x, y, _fmt(it.z), str(int(it.autocontinue))]))
    return "\n".join(rows) + "\n"


def write_wpl(path, mission: Mission) -> None:
    """Write ``mission`` as QGC WPL 110 (loads in QGC, Mission Planner, MAVProxy's ``wp load``)."""
    validate_mission(mission)
    atomic_write(path, wpl_text(mission))
