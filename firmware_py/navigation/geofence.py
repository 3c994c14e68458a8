"""The uploaded geofence (MAV_MISSION_TYPE_FENCE) and rally points (MAV_MISSION_TYPE_RALLY), as
PX4's Geofence and RTL read them.

    fence   polygons (MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION 5001 / _EXCLUSION 5002, param1 the
            polygon's vertex count, one item per vertex) and circles (MAV_CMD_NAV_FENCE_CIRCLE_
            INCLUSION 5003 / _EXCLUSION 5004, param1 the radius [m]); horizontal only, as PX4's.
            Breached (PX4 Geofence::isInsidePolygonOrCircle) when inside an exclusion zone, or
            when there are inclusion zones and the position is inside none of them.
    rally   MAV_CMD_NAV_RALLY_POINT 5100 items: where RTL may go instead of home (rtl.py).

Zones are kept in degrees and turned into NED metres once per estimator origin (the origin
only changes at a GPS reset), so a breach test per navigator tick is a few float operations
per vertex. Items are duck-typed (``command``, ``params``, ``x`` lat deg, ``y`` lon deg,
``frame``, ``z``): the mission service's MissionItem, a test's tuple-like record.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from quadsitl_common import mission_items as mi
from quadsitl_common.geodesy import geodetic_to_ned

CMD_FENCE_POLYGON_INCLUSION = 5001
CMD_FENCE_POLYGON_EXCLUSION = 5002
CMD_FENCE_CIRCLE_INCLUSION = 5003
CMD_FENCE_CIRCLE_EXCLUSION = 5004
CMD_RALLY_POINT = 5100
FENCE_COMMANDS = frozenset({CMD_FENCE_POLYGON_INCLUSION, CMD_FENCE_POLYGON_EXCLUSION,
                            CMD_FENCE_CIRCLE_INCLUSION, CMD_FENCE_CIRCLE_EXCLUSION})
POLYGON_COMMANDS = frozenset({CMD_FENCE_POLYGON_INCLUSION, CMD_FENCE_POLYGON_EXCLUSION})
INCLUSION_COMMANDS = frozenset({CMD_FENCE_POLYGON_INCLUSION, CMD_FENCE_CIRCLE_INCLUSION})
LEG_STEP_M = 1.0            # a leg is checked against the inclusion zones every this many metres
MAX_LEG_SAMPLES = 2000


class FenceError(ValueError):
    """A fence plan that does not make zones; ``seq`` names the first bad item."""

    def __init__(self, seq: int, reason: str) -> None:
        super().__init__(f"item {seq} {reason}")
        self.seq, self.reason = seq, reason


@dataclass(frozen=True)
class Zone:
    """One polygon (``vertices`` lat/lon deg) or circle (``centre`` lat/lon deg, ``radius_m``)."""
    inclusion: bool
    first_seq: int
    vertices: tuple[tuple[float, float], ...] = ()
    centre: tuple[float, float] = (0.0, 0.0)
    radius_m: float = 0.0

    @property
    def kind(self) -> str:
        shape = "polygon" if self.vertices else "circle"
        return f"{'inclusion' if self.inclusion else 'exclusion'} {shape}"


def zones_from_items(items) -> tuple[Zone, ...]:
    """The zones of a fence upload; FenceError at the first item that breaks one."""
    zones, i, items = [], 0, list(items)
    while i < len(items):
        it = items[i]
        if it.command not in FENCE_COMMANDS:
            raise FenceError(it.seq, f"command {it.command} is not a fence item")
        if not (math.isfinite(it.x) and math.isfinite(it.y) and abs(it.x) <= 90 and abs(it.y) <= 180):
            raise FenceError(it.seq, f"position {it.x:g}, {it.y:g} not a latitude, longitude")
        p1 = it.params[0]
        if it.command in POLYGON_COMMANDS:
            if not (math.isfinite(p1) and p1 == int(p1) and p1 >= 3):
                raise FenceError(it.seq, f"polygon of {p1:g} vertices (3 or more needed)")
            n = int(p1)
            if i + n > len(items):
                raise FenceError(it.seq, f"polygon of {n} vertices but {len(items) - i} items left")
            verts = []
            for v in items[i:i + n]:
                if v.command != it.command or v.params[0] != p1:
                    raise FenceError(v.seq, f"vertex of a {n}-vertex polygon from item {it.seq} "
                                            f"has command {v.command}, count {v.params[0]:g}")
                if not (math.isfinite(v.x) and math.isfinite(v.y) and abs(v.x) <= 90 and abs(v.y) <= 180):
                    raise FenceError(v.seq, f"position {v.x:g}, {v.y:g} not a latitude, longitude")
                verts.append((v.x, v.y))
            zones.append(Zone(it.command == CMD_FENCE_POLYGON_INCLUSION, it.seq, tuple(verts)))
            i += n
        else:
            if not (math.isfinite(p1) and p1 > 0.0):
                raise FenceError(it.seq, f"circle radius {p1:g} m (must be > 0)")
            zones.append(Zone(it.command == CMD_FENCE_CIRCLE_INCLUSION, it.seq, centre=(it.x, it.y),
                              radius_m=p1))
            i += 1
    return tuple(zones)


class Geofence:
    """The zones of the uploaded fence, tested in the estimator's NED frame."""

    def __init__(self, zones=()) -> None:
        self.zones = tuple(zones)
        self._origin = None
        self._local: list = []        # per zone: (inclusion, polygon NE list or None, centre NE, r)

    @classmethod
    def from_items(cls, items) -> "Geofence":
        return cls(zones_from_items(items))

    @property
    def loaded(self) -> bool:
        """A fence with at least one zone is in force."""
        return bool(self.zones)

    def _zones_ne(self, origin) -> list:
        if origin != self._origin:
            self._origin = origin
            self._local = []
            for z in self.zones:
                if z.vertices:
                    poly = [geodetic_to_ned(lat, lon, origin[2], origin)[:2] for lat, lon in z.vertices]
                    self._local.append((z, poly, None))
                else:
                    self._local.append((z, None, geodetic_to_ned(*z.centre, origin[2], origin)[:2]))
        return self._local

    def breach(self, n_m: float, e_m: float, origin) -> str | None:
        """Why the point (NED from ``origin``) is outside the fence, or None (inside, or no fence)."""
        if not self.zones or origin is None:
            return None
        had_inclusion = inside_inclusion = False
        for z, poly, centre in self._zones_ne(origin):
            inside = _inside_polygon(n_m, e_m, poly) if poly else \
                math.hypot(n_m - centre[0], e_m - centre[1]) <= z.radius_m
            if z.inclusion:
                had_inclusion = True
                inside_inclusion = inside_inclusion or inside
            elif inside:
                return f"inside the {z.kind} of fence item {z.first_seq}"
        if had_inclusion and not inside_inclusion:
            return "outside every inclusion zone"
        return None

    def leg_breach(self, a_ne, b_ne, origin) -> str | None:
        """Why the straight leg from ``a_ne`` to ``b_ne`` (NED m) leaves the fence, or None."""
        if not self.zones or origin is None:
            return None
        for z, poly, centre in self._zones_ne(origin):
            if z.inclusion:
                continue
            hit = _segment_hits_polygon(a_ne, b_ne, poly) if poly else \
                _segment_distance(centre, a_ne, b_ne) <= z.radius_m
            if hit:
                return f"crosses the {z.kind} of fence item {z.first_seq}"
        length = math.hypot(b_ne[0] - a_ne[0], b_ne[1] - a_ne[1])
        steps = min(MAX_LEG_SAMPLES, max(1, int(length / LEG_STEP_M)))
        for k in range(steps + 1):
            t = k / steps
            why = self.breach(a_ne[0] + t * (b_ne[0] - a_ne[0]), a_ne[1] + t * (b_ne[1] - a_ne[1]), origin)
            if why:
                return why
        return None


