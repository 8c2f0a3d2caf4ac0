"""The manifest of shipped agents: versioned names, aliases, checksums, retired agents."""

from __future__ import annotations

import shutil

import pytest

from asvdock.agents import registry
from asvdock.agents.files import AgentFileError, load_agent
from asvdock.agents.registry import RegistryError, manifest, read_manifest
from asvdock.util.config import data_path
from asvdock.util.files import file_sha256

THESIS_PHASES = ("LP1-a", "LP1-eta", "LP2-a", "LP2-eta", "LP3", "LP4", "LP4-penalty", "LP4-extended", "LP5")


def test_every_phase_name_is_the_alias_of_its_recommended_agent():
    for phase in THESIS_PHASES:
        agent = manifest().recommended(phase)
        assert agent is not None and agent.role == "recommended" and agent.judged_on == phase
        assert agent.name.startswith(f"{phase}-v")


def test_the_recommended_agent_is_the_best_shipped_one_of_its_phase_on_the_headline_starts():
    for phase in THESIS_PHASES:
        rivals = [a for a in manifest().agents.values() if a.judged_on == phase and a.role != "current"]
        best = max(rivals, key=lambda a: (a.headline["success_percent"], -a.headline["contact_percent"]))
        assert manifest().recommended(phase).headline == best.headline


def test_shipped_files_are_exactly_the_manifest_rows_and_match_their_checksums():
    files = {path.stem for path in data_path("agents").glob("*.safetensors")}
    assert files == set(manifest().agents)
    for agent in manifest().agents.values():
        assert file_sha256(agent.path) == agent.sha256
        loaded = load_agent(agent.name)
        assert loaded.phase == agent.trained_on and loaded.evaluation_phase == agent.judged_on


def test_every_parent_is_a_shipped_or_retired_agent():
    for agent in manifest().agents.values():
        if agent.parent:
            assert agent.parent in manifest().agents or agent.parent in manifest().retired


def test_a_former_name_means_what_it_meant_or_is_refused():
    """Names used before versioning either still mean the same file or say where it went; never another."""
    for agent in manifest().agents.values():
        if agent.former_name and agent.former_name not in THESIS_PHASES:
            assert manifest().resolve(agent.former_name).name == agent.name
    for retired in manifest().retired.values():
        if retired.former_name not in THESIS_PHASES:
            with pytest.raises(RegistryError, match=retired.file):
                manifest().resolve(retired.former_name)


def test_a_tampered_shipped_file_is_refused(tmp_path, monkeypatch):
    agents = tmp_path / "data" / "agents"
    shutil.copytree(data_path("agents"), agents)
    with (agents / "LP4-v3.safetensors").open("ab") as stream:
        stream.write(b" ")
    monkeypatch.setattr(registry, "data_path", lambda *parts: tmp_path.joinpath("data", *parts))
    monkeypatch.setattr(registry, "manifest", lambda: read_manifest(agents / "manifest.toml"))
    monkeypatch.setattr("asvdock.agents.files.manifest", registry.manifest)
    monkeypatch.setattr("asvdock.agents.files.shipped_path", registry.shipped_path)
    with pytest.raises(AgentFileError, match=r"LP4-v3.* does not match the manifest.s SHA-256"):
        load_agent("LP4")


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (('role = "thesis"', 'role = "best"'), "role 'best'"),
        (('parent = "LP4-v2"', 'parent = "LP4-v9"'), "parent 'LP4-v9'"),
        (('"LP4" = "LP4-v3"', '"LP4" = "LP4-v7"'), "alias 'LP4' -> 'LP4-v7'"),
        (("format_version = 1", "format_version = 2"), "format_version 2"),
        (('role = "current"', 'role = "current"\ncolour = "red"'), "unknown field"),
    ],
)
def test_a_broken_manifest_is_refused(tmp_path, edit, message):
    text = data_path("agents", "manifest.toml").read_text()
    assert edit[0] in text
    path = tmp_path / "manifest.toml"
    path.write_text(text.replace(edit[0], edit[1], 1))
    with pytest.raises(RegistryError, match=message):
        read_manifest(path)
