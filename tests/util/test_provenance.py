import re
import subprocess
from pathlib import Path

import asvdock
from asvdock.util import provenance
from asvdock.util.provenance import environment_versions, git_commit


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
