"""QGroundControl .plan mission files (JSON, fileType "Plan", mission version 2): read and write.

SimpleItems only: ComplexItems (survey, corridor scan) are refused, QGC expands those itself.
A DO_JUMP's param1 is the target's ``doJumpId``, mapped to its seq; QGC writes NaN as null.

The ``geoFence`` section (version 2: ``polygons`` [{"inclusion", "polygon": [[lat, lon], ...]}],
``circles`` [{"inclusion", "circle": {"center": [lat, lon], "radius"}}]) and ``rallyPoints``
(version 2: ``points`` [[lat, lon, alt above home], ...]) are read whole into the Mission's
``fence`` and ``rally`` items as QGroundControl and MAVSDK's import_qgroundcontrol_mission make
them, and written back. A ``plannedHomePosition`` altitude of null (QGC: home altitude not
known) is kept as NaN: the items' relative altitudes need none, the vehicle takes its own home.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

from quadsitl_common import mission_items as mi

from .mission_model import (M, Mission, MissionFileError, atomic_write, check_coordinates, check_item_fields,
                            check_number, item_coordinates, jump_param1, make_geo_item, make_item,
                            quantise_home, validate_mission)

__all__ = ["plan_dict", "plan_text", "read_plan", "write_plan"]

# QGroundControl's defaults for a new plan; PX4's MPC_XY_CRUISE is 5 m/s
HOVER_SPEED_M_S = 5.0
CRUISE_SPEED_M_S = 15.0


def _int_field(obj: dict, key: str, source, where) -> int:
    if key not in obj:
        raise MissionFileError(source, where, key, "missing")
    v = obj[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v != int(v):
        raise MissionFileError(source, where, key, f"{v!r} is not an integer")
    return int(v)


def read_plan(path: Path, text: str):
    """The Mission in .plan ``text`` and where(i), the JSON path of item i for messages."""
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise MissionFileError(path, exc.lineno, None, f"not valid JSON: {exc.msg} (column {exc.colno})") from None
    if not isinstance(doc, dict) or doc.get("fileType") != "Plan":
        what = doc.get("fileType") if isinstance(doc, dict) else None
        raise MissionFileError(path, None, "fileType", f"{what!r} is not a QGroundControl mission plan (\"Plan\")")
    mission = doc.get("mission")
    if not isinstance(mission, dict):
        raise MissionFileError(path, "mission", None, "missing or not an object")
    version = mission.get("version")
    if version != 2:
        raise MissionFileError(path, "mission", "version", f"{version!r} is not supported (QGC writes 2)")
    raw_items = mission.get("items")
    if not isinstance(raw_items, list):
        raise MissionFileError(path, "mission", "items", "missing or not a list")
    home = None
    if "plannedHomePosition" in mission:
        ph = mission["plannedHomePosition"]
        if not (isinstance(ph, list) and len(ph) == 3):
            raise MissionFileError(path, "mission", "plannedHomePosition", f"{ph!r} is not [lat, lon, alt]")
        lat, lon = (check_number(v, path, "mission.plannedHomePosition", n, allow_nan=False)
                    for v, n in zip(ph, ("latitude", "longitude")))
        alt = math.nan if ph[2] is None else \
            check_number(ph[2], path, "mission.plannedHomePosition", "altitude", allow_nan=False)
        check_coordinates(lat, lon, 0.0 if ph[2] is None else alt, mi.FRAME_GLOBAL, path,
                          "mission.plannedHomePosition")
        home = quantise_home(lat, lon, alt)

    def where(i):
        return f"mission.items[{i}]"

    rows, jump_ids = [], {}
    for i, it in enumerate(raw_items):
        w = where(i)
        if not isinstance(it, dict):
            raise MissionFileError(path, w, None, "not an object")
        kind = it.get("type")
        if kind == "ComplexItem":
            name = it.get("complexItemType", "?")
            raise MissionFileError(path, w, "type", f"ComplexItem {name!r} is not supported: QGroundControl "
                                   "expands it into waypoints; upload the plan from QGC or export those")
        if kind != "SimpleItem":
            raise MissionFileError(path, w, "type", f"{kind!r} is not SimpleItem")
        command = _int_field(it, "command", path, w)
        frame = _int_field(it, "frame", path, w)
        params = it.get("params")
        if not (isinstance(params, list) and len(params) == 7):
            raise MissionFileError(path, w, "params", "must be a list of 7 numbers (null for NaN)")
        # QGC writes NaN as null (JSON has no NaN)
        p = [math.nan if v is None else check_number(v, path, w, f"param{k}") for k, v in enumerate(params, start=1)]
        check_item_fields(frame, command, p[:4], path, w)
        check_coordinates(p[4], p[5], p[6], frame, path, w)
        if frame == mi.FRAME_MISSION and math.isnan(p[6]):
            p[6] = 0.0                                     # unused: sent as 0, as x and y
        auto = it.get("autoContinue", True)
        if not isinstance(auto, bool):
            raise MissionFileError(path, w, "autoContinue", f"{auto!r} is not true/false")
        if "doJumpId" in it:
            jid = _int_field(it, "doJumpId", path, w)
            if jid in jump_ids:
                raise MissionFileError(path, w, "doJumpId", f"{jid} is also mission.items[{jump_ids[jid]}]'s")
            jump_ids[jid] = i
        rows.append((command, frame, p, int(auto)))
    items = []
    for i, (command, frame, p, auto) in enumerate(rows):
        if command == mi.CMD_DO_JUMP:
            if not (math.isfinite(p[0]) and p[0] == int(p[0]) and int(p[0]) in jump_ids):
                raise MissionFileError(path, where(i), "param1 (DO_JUMP target doJumpId)",
                                       f"{p[0]:g} is no item's doJumpId")
            p[0] = float(jump_ids[int(p[0])])
        items.append(make_item(i, command, p[4], p[5], p[6], p[:4], frame, auto))
    return Mission(items, home, _read_fence(doc, path), _read_rally(doc, path)), where


def _latlon(v, path, where) -> tuple[float, float]:
    if not (isinstance(v, list) and len(v) >= 2):
        raise MissionFileError(path, where, None, f"{v!r} is not [lat, lon]")
    lat, lon = (check_number(x, path, where, n, allow_nan=False) for x, n in zip(v, ("latitude", "longitude")))
    check_coordinates(lat, lon, 0.0, mi.FRAME_GLOBAL, path, where)
    return lat, lon


def _inclusion(obj, path, where) -> bool:
    inc = obj.get("inclusion", True)              # MAVSDK: a missing flag is an inclusion zone
    if not isinstance(inc, bool):
        raise MissionFileError(path, where, "inclusion", f"{inc!r} is not true/false")
    return inc


def _read_fence(doc: dict, path) -> list:
    """The geoFence section as MAV_MISSION_TYPE_FENCE items: polygons first, then circles."""
    fence = doc.get("geoFence")
    if fence is None:
        return []
    if not isinstance(fence, dict):
        raise MissionFileError(path, "geoFence", None, "not an object")
    items = []
    for i, poly in enumerate(fence.get("polygons") or []):
        w = f"geoFence.polygons[{i}]"
        if not isinstance(poly, dict) or not isinstance(poly.get("polygon"), list):
            raise MissionFileError(path, w, "polygon", "missing or not a list of [lat, lon]")
        points = [_latlon(v, path, f"{w}.polygon[{k}]") for k, v in enumerate(poly["polygon"])]
        if len(points) < 3:
            raise MissionFileError(path, w, "polygon", f"{len(points)} vertices, 3 or more needed")
        cmd = M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION if _inclusion(poly, path, w) else \
            M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION
        items += [make_geo_item(len(items) + k, M.MAV_MISSION_TYPE_FENCE, cmd, lat, lon, 0.0, len(points),
                                mi.FRAME_GLOBAL) for k, (lat, lon) in enumerate(points)]
    for i, circ in enumerate(fence.get("circles") or []):
        w = f"geoFence.circles[{i}]"
        c = circ.get("circle") if isinstance(circ, dict) else None
        if not isinstance(c, dict):
            raise MissionFileError(path, w, "circle", "missing or not an object")
        lat, lon = _latlon(c.get("center"), path, f"{w}.circle.center")
        radius = check_number(c.get("radius"), path, f"{w}.circle", "radius", allow_nan=False)
        if radius <= 0.0:
            raise MissionFileError(path, f"{w}.circle", "radius", f"{radius:g} m is not > 0")
        cmd = M.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION if _inclusion(circ, path, w) else \
            M.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION
        items.append(make_geo_item(len(items), M.MAV_MISSION_TYPE_FENCE, cmd, lat, lon, 0.0, radius,
                                   mi.FRAME_GLOBAL))
    return items


def _read_rally(doc: dict, path) -> list:
    """The rallyPoints section as MAV_MISSION_TYPE_RALLY items (altitude relative to home)."""
    rally = doc.get("rallyPoints")
    if rally is None:
        return []
    if not isinstance(rally, dict) or not isinstance(rally.get("points", []), list):
        raise MissionFileError(path, "rallyPoints", "points", "not a list of [lat, lon, alt]")
    items = []
    for i, pt in enumerate(rally.get("points", [])):
        w = f"rallyPoints.points[{i}]"
        lat, lon = _latlon(pt, path, w)
        alt = check_number(pt[2], path, w, "altitude", allow_nan=False) if len(pt) > 2 else 0.0
        items.append(make_geo_item(i, M.MAV_MISSION_TYPE_RALLY, M.MAV_CMD_NAV_RALLY_POINT, lat, lon, alt,
                                   frame=mi.FRAME_GLOBAL_RELATIVE_ALT))
    return items


def fence_dict(items) -> dict:
    """MAV_MISSION_TYPE_FENCE items as a .plan geoFence section."""
    polygons, circles, i = [], [], 0
    while i < len(items):
        it = items[i]
        inclusion = it.command in (M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, M.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION)
        if it.command in (M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION):
            n = max(1, int(it.param1))
            polygons.append({"inclusion": inclusion, "polygon": [[v.x / 1e7, v.y / 1e7] for v in items[i:i + n]],
                             "version": 1})
            i += n
        else:
            circles.append({"circle": {"center": [it.x / 1e7, it.y / 1e7], "radius": _json_number(it.param1)},
                            "inclusion": inclusion, "version": 1})
            i += 1
    return {"circles": circles, "polygons": polygons, "version": 2}


def rally_dict(items) -> dict:
    return {"points": [[it.x / 1e7, it.y / 1e7, _json_number(it.z)] for it in items], "version": 2}


def _json_number(v: float):
    if math.isnan(v):
        return None
    return int(v) if v == int(v) and abs(v) < 2**53 else v


def plan_dict(mission: Mission, *, hover_speed_m_s: float = HOVER_SPEED_M_S,
              cruise_speed_m_s: float = CRUISE_SPEED_M_S) -> dict:
    """``mission`` as a QGroundControl plan (file version 1, mission version 2, PX4 multicopter).

    doJumpId is seq + 1 (QGC numbers items from 1, its mission settings item being 0) and a
    DO_JUMP's param1 is the target's doJumpId, as QGC saves them.
    """
    items = []
    for it in mission.items:
        x, y = item_coordinates(it)
        if it.frame in mi.INT_GLOBAL_FRAMES:
            x, y = round(x, 7), round(y, 7)
        params = [_json_number(v) for v in (jump_param1(it, 1), it.param2, it.param3, it.param4)]
        params += [_json_number(x), _json_number(y), _json_number(it.z)]
        items.append({"autoContinue": bool(it.autocontinue), "command": it.command, "doJumpId": it.seq + 1,
                      "frame": mi.TO_FLOAT_FRAME.get(it.frame, it.frame), "params": params, "type": "SimpleItem"})
    home = [_json_number(v) for v in mission.home] if mission.home is not None else [0, 0, 0]
    return {"fileType": "Plan", "geoFence": fence_dict(mission.fence),
            "groundStation": "QGroundControl",
            "mission": {"cruiseSpeed": cruise_speed_m_s, "firmwareType": M.MAV_AUTOPILOT_PX4,
                        "globalPlanAltitudeMode": 1, "hoverSpeed": hover_speed_m_s, "items": items,
                        "plannedHomePosition": home, "vehicleType": M.MAV_TYPE_QUADROTOR, "version": 2},
            "rallyPoints": rally_dict(mission.rally), "version": 1}


def plan_text(mission: Mission, *, hover_speed_m_s: float = HOVER_SPEED_M_S,
              cruise_speed_m_s: float = CRUISE_SPEED_M_S) -> str:
    """The QGroundControl .plan (JSON) text of ``mission``."""
    validate_mission(mission)
    doc = plan_dict(mission, hover_speed_m_s=hover_speed_m_s, cruise_speed_m_s=cruise_speed_m_s)
    return json.dumps(doc, indent=4, allow_nan=False) + "\n"


def write_plan(path, mission: Mission, *, hover_speed_m_s: float = HOVER_SPEED_M_S,
               cruise_speed_m_s: float = CRUISE_SPEED_M_S) -> None:
    """Write ``mission`` as a QGroundControl .plan (opens in QGC, imports in MAVSDK MissionRaw)."""
    atomic_write(path, plan_text(mission, hover_speed_m_s=hover_speed_m_s, cruise_speed_m_s=cruise_speed_m_s))
