"""Harbours from a chart: a GeoJSON water polygon as a harbour file (docs/harbours.md, "Harbours from a chart").

The GeoJSON (a FeatureCollection, a Feature or a bare Polygon/MultiPolygon) holds the water: the largest
polygon is the water, its holes and every other polygon are obstacles (named by the feature's ``name``).
Coordinates are WGS84 longitude/latitude unless the file's ``crs`` member or the ``crs`` argument says
otherwise (any CRS pyproj knows, e.g. ``EPSG:25832``), or ``local``: metres east and north as they stand.
A geographic or projected outline is projected with pyproj onto an azimuthal equidistant plane centred on
the water polygon's centroid (rounded to 1e-6 degrees), then written in NED metres (``x`` north, ``y``
east); distances from that origin are true geodesic ones. The outline is simplified with shapely
(``simplify`` metres, topology kept) and the harbour checked as any harbour file (``harbour_from_table``).

A berth is a name and a point on its quay: the nearest edge of the water's outline within
:data:`QUAY_SNAP` of the point is the quay, and the berth is placed on it as generated berths are
(:func:`asvdock.model.harbour_family.berth_pose`: parallel, the quay to port, 8.57 m off).

A chart's credits travel with the harbour file: the ``attribution``, ``license`` and ``source`` members of the
GeoJSON (top level or a feature's properties) become comment lines of its header.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pyproj
import shapely

from asvdock.model.harbour import Harbour, harbour_from_table
from asvdock.model.harbour_family import BERTH_RECTANGLE, DECIMALS, SPEED_LIMIT, berth_pose
from asvdock.util.config import ConfigError

QUAY_SNAP = 25.0
"""[m] A berth's point may lie this far from its quay edge (on either side)."""
WGS84 = "EPSG:4326"
LOCAL = "local"
"""The ``crs`` of coordinates already in metres (east, north)."""
CREDITS = ("attribution", "license", "source")
"""Members of the GeoJSON's top level or of a feature's ``properties`` copied into the harbour file's header."""


@dataclass(frozen=True)
class BerthPoint:
    """A berth as given: its name and a point ``(x, y)`` on its quay, in the GeoJSON's coordinates (lon, lat
    for WGS84; east, north in metres for a projected or ``local`` CRS)."""

    name: str
    point: tuple[float, float]

    @classmethod
    def parse(cls, text: str) -> BerthPoint:
        """``NAME:X,Y`` (the ``--berth`` option); ``ValueError`` naming the expected form."""
        name, _, point = text.rpartition(":")
        try:
            x, y = (float(value) for value in point.split(","))
        except ValueError:
            raise ValueError(f"--berth: give NAME:X,Y (e.g. 'ferry quay:10.3951,63.4402'), got {text!r}") from None
        if not name or not (math.isfinite(x) and math.isfinite(y)):
            raise ValueError(f"--berth: give NAME:X,Y with a name and finite numbers, got {text!r}")
        return cls(name, (x, y))


@dataclass(frozen=True)
class ImportedHarbour:
    """An imported harbour: its table (the file's content), the checked :class:`Harbour` and how it was made."""

    table: dict[str, Any]
    harbour: Harbour
    header: str


def import_geojson(
    path: str | Path,
    berths: list[BerthPoint],
    crs: str | None = None,
    simplify: float = 1.0,
    speed_limit: float = SPEED_LIMIT,
    name: str | None = None,
) -> ImportedHarbour:
    """The harbour of the GeoJSON file ``path`` with ``berths``; ``crs`` overrides the file's (``"local"``:
    metres), ``simplify`` [m] is shapely's tolerance, ``speed_limit`` [m/s] applies in the whole water.
    Raises :class:`~asvdock.util.config.ConfigError` naming the file, the feature and the problem."""
    path = Path(path)
    if not berths:
        raise ConfigError(f"{path}: give at least one --berth NAME:X,Y")
    document = _read(path)
    polygons = _polygons(document, path)
    source = _crs(crs, document, path)
    project, origin = _projection(source, polygons)
    projected = [(label, shapely.transform(polygon, project)) for label, polygon in polygons]
    water_label, water = max(projected, key=lambda item: item[1].area)
    water = water.simplify(simplify, preserve_topology=True)
    obstacles = [(f"{water_label} hole {k}", shapely.Polygon(ring)) for k, ring in enumerate(water.interiors)]
    obstacles += [(label, polygon.simplify(simplify)) for label, polygon in projected if label != water_label]
    outline = _ring(water.exterior)
    table: dict[str, Any] = {"name": name or path.stem, "water": {"vertices": outline}}
    if obstacles:
        table["obstacles"] = [{"name": label, "vertices": _ring(shape.exterior)} for label, shape in obstacles]
    table["speed_zone"] = {"vertices": outline, "speed_limit": speed_limit}
    table["berths"] = [_berth(berth, project, outline, path) for berth in berths]
    table["berth_rectangle"] = {"length": BERTH_RECTANGLE[0], "width": BERTH_RECTANGLE[1]}
    harbour = harbour_from_table(table, str(path))
    header = f"Imported by asvdock from {path.name} (CRS {source}, {origin}, simplified to {simplify:g} m)."
    header = "\n".join([header, *_credits(document)])
    return ImportedHarbour(table, harbour, header)


def _read(path: Path) -> dict[str, Any]:
    try:
        document = json.loads(path.read_text(encoding="utf-8"))  # JSON is UTF-8 (RFC 8259), whatever the locale
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such file") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as error:
        raise ConfigError(f"{path}: not a GeoJSON file ({error})") from None
    if not isinstance(document, dict):
        raise ConfigError(f"{path}: not a GeoJSON object")
    return document


