"""`asvdock harbour generate | import | show`: the files they write, and bad input (exit 2, one `error:` line
naming the problem, no traceback, no file changed; as tests/cli/test_bad_inputs.py)."""

from __future__ import annotations

import csv
import json
import re

import pytest
from typer.testing import CliRunner

from asvdock.cli import app
from asvdock.model.harbour import load_harbour

WATER = [[0, 0], [500, 0], [500, 700], [0, 700], [0, 0]]  # east, north [m]
"""A 500 m x 700 m basin in local metres."""


def _run(*args: str):
    return CliRunner().invoke(app, list(args))


def test_generate_twice_gives_the_same_bytes(tmp_path):
    for folder in ("a", "b"):
        result = _run("harbour", "generate", "--n", "1", "--seed", "2", "--family", "moored", "--starts", "1",
                      "--out", str(tmp_path / folder))  # fmt: skip
        assert result.exit_code == 0, result.output
    files = sorted(path.name for path in (tmp_path / "a").iterdir())
    assert files == ["index.csv", "moored-2-000.toml"]
    assert all((tmp_path / "a" / f).read_bytes() == (tmp_path / "b" / f).read_bytes() for f in files)
    (row,) = csv.DictReader((tmp_path / "a" / "index.csv").open())
    assert row["family"] == "moored" and float(row["dockable"]) >= 0.75 and int(row["obstacles"]) >= 1
    assert load_harbour(tmp_path / "a" / "moored-2-000.toml").name == "moored-2-000"
    refused = _run("harbour", "generate", "--n", "1", "--seed", "2", "--family", "moored", "--out", str(tmp_path / "a"))
    assert refused.exit_code == 2 and "--overwrite" in refused.output


def test_import_then_show(tmp_path):
    geojson = tmp_path / "quay.geojson"
    geojson.write_text(json.dumps({"type": "Polygon", "coordinates": [WATER]}))
    toml = tmp_path / "quay.toml"
    result = _run("harbour", "import", str(geojson), "--crs", "local", "--berth", "west:0,350", "--out", str(toml))
    assert result.exit_code == 0, result.output
    assert load_harbour(toml).berths[0].name == "west"
    png = tmp_path / "quay.png"
    result = _run("harbour", "show", str(toml), "--out", str(png), "--starts", "5")
    assert result.exit_code == 0, result.output
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def _geojson(document):
    def write(folder):
        (folder / "q.geojson").write_text(json.dumps(document))

    return write


def _feature(rings, name="basin"):
    return {"type": "Feature", "properties": {"name": name}, "geometry": {"type": "Polygon", "coordinates": rings}}


IMPORT = ["harbour", "import", "{tmp}/q.geojson", "--out", "{tmp}/h.toml"]
LOCAL = [*IMPORT, "--crs", "local", "--berth", "w:0,350"]
BOW_TIE = [[0, 0], [500, 700], [500, 0], [0, 700], [0, 0]]
FAR_SHIP = [[600, 300], [620, 300], [620, 380], [600, 380], [600, 300]]

