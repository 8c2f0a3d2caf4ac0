"""What a run directory records about where it came from, and how its records are written.

Training (``config.json``), sweeps and evolution runs (``evolution.json``) record the versions of
asvdock, Python and the libraries they ran with and the git commit of the checkout, so that a result
can be traced to the code that made it. Their records are replaced atomically, so that a crash
while writing leaves the previous record, never half of one.
"""

from __future__ import annotations

import platform
import subprocess
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parents[1]
"""The installed ``asvdock`` package folder."""


def asvdock_version() -> str:
    """The installed distribution's version (``unknown`` when run from a bare source tree)."""
    try:
        return version("asvdock")
    except PackageNotFoundError:
        return "unknown"


def environment_versions() -> dict[str, str]:
    """Versions of asvdock, Python and the libraries a run depends on, and the git commit."""
    import gymnasium  # imported here: a module that only writes records need not load torch
    import numpy as np
    import stable_baselines3
    import torch

    return {
        "asvdock": asvdock_version(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "torch": torch.__version__,
        "gymnasium": gymnasium.__version__,
        "stable_baselines3": stable_baselines3.__version__,
        "git_commit": git_commit(),
    }


def git_commit() -> str:
    """The commit of the asvdock checkout (``+dirty`` if modified), or ``unknown`` outside one."""
    source = PACKAGE_DIR
    try:
        commit = _git(source, "rev-parse", "HEAD")
        dirty = _git(source, "status", "--porcelain", "--untracked-files=no")
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return commit + ("+dirty" if dirty else "")


def _git(folder: Path, *arguments: str) -> str:
    completed = subprocess.run(["git", *arguments], cwd=folder, capture_output=True, text=True, check=True, timeout=10)
    return completed.stdout.strip()
