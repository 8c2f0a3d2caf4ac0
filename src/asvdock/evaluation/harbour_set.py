"""Evaluation over a set of harbours: a controller in every harbour of a folder, summarised per family.

A harbour set is a folder of harbour files with the ``index.csv`` that ``asvdock harbour generate`` writes
(:data:`asvdock.evaluation.harbours.INDEX_COLUMNS`: each file's family among them). In each harbour the
phase heads for a berth drawn per episode (``[target] berth = "any"``), from ``episodes`` starts of its own
distribution drawn with the seed ``[seed, k]`` of the harbour's row ``k``: every controller evaluated with
the same seed meets the same starts. The records of all harbours, with their harbour and family, are
``metrics.csv``; ``families.csv`` and ``metrics.json`` hold the summary of each family and of the whole set
(:func:`asvdock.evaluation.metrics.summarise`: success with its Wilson interval, contact, violations).
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from asvdock.evaluation.metrics import summarise
from asvdock.evaluation.rollout import evaluate, json_ready, write_csv
from asvdock.model.harbour import load_harbour
from asvdock.model.harbour_family import read_harbour_set
from asvdock.sim.phase import load_phase
from asvdock.util.files import write_text_atomically
from asvdock.util.provenance import asvdock_version, git_commit

HARBOUR_SET_FILES = ("metrics.json", "metrics.csv", "families.csv")
"""What :meth:`HarbourSetEvaluation.write` writes into its folder."""
FAMILY_COLUMNS = ("family", "harbours", "episodes", "success_rate", "success_ci95", "contact_rate", "violation_rate")


@dataclass
class HarbourSetEvaluation:
    """The records of one controller in every harbour of a set, and their summaries."""

    controller: str
    phase: str
    folder: str
    settings: dict[str, Any]
    records: list[dict[str, Any]]

    def families(self) -> dict[str, dict[str, Any]]:
        """The summary of each family's episodes, then ``all``: every episode."""
        names = sorted({record["family"] for record in self.records})
        groups = {name: [r for r in self.records if r["family"] == name] for name in names}
        groups["all"] = self.records
        summaries = {}
        for name, records in groups.items():
            summaries[name] = summarise(records) | {"harbours": len({r["harbour"] for r in records})}
        return summaries

    def write(self, directory: str | Path) -> list[Path]:
        """``metrics.csv`` (every episode), ``families.csv`` and ``metrics.json`` (last), each atomically."""
        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        write_csv(directory / "metrics.csv", self.records)
        families = self.families()
        rows = [
            {"family": name, **{key: summary[key] for key in FAMILY_COLUMNS[1:]}} for name, summary in families.items()
        ]
        write_csv(directory / "families.csv", json_ready(rows))
        record = {"controller": self.controller, "phase": self.phase, "harbours": self.folder, **self.settings}
        record |= {"asvdock": asvdock_version(), "commit": git_commit(), "families": families}
        write_text_atomically(directory / "metrics.json", json.dumps(json_ready(record), indent=2) + "\n")
        return [directory / name for name in ("metrics.csv", "families.csv", "metrics.json")]


def evaluate_harbour_set(
    controller: Any,
    phase: str,
    folder: str | Path,
    *,
    episodes: int = 5,
    seed: int = 0,
    max_steps: int | None = None,
    report: Callable[[str], None] | None = None,
) -> HarbourSetEvaluation:
    """``controller`` (an agent name or file, ``"classical"``) on ``phase`` in every harbour of ``folder``,
    ``episodes`` seeded starts each (row ``k``'s starts drawn with ``[seed, k]``); ``report`` gets a line per
    harbour."""
    if episodes < 1:
        raise ValueError(f"--episodes: at least 1 per harbour, got {episodes}")
    folder = Path(folder)
    records = []
    rows = read_harbour_set(folder)
    for k, row in enumerate(rows):
        harbour = load_harbour(folder / row["file"])
        phase_obj = load_phase(phase, harbour=harbour, overrides={"target": {"berth": "any"}})
        seed_k = int(np.random.SeedSequence([seed, k]).generate_state(1)[0])
        result = evaluate(controller, phase_obj, episodes=episodes, seed=seed_k, max_steps=max_steps)
        records += [{"harbour": harbour.name, "family": row["family"], **record} for record in result.records]
        if report:
            share = result.summary["success_rate"]
            report(f"[{k + 1}/{len(rows)}] {row['file']} ({row['family']}): {share:.0%} of {episodes} docked")
    settings = {"episodes_per_harbour": episodes, "seed": seed, "max_steps": max_steps}
    return HarbourSetEvaluation(str(controller), phase, str(folder), settings, records)
