"""Cut the example chart harbour out of Kartverket's "Sjøkart - Dybdedata" (examples/harbours/trondheim-brattora.*).

Usage (from the repository root; needs pyogrio, which the package does not depend on)::

    python experiments/chart-harbour/kartverket_geojson.py PATH/Trondheim.gdb examples/harbours/trondheim-brattora.geojson

``PATH/Trondheim.gdb`` is the FileGDB extract of Kartverket's depth data around Trondheim (EPSG:25833) that the
public repository NTNU-TTO/SFI-AutoShip-COLAV-simulator holds at ``data/external/Trondheim.gdb`` (commit
b3d4f9041bacd8a6402bf2d79b712e7838b4b163). Its ``landareal`` layer (land areas, bounded by the coastline and the
quays) is cut with :data:`REGION`, a rectangle in the sea off Brattøra; the water is the region less the land, of
which the largest polygon is kept and written as WGS84 longitude/latitude (7 decimals, exterior ring
counter-clockwise, RFC 7946) with its source and licence in the feature's properties.
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

import numpy as np
import pyogrio
import pyproj
import shapely
from shapely.geometry.polygon import orient

SOURCE_CRS = "EPSG:25833"
LAYER = "landareal"
REGION = [(270357.0, 7042621.0), (270984.0, 7043118.0), (270599.0, 7043604.0), (269972.0, 7043107.0)]
"""[m, EPSG:25833 east, north] The cut: 800 m along Brattøra's fjord shore (centred on the pier whose outer quay
face runs from about (270555, 7042932) to (270637, 7042997)), reaching 120 m inland and 500 m out to sea."""
PROPERTIES = {
    "name": "Brattøra, Trondheim: the fjord off the pier",
    "source": "Kartverket, Sjøkart - Dybdedata (Geonorge metadata 2751aacf-5472-4850-a208-3532a51c529a), "
    "layer landareal, extracted 2020-07-15; via github.com/NTNU-TTO/SFI-AutoShip-COLAV-simulator, "
    "data/external/Trondheim.gdb at commit b3d4f9041bacd8a6402bf2d79b712e7838b4b163",
    "license": "CC BY 4.0",
    "attribution": "© Kartverket",
    "changes": "cut to a rectangle off Brattøra, land removed, the largest water polygon kept, "
    "reprojected from EPSG:25833 to WGS84",
}


def water_polygon(gdb: str | Path) -> shapely.Polygon:
    """The largest polygon of :data:`REGION` less the land of ``gdb``'s :data:`LAYER` [m, EPSG:25833]."""
    region = shapely.Polygon(REGION)
    land = shapely.from_wkb(pyogrio.raw.read(gdb, layer=LAYER, bbox=region.bounds)[2])
    water = region.difference(shapely.union_all(land))
    return max(getattr(water, "geoms", [water]), key=lambda part: part.area)


def to_wgs84(polygon: shapely.Polygon) -> shapely.Polygon:
    """``polygon`` from :data:`SOURCE_CRS` to longitude/latitude, rounded to 1e-7 degrees, oriented for RFC 7946."""
    transformer = pyproj.Transformer.from_crs(SOURCE_CRS, "EPSG:4326", always_xy=True)

    def project(points: np.ndarray) -> np.ndarray:
        return np.round(np.column_stack(transformer.transform(points[:, 0], points[:, 1])), 7)

    projected = orient(shapely.transform(polygon, project), sign=1.0)
    if not projected.is_valid:
        raise ValueError(f"the rounded water polygon is not valid: {shapely.is_valid_reason(projected)}")
    return projected


def main(gdb: str, out: str) -> None:
    water = to_wgs84(water_polygon(gdb))
    feature = {"type": "Feature", "properties": PROPERTIES, "geometry": json.loads(shapely.to_geojson(water))}
    document = {"type": "FeatureCollection", "name": Path(out).stem, "features": [feature]}
    text = json.dumps(document, ensure_ascii=False, indent=1)
    text = re.sub(r"\[\s+(-?[\d.]+),\s+(-?[\d.]+)\s+\]", r"[\1, \2]", text)  # a vertex per line
    Path(out).write_text(text + "\n")
    print(f"wrote {out}: {len(water.exterior.coords) - 1} vertices, {len(water.interiors)} holes")


if __name__ == "__main__":
    main(*sys.argv[1:3])
