"""The agents asvdock ships, by immutable versioned name (``data/agents/manifest.toml``).

Every shipped agent has a versioned name (``LP5-v4``) that never changes meaning: a new agent of a phase
gets the next version. The plain phase name (``LP5``) is an alias of the phase's recommended agent, the
best on the seeded test starts of docs/results.md; a few names used before versioning that meant exactly
one of these files are aliases too. Configs and ``init_from`` should name versions, so that a change of
the recommended agent changes nothing they reproduce. Agents that left the package are listed as retired,
with the repository path of their file.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from difflib import get_close_matches
from functools import cache
from pathlib import Path
from typing import Any

from asvdock.util.config import data_path
from asvdock.util.files import file_sha256

ROLES = ("recommended", "thesis", "current", "harbours")
"""``recommended``: the agent a phase's name stands for; ``thesis``: trained as the thesis trains (its
phase, reward and presets); ``current``: the recommended agent's lineage trained for the 0.25 m/s current;
``harbours``: the recommended agent's lineage fine-tuned over a generated harbour family, for harbours it never
saw (docs/harbours.md)."""


class RegistryError(ValueError):
    """A name is not a shipped agent, or a shipped file does not match the manifest."""


@dataclass(frozen=True)
class ShippedAgent:
    """One row of the manifest."""

    name: str
    role: str
    trained_on: str
    """The phase it was trained on (a variant of ``judged_on`` where the training differs)."""
    judged_on: str
    """The phase it is evaluated and recommended on."""
    sha256: str
    """SHA-256 of the agent file."""
    former_name: str = ""
    """Its name before versioned names (2026-12-21), if it had one."""
    parent: str | None = None
    """The versioned name of the agent it was fine-tuned from (shipped or retired)."""
    recipe: str | None = None
    """The recipe under ``recipes/`` that reproduces it (``asvdock reproduce``), if there is one."""
    recipe_cost: dict[str, Any] = field(default_factory=dict)
    """What the recipe cost when it was last run: ``interactions``, ``wall_minutes`` (this repository's
    2-core machine, shared with other work) and ``run`` (the date)."""
    headline: dict[str, float] = field(default_factory=dict)
    """Success, contact and speed-violation rates [%] and median final position error [m] on 500 seeded
    starts (seed 0) of ``judged_on`` (:mod:`asvdock.evaluation.headlines`)."""

    @property
    def path(self) -> Path:
        return data_path("agents", f"{self.name}.safetensors")


@dataclass(frozen=True)
class RetiredAgent:
    """An agent that left the package: where its file lies in the repository."""

    name: str
    former_name: str
    description: str
    file: str
    sha256: str
    retired: str


@dataclass(frozen=True)
class Manifest:
    agents: dict[str, ShippedAgent]
    aliases: dict[str, str]
    retired: dict[str, RetiredAgent]

    def resolve(self, name: str) -> ShippedAgent:
        """The shipped agent of a versioned name or an alias; :class:`RegistryError` says what else it is."""
        target = self.aliases.get(name, name)
        if target in self.agents:
            return self.agents[target]
        gone = self.retired.get(name) or next((r for r in self.retired.values() if r.former_name == name), None)
        if gone is not None:
            raise RegistryError(
                f"agent '{name}' left the package on {gone.retired} ({gone.description}); its file is "
                f"{gone.file} in the asvdock repository (versioned name {gone.name})"
            )
        close = get_close_matches(name, [*self.agents, *self.aliases], n=1)
        hint = f"did you mean '{close[0]}'? " if close else ""
        raise RegistryError(f"no shipped agent '{name}': {hint}shipped: {', '.join(self.agents)}")

    def recommended(self, phase: str) -> ShippedAgent | None:
        """The recommended agent of a phase (the alias of its name), None if it has none."""
        target = self.aliases.get(phase)
        return self.agents.get(target) if target else None


MANIFEST_FORMAT = 1


@cache
def manifest() -> Manifest:
    """The bundled manifest, read and checked once."""
    return read_manifest(data_path("agents", "manifest.toml"))


def read_manifest(path: Path) -> Manifest:
    """Read and check a manifest: known fields, roles, unique names, aliases pointing at shipped agents."""
    with path.open("rb") as stream:
        table = tomllib.load(stream)
    if table.get("format_version") != MANIFEST_FORMAT:
        raise RegistryError(f"{path}: format_version {table.get('format_version')}, expected {MANIFEST_FORMAT}")
    agents = {row["name"]: ShippedAgent(**_row(row, ShippedAgent, path)) for row in table.get("agent", [])}
    retired = {row["name"]: RetiredAgent(**_row(row, RetiredAgent, path)) for row in table.get("retired", [])}
    aliases = dict(table.get("aliases", {}))
    for agent in agents.values():
        if agent.role not in ROLES:
            raise RegistryError(f"{path}: agent {agent.name}: role '{agent.role}' is not one of {', '.join(ROLES)}")
        if agent.parent and agent.parent not in agents and agent.parent not in retired:
            raise RegistryError(f"{path}: agent {agent.name}: parent '{agent.parent}' is neither shipped nor retired")
    for alias, target in aliases.items():
        if target not in agents or alias in agents:
            raise RegistryError(f"{path}: alias '{alias}' -> '{target}' must name a shipped agent by a new name")
    if len(agents) != len(table.get("agent", [])) or set(agents) & set(retired):
        raise RegistryError(f"{path}: a versioned name is used twice")
    return Manifest(agents, aliases, retired)


def _row(row: dict[str, Any], kind: type, path: Path) -> dict[str, Any]:
    known = set(kind.__dataclass_fields__)
    unknown = set(row) - known
    if unknown:
        raise RegistryError(f"{path}: {row.get('name', '?')}: unknown field(s) {sorted(unknown)}")
    return row


def shipped_path(name: str) -> Path:
    """The checked file of a shipped agent by versioned name or alias: :class:`RegistryError` if its bytes
    differ from the manifest's SHA-256."""
    agent = manifest().resolve(name)
    if not agent.path.is_file():
        raise RegistryError(f"shipped agent {agent.name}: its file {agent.path} is missing from the installation")
    if file_sha256(agent.path) != agent.sha256:
        raise RegistryError(f"shipped agent {agent.name}: {agent.path} does not match the manifest's SHA-256")
    return agent.path
