"""docs/results.md, generated whole: the shipped agents and the classical controller against the thesis.

    python -m asvdock.evaluation.report [--run] [--out docs/results.md] [--scorecards docs/scorecards]

Every number comes from a scorecard (:mod:`asvdock.evaluation.scorecard`, the frozen ``thesis`` suite) of a
shipped agent (``data/agents/manifest.toml``) or of the classical controller, kept as JSON under
``--scorecards`` (``--run`` recomputes them all; missing ones are always computed), and from the thesis's test
episodes (``thesis_tables.csv``) run again from the same starts, and from the evaluations in held-out generated
harbours kept under ``docs/held-out-harbours`` (:data:`HELD_OUT_COMMANDS` make them). Nothing in the page is
written by hand.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

from asvdock.agents.files import evolution_stages, load_agent
from asvdock.agents.registry import ShippedAgent, manifest
from asvdock.evaluation.rollout import evaluate_thesis_starts
from asvdock.evaluation.scorecard import load_suite, markdown_header, markdown_row, run_scorecard
from asvdock.util.config import data_path
from asvdock.util.files import write_text_atomically

SCORECARDS = Path("docs/scorecards")
OUT = Path("docs/results.md")
HELD_OUT = Path("docs/held-out-harbours")
"""The evaluations in held-out generated harbours, each ``CONTROLLER-PHASE/metrics.json`` of
``asvdock harbour evaluate`` (:mod:`asvdock.evaluation.harbour_set`); the commands are in :data:`HELD_OUT_COMMANDS`."""
HELD_OUT_RUNS = (("LP4", "LP4"), ("LP4-harbours-v1", "LP4"), ("classical", "LP4"), ("LP5", "LP5"), ("classical", "LP5"))
HELD_OUT_COMMANDS = (
    "asvdock harbour generate --n 200 --seed 1 --family all --out HELD_OUT",
    "asvdock harbour evaluate CONTROLLER HELD_OUT --phase PHASE --episodes 5 --seed 0 --out CONTROLLER-PHASE",
)
ROLE_ORDER = {"recommended": 0, "current": 1, "harbours": 2, "thesis": 3}


def controllers() -> list[tuple[str, str]]:
    """``(controller, phase)`` of every scorecard the page shows: the shipped agents on the phase each is
    judged on, then the classical controller on every phase of the suite."""
    shipped = sorted(manifest().agents.values(), key=lambda a: (a.judged_on, ROLE_ORDER[a.role], a.name))
    return [(a.name, a.judged_on) for a in shipped] + [("classical", p) for p in load_suite().phases]


def scorecard_file(folder: Path, controller: str, phase: str) -> Path:
    return folder / (f"classical-{phase}.json" if controller == "classical" else f"{controller}.json")


def ensure_scorecards(folder: Path, rerun: bool = False) -> dict[tuple[str, str], dict[str, Any]]:
    """The scorecard of every :func:`controllers` entry, computed where missing (or all with ``rerun``)."""
    folder.mkdir(parents=True, exist_ok=True)
    cards = {}
    wanted = controllers()
    for index, (controller, phase) in enumerate(wanted, start=1):
        path = scorecard_file(folder, controller, phase)
        if rerun or not path.exists():
            began = time.perf_counter()
            card = run_scorecard(controller, phase=phase).card
            write_text_atomically(path, json.dumps(card, indent=1) + "\n")
            print(f"[{index}/{len(wanted)}] {controller} on {phase}: {time.perf_counter() - began:.0f} s", flush=True)
        cards[(controller, phase)] = json.loads(path.read_text())
    return cards


def cost(agent: ShippedAgent) -> tuple[int, float | None]:
    """Interactions and wall-clock [s] of the agent's own training: its PPO run plus any CMA-ES stages."""
    metadata = load_agent(agent.name).metadata
    stages = evolution_stages(metadata)
    if not stages:
        return int(metadata["trained_steps"]), metadata.get("wall_seconds")
    walls = [stage.get("wall_seconds") for stage in stages]
    return sum(int(stage["interactions"]) for stage in stages), None if None in walls else sum(walls)