@dataclass(frozen=True)
class RallyPoint:
    """A rally point: lat/lon [deg], altitude [m] (``relative``: above home, else AMSL)."""
    seq: int
    lat_deg: float
    lon_deg: float
    alt_m: float
    relative: bool


def rally_from_items(items) -> tuple[RallyPoint, ...]:
    """The rally points of a rally upload (items of other commands are skipped, as PX4 does)."""
    return tuple(RallyPoint(it.seq, it.x, it.y, it.z, it.frame in mi.RELATIVE_ALT_FRAMES)
                 for it in items if it.command == CMD_RALLY_POINT)


def _inside_polygon(n: float, e: float, poly) -> bool:
    """Even-odd crossing test (PX4's insidePolygon), north as x, east as y."""
    inside = False
    j = len(poly) - 1
    for i in range(len(poly)):
        ni, ei = poly[i]
        nj, ej = poly[j]
        if (ei > e) != (ej > e) and n < (nj - ni) * (e - ei) / (ej - ei) + ni:
            inside = not inside
        j = i
    return inside


def _cross(o, a, b) -> float:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def _segments_cross(p1, p2, q1, q2) -> bool:
    d1, d2 = _cross(q1, q2, p1), _cross(q1, q2, p2)
    d3, d4 = _cross(p1, p2, q1), _cross(p1, p2, q2)
    if ((d1 > 0) != (d2 > 0)) and ((d3 > 0) != (d4 > 0)) and d1 != 0 and d2 != 0:
        return True
    # touching counts: an end on the other segment
    return any(d == 0 and _on_segment(a, b, c) for d, a, b, c in
               ((d1, q1, q2, p1), (d2, q1, q2, p2), (d3, p1, p2, q1), (d4, p1, p2, q2)))


def _on_segment(a, b, c) -> bool:
    return min(a[0], b[0]) <= c[0] <= max(a[0], b[0]) and min(a[1], b[1]) <= c[1] <= max(a[1], b[1])


def _segment_hits_polygon(a, b, poly) -> bool:
    if _inside_polygon(a[0], a[1], poly) or _inside_polygon(b[0], b[1], poly):
        return True
    return any(_segments_cross(a, b, poly[i - 1], poly[i]) for i in range(len(poly)))


def _segment_distance(c, a, b) -> float:
    """Distance [m] from point ``c`` to the segment a-b."""
    dn, de = b[0] - a[0], b[1] - a[1]
    ll = dn * dn + de * de
    t = 0.0 if ll == 0.0 else max(0.0, min(1.0, ((c[0] - a[0]) * dn + (c[1] - a[1]) * de) / ll))
    return math.hypot(a[0] + t * dn - c[0], a[1] + t * de - c[1])
