"""The shipped chart example (examples/harbours/trondheim-brattora.*, Kartverket data, CC BY 4.0): it imports
into a valid harbour equal to the committed file, keeps its credits, lies at Brattøra at quay scale, and the
classical controller docks in it."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import shapely

from asvdock.chart.geojson import BerthPoint, import_geojson
from asvdock.evaluation.rollout import evaluate
from asvdock.model.harbour import load_harbour
from asvdock.model.harbour_family import BERTH_RECTANGLE, QUAY_OFFSET, harbour_measures
from asvdock.sim.phase import load_phase

EXAMPLES = Path(__file__).resolve().parents[2] / "examples" / "harbours"
GEOJSON = EXAMPLES / "trondheim-brattora.geojson"
TOML = EXAMPLES / "trondheim-brattora.toml"
BERTH = BerthPoint("pier", (10.398562, 63.440937))
"""The berth of docs/harbours.md's import command: the middle of the pier's outer quay face."""


@pytest.fixture(scope="module")
def imported():
    return import_geojson(GEOJSON, [BERTH])


def test_the_example_imports_into_the_committed_harbour(imported):
    committed = load_harbour(TOML)
    assert committed.name == imported.harbour.name == "trondheim-brattora"
    assert np.allclose(committed.docking_area.vertices, imported.harbour.docking_area.vertices, atol=0.05)
    assert np.allclose(committed.berths[0].pose, imported.harbour.berths[0].pose, atol=0.05)
    header = [line.removeprefix("# ") for line in TOML.read_text(encoding="utf-8").splitlines() if line[:1] == "#"]
    assert header[1:] == imported.header.splitlines()[1:]  # the credits, word for word


def test_the_example_carries_its_source_and_licence(imported):
    (feature,) = json.loads(GEOJSON.read_text(encoding="utf-8"))["features"]
    credits = feature["properties"]
    assert credits["attribution"] == "© Kartverket" and credits["license"] == "CC BY 4.0"
    assert "b3d4f9041bacd8a6402bf2d79b712e7838b4b163" in credits["source"]
    assert "Attribution: © Kartverket" in imported.header and "License: CC BY 4.0" in imported.header
    notice = (EXAMPLES / "trondheim-brattora.LICENSE.md").read_text(encoding="utf-8")
    assert "CC BY 4.0" in notice and "© Kartverket" in notice and "b3d4f9041bacd8a6402bf2d79b712e7838b4b163" in notice


def test_the_example_is_brattora_at_quay_scale(imported):
    lon, lat = (float(text.split()[-1]) for text in imported.header.split("origin at ")[1].split(",")[:2])
    assert abs(lon - 10.395) < 0.01 and abs(lat - 63.442) < 0.01  # the fjord off Brattøra, Trondheim
    harbour = imported.harbour
    measures = harbour_measures(harbour)
    assert 400 <= measures["span_m"] <= 1500 and measures["width_m"] >= 400  # the families' spans
    assert len(harbour.docking_area.vertices) > 40  # a chart's shore, not a drawn box
    # the berth lies along one straight quay edge of the chart, longer than the berth rectangle
    ring = harbour.docking_area.vertices
    pose = harbour.berths[0].pose
    edges = [shapely.LineString([ring[k], ring[(k + 1) % len(ring)]]) for k in range(len(ring))]
    quay = min(edges, key=lambda edge: edge.distance(shapely.Point(pose[:2])))
    assert quay.distance(shapely.Point(pose[:2])) == pytest.approx(QUAY_OFFSET, abs=0.01)
    assert quay.length >= BERTH_RECTANGLE[0]


def test_the_classical_controller_docks_there():
    phase = load_phase("LP4", harbour=load_harbour(TOML))
    result = evaluate("classical", phase, episodes=2, seed=0)
    assert [record["success"] for record in result.records] == [True, True]