def agents_section() -> list[str]:
    lines = [
        "## The shipped agents",
        "",
        "From `src/asvdock/data/agents/manifest.toml`. A phase's plain name (`asvdock evaluate LP5`) is the alias "
        "of its recommended agent. Interactions and wall-clock are those of the agent's own training (PPO, or "
        "its CMA-ES stages for a fine-tuned one), on the 2-core development machine; its parent's are not "
        "included. The headline is 500 seeded starts of its phase (`asvdock evaluate NAME --episodes 500 "
        "--seed 0`).",
        "",
        "| agent | role | trained on | judged on | parent | formerly | interactions | wall-clock [min] | "
        "headline: success / contact / speeding, median error |",
        "|---|---|---|---|---|---|---:|---:|---|",
    ]
    for agent in sorted(manifest().agents.values(), key=lambda a: (a.judged_on, ROLE_ORDER[a.role], a.name)):
        steps, wall = cost(agent)
        h = agent.headline
        figures = (
            f"{h['success_percent']:.1f} % / {h['contact_percent']:.1f} % / {h['speeding_percent']:.1f} %, "
            f"{h['median_final_error_m']:.3f} m"
        )
        lines.append(
            f"| `{agent.name}` | {agent.role} | {agent.trained_on} | {agent.judged_on} | {agent.parent or '-'} | "
            f"{agent.former_name or '-'} | {steps:,} | {'n/a' if wall is None else f'{wall / 60:.1f}'} | {figures} |"
        )
    return [*lines, ""]


def scorecard_section(cards: dict[tuple[str, str], dict[str, Any]]) -> list[str]:
    suite = load_suite()
    lines = [
        f"## Scorecards: the frozen suite `{suite.label}`",
        "",
        f"Each phase's {suite.episodes} frozen starts (`src/asvdock/data/suites/{suite.label}/`), in calm water and "
        "under the thesis's current (0.25 m/s towards 45 deg), and the thesis's own test starts; "
        '`asvdock benchmark CONTROLLER [--phase P]` writes one such card (docs/evaluation.md, "Scorecard").',
        "",
    ]
    for phase in suite.phases:
        rows = [markdown_row(card) for (name, judged), card in cards.items() if judged == phase]
        lines += [f"### {phase}", "", markdown_header(), *rows, ""]
    return lines


def thesis_rows(phase: str) -> list[dict[str, str]]:
    with data_path("thesis_tables.csv").open() as handle:
        rows = list(csv.DictReader(line for line in handle if not line.startswith("#")))
    return [row for row in rows if row["phase"] == phase and row["algorithm"] == "PPO"]


def _number(value: float, digits: int = 3) -> str:
    return "n/a" if value is None or (isinstance(value, float) and math.isnan(value)) else f"{value:.{digits}f}"


def _start_key(x: float, y: float, psi: float, u: float, current: float) -> tuple:
    return (round(x, 3), round(y, 3), round(psi, 3), round(u, 3), current > 0)


def thesis_comparison(agent: str, phase: str) -> list[str]:
    """Rows: each thesis test start with the thesis's PPO figures and the agent's from the same start (rows
    under current with steady-state compensation, as the thesis ran them)."""
    ours = {}
    for record in evaluate_thesis_starts(agent, phase).records:
        if record["current_speed_m_s"] == 0:
            ours[_start_key(record["start_x"], record["start_y"], record["start_psi"], record["start_u"], 0)] = record
    for record in evaluate_thesis_starts(agent, phase, sse=True).records:
        if record["current_speed_m_s"] > 0:
            ours[_start_key(record["start_x"], record["start_y"], record["start_psi"], record["start_u"], 1)] = record
    lines = []
    for row in thesis_rows(phase):
        key = _start_key(*(float(row[k]) for k in ("x", "y", "psi", "u")), float(row["current"] or 0))
        mine = ours.get(key)
        if mine is None:
            continue
        start = f"({row['x']}, {row['y']}, {row['psi']}, {row['u']})" + (" + current" if key[-1] else "")
        thesis = " / ".join(row[k] or "-" for k in ("min_dd_m", "mean_dd_m", "min_psi_rad", "mean_psi_rad"))
        our = " / ".join(
            _number(mine[k]) for k in ("min_d_d_m", "mean_d_d_m", "min_abs_psi_tilde_rad", "mean_abs_psi_tilde_rad")
        )
        lines.append(
            f"| {row['table']} | {start} | {thesis} | {row['return'] or '-'} | {row['note'] or ''} | {our} | "
            f"{mine['return']:.0f} | {'yes' if mine['contact'] else 'no'} | {'yes' if mine['success'] else 'no'} |"
        )
    return lines


