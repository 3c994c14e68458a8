"""Read a path (a polyline of geographic points) from a GeoJSON or CSV file.

The format is told by the file's CONTENT, never by its name: a file whose first
non-blank character is ``{`` is GeoJSON (RFC 7946), anything else is CSV.

GeoJSON
    A ``LineString`` geometry, or a ``Feature`` / ``FeatureCollection`` holding
    exactly one ``LineString``. Positions are ``[lon, lat]`` or
    ``[lon, lat, alt]`` (RFC 7946 section 3.1.1: longitude first).
CSV
    One point a line, ``lat,lon`` or ``lat,lon,alt`` (degrees, degrees, metres).
    An optional header names the columns ``lat,lon[,alt]`` (or
    ``latitude,longitude[,altitude]``), in any order. ``#`` starts a comment;
    blank lines are skipped.

Every bad value raises :class:`PolylineError` naming the file, the line (CSV) or
the coordinate index (GeoJSON), the field and what is wrong, e.g.
``path.csv:4: lon: 'abc' is not a number``.
"""
from __future__ import annotations

import csv
import io
import json
import math
from dataclasses import dataclass
from pathlib import Path

from .file_limits import MISSION_FILE_MAX_BYTES, read_text_limited

__all__ = ["PathPoint", "PolylineError", "read_polyline", "parse_polyline"]

MIN_POINTS = 2

# Header words accepted for each field (lower-case, stripped).
_HEADER_NAMES = {
    "lat": ("lat", "latitude", "lat_deg"),
    "lon": ("lon", "lng", "long", "longitude", "lon_deg"),
    "alt": ("alt", "altitude", "alt_m"),
}
_RANGES = {"lat": (-90.0, 90.0), "lon": (-180.0, 180.0)}


@dataclass(frozen=True)
class PathPoint:
    """One vertex of a path.

    ``alt_m`` is the altitude given in the file (metres; GeoJSON's third
    coordinate), or None when the file gives none. Planners decide what it is
    relative to; this module only carries it.
    """

    lat_deg: float
    lon_deg: float
    alt_m: float | None


class PolylineError(ValueError):
    """A path file that cannot be read; the message says where and why."""


def read_polyline(path: str | Path) -> list[PathPoint]:
    """Read the path in ``path`` (GeoJSON or CSV, told by content).

    Raises
    ------
    PolylineError
        The file is missing, unreadable, or any point is malformed or out of
        range, or there are fewer than two points.
    """
    path = Path(path)
    try:
        # -sig: tolerate a BOM from spreadsheet exports
        text = read_text_limited(path, MISSION_FILE_MAX_BYTES, "path file",
                                 lambda reason: PolylineError(f"{path}: {reason}"))
    except FileNotFoundError:
        raise PolylineError(f"{path}: no such file") from None
    except UnicodeDecodeError as exc:
        raise PolylineError(f"{path}: not a text file (byte {exc.start} is not UTF-8)") from None
    except OSError as exc:
        raise PolylineError(f"{path}: cannot read: {exc.strerror or exc}") from None
    return parse_polyline(text, name=str(path))


def parse_polyline(text: str, name: str = "<path>") -> list[PathPoint]:
    """Parse path text; ``name`` is used in error messages in place of a file name."""
    if not text.strip():
        raise PolylineError(f"{name}: the file is empty")
    if text.lstrip().startswith("QGC WPL"):
        raise PolylineError(f"{name}: this is a mission (QGC WPL), not a path: upload it with "
                            f"`quadsitl mission upload` or fly it with `quadsitl fly`")
    if text.lstrip().startswith("{"):
        return _parse_geojson(text, name)
    return _parse_csv(text, name)


# --------------------------------------------------------------------------- checks

def _check_value(field: str, raw, where: str) -> float:
    """Return ``raw`` as a finite float inside the field's range, or raise."""
    if isinstance(raw, bool) or raw is None or isinstance(raw, (list, dict)):
        raise PolylineError(f"{where}: {field}: {raw!r} is not a number")
    if isinstance(raw, str):
        try:
            value = float(raw.strip())
        except ValueError:
            raise PolylineError(f"{where}: {field}: {raw.strip()!r} is not a number") from None
    else:
        value = float(raw)
    if not math.isfinite(value):
        raise PolylineError(f"{where}: {field}: {value!r} is not finite")
    if field in _RANGES:
        lo, hi = _RANGES[field]
        if not lo <= value <= hi:
            raise PolylineError(f"{where}: {field}: {value!r} is outside [{lo:g}, {hi:g}] degrees")
    return value


def _check_count(points: list[PathPoint], name: str) -> list[PathPoint]:
    if len(points) < MIN_POINTS:
        raise PolylineError(f"{name}: a path needs at least {MIN_POINTS} points, found {len(points)}")
    return points


# --------------------------------------------------------------------------- GeoJSON

