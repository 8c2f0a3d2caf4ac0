"""Generated harbours that the classical controller can dock in (docs/harbours.md, "Generated harbours").

:func:`generate_harbours` draws harbours of a family (:mod:`asvdock.model.harbour_family`), checks each
with the harbour checks (``harbour_from_table``) and for dockability (:func:`dockability`), and writes the
dockable ones as harbour files beside an ``index.csv``. A harbour that fails the check is dropped and
drawn again from the next seed of its slot; the index records how many draws each slot took.

Dockability (:class:`DockabilityRule`): for each berth, the classical controller (which plans its path round
land and obstacles, :mod:`asvdock.control.planning`) runs episodes of a phase (LP4 by default, 2000 s) from
starts drawn from the phase's own distribution (:func:`phase_draws`). The harbour is dockable if the share of
successful episodes, over all its berths, reaches the threshold.
"""

from __future__ import annotations

import csv
import io
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from asvdock.envs.common import build_simulator
from asvdock.evaluation.rollout import evaluate
from asvdock.model.harbour import Harbour, harbour_from_table
from asvdock.model.harbour_family import (
    FAMILIES,
    INDEX_FILE,
    HarbourFamily,
    PlacementError,
    generate_harbour,
    harbour_measures,
    harbour_toml,
)
from asvdock.sim.phase import Phase, load_phase
from asvdock.util.files import write_text_atomically

INDEX_COLUMNS = ("file", "name", "family", "span_m", "width_m", "berths", "piers", "obstacles", "draws", "dockable")
MAX_DRAWS = 20
"""Draws of one slot before the generator gives up (:class:`GenerationError`)."""


class GenerationError(ValueError):
    """No dockable harbour in :data:`MAX_DRAWS` draws of a slot."""


@dataclass(frozen=True)
class DockabilityRule:
    """How dockability is measured: the classical controller on ``phase``, ``starts`` per berth, episodes of
    ``max_steps`` s; dockable when the share of successes reaches ``threshold``."""

    phase: str = "LP4"
    starts: int = 8
    max_steps: int = 2000
    threshold: float = 0.75


def phase_draws(phase: Phase, count: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """``count`` starts ``(count, 6)`` [x, y, psi, u, v, r] and their targets ``(count, 3)`` drawn from the
    phase's distribution in its harbour with ``rng``."""
    sim = build_simulator(phase, count, None, None, None)
    sim.reset(rng)
    return np.hstack([sim.eta, sim.nu_r]), sim.target.copy()


def dockability(harbour: Harbour, rule: DockabilityRule, rng: np.random.Generator) -> float:
    """The share of successful classical-controller episodes from :func:`phase_draws`, ``rule.starts`` per berth."""
    successes = []
    for berth in range(len(harbour.berths)):
        phase = load_phase(rule.phase, harbour=harbour, overrides={"target": {"berth": berth}})
        starts, targets = phase_draws(phase, rule.starts, rng)
        result = evaluate("classical", phase, starts=starts, targets=targets, max_steps=rule.max_steps)
        successes += [bool(record["success"]) for record in result.records]
    return float(np.mean(successes))


@dataclass(frozen=True)
class GeneratedHarbour:
    """One harbour of a generation: its file's text and its index row."""

    file: str
    text: str
    row: dict[str, object]


def generate_harbours(
    count: int,
    seed: int,
    family: str,
    rule: DockabilityRule | None = None,
    report: Callable[[str], None] | None = None,
) -> list[GeneratedHarbour]:
    """``count`` dockable harbours of ``family`` (a name of :data:`FAMILIES`, or ``"all"``: the families in turn).

    Slot ``k``'s draw ``d`` uses ``numpy.random.default_rng([seed, k, d])`` for the geometry and the starts,
    so the same arguments give the same files, byte for byte. ``report`` gets a line per harbour."""
    rule = rule or DockabilityRule()
    names = list(FAMILIES) if family == "all" else [family]
    if any(name not in FAMILIES for name in names):
        raise ValueError(f"--family: unknown family '{family}'; choose from {[*FAMILIES, 'all']}")
    made = []
    for slot in range(count):
        began = time.perf_counter()
        harbour = _dockable_harbour(FAMILIES[names[slot % len(names)]], seed, slot, rule)
        made.append(harbour)
        if report:
            row = harbour.row
            report(
                f"[{slot + 1}/{count}] {row['file']}: {row['family']}, span {row['span_m']:g} m, "
                f"{row['berths']} berth(s), dockable {row['dockable']:.0%} after {row['draws']} draw(s) "
                f"({time.perf_counter() - began:.0f} s)"
            )
    return made


def _dockable_harbour(family: HarbourFamily, seed: int, slot: int, rule: DockabilityRule) -> GeneratedHarbour:
    name = f"{family.name}-{seed}-{slot:03d}"
    for draw in range(MAX_DRAWS):
        rng = np.random.default_rng([seed, slot, draw])
        try:
            table = generate_harbour(family, rng, name)
        except PlacementError:
            continue
        harbour = harbour_from_table(table, name)
        share = dockability(harbour, rule, rng)
        if share >= rule.threshold:
            header = (
                f"Generated by asvdock: family '{family.name}', seed {seed}, slot {slot}, draw {draw}.\n"
                f"Dockability: the classical controller docked {share:.0%} of {rule.starts} {rule.phase} "
                f"starts per berth in {rule.max_steps} s (docs/harbours.md, 'Generated harbours')."
            )
            row = {"file": f"{name}.toml", "name": name, "family": family.name, **harbour_measures(harbour)}
            row |= {"draws": draw + 1, "dockable": round(share, 4)}
            return GeneratedHarbour(f"{name}.toml", harbour_toml(table, header), row)
    raise GenerationError(f"slot {slot}: no dockable {family.name} harbour in {MAX_DRAWS} draws")


def write_harbours(harbours: list[GeneratedHarbour], out: str | Path) -> list[Path]:
    """Write each harbour file and then ``index.csv`` into ``out``, each atomically; their paths."""
    out = Path(out)
    paths = []
    for harbour in harbours:
        write_text_atomically(out / harbour.file, harbour.text)
        paths.append(out / harbour.file)
    stream = io.StringIO()
    writer = csv.DictWriter(stream, fieldnames=INDEX_COLUMNS, lineterminator="\n")
    writer.writeheader()
    writer.writerows(harbour.row for harbour in harbours)
    write_text_atomically(out / INDEX_FILE, stream.getvalue())
    return [*paths, out / INDEX_FILE]


def index_files(count: int, seed: int, family: str) -> list[str]:
    """The files a generation would write (for the check that --out holds none of them)."""
    names = list(FAMILIES) if family == "all" else [family]
    return [INDEX_FILE, *(f"{names[k % len(names)]}-{seed}-{k:03d}.toml" for k in range(count))]


def phase_starts(phase: Phase, count: int, seed: int) -> np.ndarray:
    """``count`` start poses ``(count, 3)`` [m, m, rad] drawn from the phase's distribution in its harbour."""
    sim = build_simulator(phase, count, None, None, None)
    sim.reset(np.random.default_rng(seed))
    return sim.eta.copy()