def thesis_section() -> list[str]:
    lines = [
        "## The thesis's test starts, side by side",
        "",
        "Each thesis test episode (PPO rows of `thesis_tables.csv`; 1500 s, LP5 2000 s) against each phase's "
        "recommended and thesis-trained agent from the same start. Columns: min / mean |d_d| [m], "
        "min / mean |psi~| [rad].",
        "",
    ]
    for agent in sorted(manifest().agents.values(), key=lambda a: (a.judged_on, ROLE_ORDER[a.role], a.name)):
        if agent.role == "current":
            continue
        rows = thesis_comparison(agent.name, agent.judged_on)
        if rows:
            lines += [
                f"### `{agent.name}` on the {agent.judged_on} test starts",
                "",
                "| table | start (x, y, psi, u) | thesis d_d / psi~ | thesis return | thesis note | ours d_d / psi~ "
                "| our return | our contact | our success |",
                "|---|---|---|---:|---|---|---:|---|---|",
                *rows,
                "",
            ]
    return lines


def held_out_section(folder: Path = HELD_OUT) -> list[str]:
    """The held-out generated harbours: success, contact and speeding per family of each run of
    :data:`HELD_OUT_RUNS` found in ``folder`` (none found: no section)."""
    runs = [(c, p, folder / f"{c}-{p}" / "metrics.json") for c, p in HELD_OUT_RUNS]
    records = [(c, p, json.loads(path.read_text())) for c, p, path in runs if path.exists()]
    if not records:
        return []
    commits = ", ".join(f"`{commit}`" for commit in sorted({record["commit"][:12] for _, _, record in records}))
    lines = [
        "## Held-out harbours",
        "",
        "Harbours none of the agents was trained in (LP4-v3 and LP5-v4 were trained in Trondheim only, "
        "LP4-harbours-v1 over 60 other generated harbours): the generated family of docs/harbours.md drawn with a "
        "seed never used for anything else, each run on the same seeded starts in every harbour, the berth drawn "
        f"per episode. From asvdock commit(s) {commits}:",
        "",
        *(f"    {command}" for command in HELD_OUT_COMMANDS),
        "",
        "| controller | phase | family | harbours | episodes | success (95 % CI) | contact | speeding |",
        "|---|---|---|---:|---:|---|---:|---:|",
    ]
    for controller, phase, record in records:
        for family, summary in record["families"].items():
            low, high = summary["success_ci95"]
            lines.append(
                f"| {controller} | {phase} | {family} | {summary['harbours']} | {summary['episodes']} "
                f"| {summary['success_rate']:.1%} ({low:.1%}-{high:.1%}) | {summary['contact_rate']:.1%} "
                f"| {summary['violation_rate']:.1%} |"
            )
    return [*lines, ""]


def report(cards: dict[tuple[str, str], dict[str, Any]]) -> str:
    commits = sorted({card["asvdock"]["git_commit"] for card in cards.values()})
    lines = [
        "# Results",
        "",
        "Generated whole by `python -m asvdock.evaluation.report` (do not edit by hand); scorecards from "
        f"asvdock commit(s) {', '.join(f'`{c[:12]}`' for c in commits)}. What was tried on the way, and what did "
        "not work: [what-we-tried.md](what-we-tried.md); PPO, DDPG, TD3 and SAC: [algorithms.md](algorithms.md).",
        "",
        *agents_section(),
        *scorecard_section(cards),
        *thesis_section(),
        *held_out_section(),
    ]
    return "\n".join(lines).rstrip("\n") + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--run", action="store_true", help="Recompute every scorecard")
    parser.add_argument("--out", type=Path, default=OUT)
    parser.add_argument("--scorecards", type=Path, default=SCORECARDS)
    args = parser.parse_args(argv)
    cards = ensure_scorecards(args.scorecards, args.run)
    write_text_atomically(args.out, report(cards))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