def _parse_geojson(text: str, name: str) -> list[PathPoint]:
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise PolylineError(f"{name}:{exc.lineno}: not valid JSON: {exc.msg}") from None
    if not isinstance(doc, dict):
        raise PolylineError(f"{name}: GeoJSON must be an object")
    geometry = _find_linestring(doc, name)
    coords = geometry.get("coordinates")
    if not isinstance(coords, list):
        raise PolylineError(f"{name}: LineString 'coordinates' must be a list of positions")
    points = []
    for index, position in enumerate(coords):
        where = f"{name}: coordinate {index}"
        if not isinstance(position, list) or not 2 <= len(position) <= 3:
            raise PolylineError(f"{where}: expected [lon, lat] or [lon, lat, alt], got {position!r}")
        for field, raw in zip(("lon", "lat", "alt"), position):
            if isinstance(raw, str):      # RFC 7946 positions are JSON numbers, not strings
                raise PolylineError(f"{where}: {field}: {raw!r} is a string, not a number")
        lon = _check_value("lon", position[0], where)
        lat = _check_value("lat", position[1], where)
        alt = _check_value("alt", position[2], where) if len(position) == 3 else None
        points.append(PathPoint(lat, lon, alt))
    return _check_count(points, name)


def _find_linestring(doc: dict, name: str) -> dict:
    kind = doc.get("type")
    if kind == "LineString":
        return doc
    if kind == "Feature":
        geometry = doc.get("geometry")
        if not isinstance(geometry, dict) or geometry.get("type") != "LineString":
            got = geometry.get("type") if isinstance(geometry, dict) else geometry
            raise PolylineError(f"{name}: the Feature's geometry must be a LineString, got {got!r}")
        return geometry
    if kind == "FeatureCollection":
        features = doc.get("features")
        if not isinstance(features, list):
            raise PolylineError(f"{name}: FeatureCollection 'features' must be a list")
        lines = [f["geometry"] for f in features
                 if isinstance(f, dict) and isinstance(f.get("geometry"), dict)
                 and f["geometry"].get("type") == "LineString"]
        if len(lines) != 1:
            raise PolylineError(f"{name}: the FeatureCollection must hold exactly one LineString, "
                                f"found {len(lines)}")
        return lines[0]
    raise PolylineError(f"{name}: GeoJSON type {kind!r} is not a LineString, Feature or FeatureCollection")


# --------------------------------------------------------------------------- CSV

def _parse_csv(text: str, name: str) -> list[PathPoint]:
    columns = None          # field -> column index, from the header; None: lat,lon[,alt] by position
    first = True
    points = []
    for line_no, row in _csv_rows(text):
        where = f"{name}:{line_no}"
        if first:
            first = False
            columns = _header_columns(row, where)
            if columns is not None:
                continue                                     # this row was the header
        if columns is None:
            if len(row) not in (2, 3):
                raise PolylineError(f"{where}: expected 2 or 3 fields (lat,lon[,alt]), got {len(row)}")
            row_columns = {"lat": 0, "lon": 1, "alt": 2}
        else:
            if len(row) != len(columns):
                raise PolylineError(f"{where}: expected {len(columns)} fields as in the header, got {len(row)}")
            row_columns = columns
        lat = _check_value("lat", row[row_columns["lat"]], where)
        lon = _check_value("lon", row[row_columns["lon"]], where)
        alt = None
        if "alt" in row_columns and row_columns["alt"] < len(row) and row[row_columns["alt"]] != "":
            alt = _check_value("alt", row[row_columns["alt"]], where)
        points.append(PathPoint(lat, lon, alt))
    return _check_count(points, name)


def _csv_rows(text: str):
    """Yield (1-based line number, fields) for every non-blank, non-comment line."""
    for line_no, line in enumerate(io.StringIO(text), start=1):
        content = line.split("#", 1)[0]
        if not content.strip():
            continue
        row = next(csv.reader([content]))
        yield line_no, [field.strip() for field in row]


def _header_columns(row: list[str], where: str) -> dict[str, int] | None:
    """Return the column map if ``row`` is a header, None if it is data.

    A row is a header when any of its fields is a known column name; then all
    of them must be, and lat and lon must both be there.
    """
    words = [field.lower() for field in row]
    known = {word: f for f, names in _HEADER_NAMES.items() for word in names}
    if not any(word in known for word in words):
        return None
    columns = {}
    for index, word in enumerate(words):
        if word not in known:
            raise PolylineError(f"{where}: header: unknown column {row[index]!r} "
                                f"(expected lat, lon and optionally alt)")
        field = known[word]
        if field in columns:
            raise PolylineError(f"{where}: header: column {field!r} given twice")
        columns[field] = index
    for field in ("lat", "lon"):
        if field not in columns:
            raise PolylineError(f"{where}: header: missing column {field!r}")
    return columns


def _is_number(word: str) -> bool:
    try:
        float(word)
    except ValueError:
        return False
    return True