def _polygons(document: dict[str, Any], path: Path) -> list[tuple[str, shapely.Polygon]]:
    """Every polygon of the document with its label (``features[i] ('name')``, a MultiPolygon's parts
    numbered), each checked valid."""
    kind = document.get("type")
    if kind == "FeatureCollection":
        features = document.get("features") or []
    elif kind == "Feature":
        features = [document]
    else:
        features = [{"geometry": document}]
    found = []
    for index, feature in enumerate(features):
        geometry = (feature or {}).get("geometry") or {}
        if geometry.get("type") not in ("Polygon", "MultiPolygon"):
            continue
        feature_name = ((feature or {}).get("properties") or {}).get("name")
        label = f"features[{index}]" + (f" ({feature_name})" if feature_name else "")
        try:
            shape = shapely.geometry.shape(geometry)
        except (ValueError, TypeError, IndexError) as error:
            raise ConfigError(f"{path}: {label}: not a valid {geometry['type']} ({error})") from None
        parts = list(shape.geoms) if isinstance(shape, shapely.MultiPolygon) else [shape]
        for part, polygon in enumerate(parts):
            part_label = label if len(parts) == 1 else f"{label} part {part}"
            if not polygon.is_valid:
                reason = shapely.is_valid_reason(polygon)
                problem = "self-intersecting outline" if "Self-intersection" in reason else "invalid polygon"
                raise ConfigError(f"{path}: {part_label}: {problem} ({reason})")
            found.append((part_label, polygon))
    if not found:
        raise ConfigError(f"{path}: no Polygon or MultiPolygon geometry: nothing to take for the water")
    return found


def _credits(document: dict[str, Any]) -> list[str]:
    """Header lines that carry the data's credits into the harbour file: each distinct :data:`CREDITS` text of
    the document's top level and of its features' properties (a licence's attribution must travel with
    derived files), as ``Key: text`` lines."""
    features = document.get("features") if document.get("type") == "FeatureCollection" else [document]
    tables = [document, *(((feature or {}).get("properties") or {}) for feature in features or [])]
    lines: list[str] = []
    for key in CREDITS:
        for table in tables:
            value = table.get(key) if isinstance(table, dict) else None
            line = f"{key.capitalize()}: {' '.join(value.split())}" if isinstance(value, str) and value.strip() else ""
            if line and line not in lines:
                lines.append(line)
    return lines


def _crs(option: str | None, document: dict[str, Any], path: Path) -> str:
    """The CRS name: the option's, else the file's ``crs`` member's, else WGS84; checked with pyproj."""
    named = ((document.get("crs") or {}).get("properties") or {}).get("name")
    source = option or named or WGS84
    if source == LOCAL:
        return source
    try:
        pyproj.CRS.from_user_input(source)
    except pyproj.exceptions.CRSError:
        where = "--crs" if option else f"{path}: crs"
        raise ConfigError(f"{where}: unknown CRS {source!r} (give e.g. EPSG:4326, EPSG:25832 or 'local')") from None
    return source


def _projection(source: str, polygons: list[tuple[str, shapely.Polygon]]):
    """A function of ``(K, 2)`` source coordinates to NED metres ``(K, 2)`` (x north, y east), and the origin
    as text; for ``local``: the same metres, axes swapped."""
    if source == LOCAL:
        return (lambda points: points[:, ::-1]), "local metres, origin as in the file"
    to_lonlat = pyproj.Transformer.from_crs(source, WGS84, always_xy=True)
    water = max((polygon for _, polygon in polygons), key=lambda polygon: polygon.area)
    lon, lat = (round(value, 6) for value in to_lonlat.transform(*water.centroid.coords[0]))
    plane = pyproj.CRS.from_proj4(f"+proj=aeqd +lat_0={lat} +lon_0={lon} +datum=WGS84 +units=m +no_defs")
    to_plane = pyproj.Transformer.from_crs(source, plane, always_xy=True)

    def project(points: np.ndarray) -> np.ndarray:
        east, north = to_plane.transform(points[:, 0], points[:, 1])
        return np.column_stack([north, east])

    return project, f"origin at lon {lon:.6f}, lat {lat:.6f}"


def _ring(ring: shapely.LinearRing) -> list[list[float]]:
    """A ring's vertices [m] rounded to :data:`DECIMALS`, counter-clockwise, without the closing repeat."""
    points = np.round(np.asarray(ring.coords)[:-1], DECIMALS)
    if shapely.LinearRing(points).is_ccw is False:
        points = points[::-1]
    return [[float(x), float(y)] for x, y in points]


def _berth(berth: BerthPoint, project, outline: list[list[float]], path: Path) -> dict[str, Any]:
    """The berth's table: on the outline edge nearest its point, which must lie within :data:`QUAY_SNAP`."""
    point = project(np.array([berth.point]))[0]
    ring = np.array(outline)
    water, spot = shapely.Polygon(ring), shapely.Point(point)
    distance = water.exterior.distance(spot)
    where = f"berth '{berth.name}' at ({point[0]:.1f}, {point[1]:.1f}) m"
    if distance > QUAY_SNAP:
        if not water.contains(spot):
            raise ConfigError(f"{path}: {where} is on land, {distance:.0f} m from the water")
        raise ConfigError(
            f"{path}: {where} is off any quay: the nearest edge is {distance:.0f} m away (at most {QUAY_SNAP:g} m)"
        )
    edges = [shapely.LineString([ring[k], ring[(k + 1) % len(ring)]]) for k in range(len(ring))]
    quay = int(np.argmin([edge.distance(spot) for edge in edges]))
    start, end = ring[quay], ring[(quay + 1) % len(ring)]
    return {"name": berth.name, "pose": berth_pose(start, end, edges[quay].project(spot))}
