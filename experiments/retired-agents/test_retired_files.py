"""The retired agents' files are the ones the manifest's [[retired]] rows record (run from the repository
root: pytest experiments/retired-agents)."""

from __future__ import annotations

from pathlib import Path

import pytest

from asvdock.agents.registry import manifest
from asvdock.util.files import file_sha256

REPOSITORY = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("name", sorted(manifest().retired))
def test_a_retired_agent_file_matches_its_manifest_row(name):
    retired = manifest().retired[name]
    assert file_sha256(REPOSITORY / retired.file) == retired.sha256