CASES = {
    "import-no-polygon": (
        LOCAL,
        _geojson({"type": "Feature", "geometry": {"type": "Point", "coordinates": [1, 2]}}),
        "no Polygon or MultiPolygon",
    ),
    "import-not-json": (LOCAL, lambda folder: (folder / "q.geojson").write_text("{oops"), "not a GeoJSON file"),
    "import-self-intersecting": (LOCAL, _geojson(_feature([BOW_TIE])), r"features\[0\] \(basin\): self-intersecting"),
    "import-unknown-crs": (
        [*IMPORT, "--berth", "w:0,350", "--crs", "EPSG:999999"],
        _geojson(_feature([WATER])),
        "unknown CRS 'EPSG:999999'",
    ),
    "import-unknown-crs-member": (
        [*IMPORT, "--berth", "w:0,350"],
        _geojson({**_feature([WATER]), "crs": {"type": "name", "properties": {"name": "urn:bogus"}}}),
        "crs: unknown CRS 'urn:bogus'",
    ),
    "import-berth-on-land": (
        [*IMPORT, "--crs", "local", "--berth", "w:-200,350"],
        _geojson(_feature([WATER])),
        "berth 'w' .* is on land",
    ),
    "import-berth-off-quay": (
        [*IMPORT, "--crs", "local", "--berth", "w:250,350"],
        _geojson(_feature([WATER])),
        "berth 'w' .* is off any quay",
    ),
    "import-berth-form": ([*IMPORT, "--crs", "local", "--berth", "w"], _geojson(_feature([WATER])), "NAME:X,Y"),
    "import-obstacle-outside": (
        LOCAL,
        _geojson({"type": "FeatureCollection", "features": [_feature([WATER]), _feature([FAR_SHIP], "barge")]}),
        r"obstacle 'features\[1\] \(barge\)' is not inside the water",
    ),
    "import-out-exists": (
        LOCAL,
        lambda folder: (_geojson(_feature([WATER]))(folder), (folder / "h.toml").write_text("kept")),
        "--overwrite",
    ),
    "generate-unknown-family": (
        ["harbour", "generate", "--n", "1", "--family", "pier", "--out", "{tmp}/g"],
        None,
        "unknown family 'pier'",
    ),
    "show-not-png": (["harbour", "show", "trondheim", "--out", "{tmp}/t.svg"], None, "give a .png file"),
    "show-missing-harbour": (["harbour", "show", "{tmp}/none.toml", "--out", "{tmp}/n.png"], None, "none.toml"),
}


def _snapshot(folder):
    return {str(p.relative_to(folder)): p.read_bytes() if p.is_file() else None for p in sorted(folder.rglob("*"))}


@pytest.mark.parametrize("name", sorted(CASES))
def test_bad_harbour_input_gives_one_clear_line_and_changes_nothing(name, tmp_path, monkeypatch):
    args, prepare, message = CASES[name]
    monkeypatch.chdir(tmp_path)
    if prepare is not None:
        prepare(tmp_path)
    before = _snapshot(tmp_path)
    result = CliRunner().invoke(app, [arg.replace("{tmp}", str(tmp_path)) for arg in args])
    assert result.exit_code == 2, f"exit {result.exit_code}: {result.output}"
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), result.output
    assert re.search(message, lines[0]), lines[0]
    assert isinstance(result.exception, SystemExit), repr(result.exception)
    assert _snapshot(tmp_path) == before


def test_dock_in_a_generated_harbour_writes_its_files(tmp_path):
    out = tmp_path / "dock"
    result = _run("dock", "--harbour", "examples/harbours/generated/piers-0-001.toml", "--controller", "classical",
                  "--phase", "LP4", "--steps", "20", "--frame-every", "10", "--out", str(out))  # fmt: skip
    assert result.exit_code == 0, result.output
    assert "warning" not in result.output  # inside the piers family's ranges
    written = {path.name for path in out.iterdir()}
    assert {"metrics.json", "metrics.csv", "trajectory.png", "states.png", "dock.gif"} <= written
    (row,) = csv.DictReader((out / "metrics.csv").open())
    assert row["phase"] == "LP4" and float(row["target_x"]) == pytest.approx(load_harbour(
        "examples/harbours/generated/piers-0-001.toml").berth.pose[0])  # fmt: skip


def test_dock_outside_the_families_warns_in_one_line(tmp_path):
    start = ["--start", "700", "450", "1.57", "0", "0", "0"]
    result = _run("dock", "--harbour", "basin", "--berth", "north quay", "--controller", "classical", "--phase", "LP4",
                  *start, "--steps", "5", "--out", str(tmp_path / "d"))  # fmt: skip
    assert result.exit_code == 0, result.output
    (warning,) = [line for line in result.output.splitlines() if line.startswith("warning:")]
    assert "obstacles 2 outside [0, 0]" in warning
