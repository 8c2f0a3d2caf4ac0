import os
import re
import subprocess
from pathlib import Path

import pytest

import asvdock
from asvdock.util import provenance
from asvdock.util.provenance import environment_versions, git_commit, write_text_atomically


def test_environment_versions_name_the_installed_libraries():
    import stable_baselines3
    import torch

    versions = environment_versions()
    assert versions["asvdock"] == asvdock.__version__
    assert versions["torch"] == torch.__version__
    assert versions["stable_baselines3"] == stable_baselines3.__version__
    assert re.fullmatch(r"\d+\.\d+\.\d+", versions["python"])


def test_git_commit_is_the_checkout_head_or_unknown():
    commit = git_commit()
    source = Path(asvdock.__file__).resolve().parent
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=source, capture_output=True, text=True, check=True)
    except (OSError, subprocess.CalledProcessError):
        assert commit == "unknown"
        return
    assert commit.removesuffix("+dirty") == head.stdout.strip()


def test_git_commit_is_unknown_without_git(monkeypatch):
    def no_git(*args, **kwargs):
        raise FileNotFoundError("git")

    monkeypatch.setattr(provenance.subprocess, "run", no_git)
    assert git_commit() == "unknown"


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

    monkeypatch.setattr(provenance.os, "replace", crash)
    with pytest.raises(OSError, match="disk full"):
        write_text_atomically(path, "new")
    assert path.read_text() == "old"
