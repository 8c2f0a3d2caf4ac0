"""Atomic result files and the output-folder check (asvdock.util.files)."""

from __future__ import annotations

import os

import pytest

from asvdock.util import files
from asvdock.util.files import OutputError, atomic_output, prepare_output, write_text_atomically


def test_an_interrupted_write_leaves_the_old_file_and_no_temporary(tmp_path):
    path = tmp_path / "metrics.csv"
    path.write_text("old")
    with pytest.raises(RuntimeError), atomic_output(path) as temporary:
        temporary.write_text("half of the new")
        raise RuntimeError("killed mid-write")
    assert path.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["metrics.csv"]


def test_a_finished_write_replaces_the_file_in_one_step_and_keeps_the_suffix_for_writers(tmp_path):
    path = tmp_path / "figure.png"
    with atomic_output(path) as temporary:
        assert temporary.suffix == ".png" and temporary.parent == tmp_path
        temporary.write_bytes(b"png")
    assert path.read_bytes() == b"png" and oct(path.stat().st_mode & 0o777) == "0o644"
    write_text_atomically(tmp_path / "sub" / "a.json", "{}")
    assert (tmp_path / "sub" / "a.json").read_text() == "{}"


def test_an_output_folder_with_earlier_results_is_refused_unless_overwrite(tmp_path):
    (tmp_path / "metrics.json").write_text("{}")
    with pytest.raises(OutputError, match=r"already holds metrics.json of an earlier run.*--overwrite"):
        prepare_output(tmp_path, ["metrics.json", "metrics.csv"])
    assert prepare_output(tmp_path, ["metrics.json"], overwrite=True) == tmp_path
    assert not prepare_output(tmp_path / "new" / "deeper", ["metrics.json"]).exists()  # checked, not created


def test_an_output_path_that_is_a_file_is_refused(tmp_path):
    (tmp_path / "out").write_text("")
    with pytest.raises(OutputError, match="exists and is not a folder"):
        prepare_output(tmp_path / "out", [])


def test_atomic_write_replaces_the_file_and_leaves_no_temporary(tmp_path):
    path = tmp_path / "record.json"
    path.write_text("old")
    write_text_atomically(path, "new")
    assert path.read_text() == "new"
    assert os.listdir(tmp_path) == ["record.json"]


def test_a_failed_atomic_write_keeps_the_previous_record(tmp_path, monkeypatch):
    path = tmp_path / "record.json"
    path.write_text("old")

    def crash(*args):
        raise OSError("disk full")

    monkeypatch.setattr(files.os, "replace", crash)
    with pytest.raises(OSError, match="disk full"):
        write_text_atomically(path, "new")
    assert path.read_text() == "old"
