"""Write experiments/history/results-2026-12-20.md: the bundled agents and the classical controller against the thesis.

    python experiments/history/results_report.py --episodes 500 --out experiments/history/results-2026-12-20.md

Every number in the report is computed here, from the bundled agent files
(``src/asvdock/data/agents``), ``asvdock.evaluation.rollout`` with its default success
definition, the thesis's test tables (``thesis_tables.csv``) and, if present,
``experiments/training-studies/algorithm_comparison.py`` (its own page, docs/algorithms.md). The hand-written
comparison with the issue's targets at the end of an existing report (from
:data:`HAND_WRITTEN` on) is kept, to be revised against the new tables.
"""

from __future__ import annotations

import argparse
import csv
import math
import os
import time
from pathlib import Path

import numpy as np
import torch

from asvdock.agents.files import bundled_agents, evolution_stages, load_agent
from asvdock.evaluation.rollout import Evaluation, evaluate, evaluate_thesis_starts
from asvdock.evaluation.starts import THESIS_CURRENT
from asvdock.sim.phase import load_phase
from asvdock.util.config import data_path
from asvdock.viz.figures import save_figure, trajectory_figure

EVALUATION_PHASE = {
    "LP1-a": "LP1-a",
    "LP1-a-smooth": "LP1-a",
    "LP1-a-thesis": "LP1-a",
    "LP1-eta": "LP1-eta",
    "LP1-eta-smooth": "LP1-eta",
    "LP1-eta-thesis": "LP1-eta",
    "LP2-a": "LP2-a",
    "LP2-a-thesis": "LP2-a",
    "LP2-a-evolved": "LP2-a",
    "LP2-eta": "LP2-eta",
    "LP2-eta-thesis": "LP2-eta",
    "LP2-eta-evolved": "LP2-eta",
    "LP3": "LP3",
    "LP3-precise": "LP3",
    "LP3-thesis": "LP3",
    "LP3-evolved": "LP3",
    "LP4": "LP4",
    "LP4-current": "LP4",
    "LP4-current-evolved": "LP4",
    "LP4-precise": "LP4",
    "LP4-thesis": "LP4",
    "LP4-evolved": "LP4",
    "LP4-penalty": "LP4-penalty",
    "LP4-penalty-thesis": "LP4-penalty",
    "LP4-extended": "LP4-extended",
    "LP5": "LP5",
    "LP5-precise": "LP5",
    "LP5-thesis": "LP5",
    "LP5-evolved": "LP5",
}
"""Bundled agent -> the thesis phase it is evaluated on (variants on the phase they vary)."""
CRASH_STARTS = ((881.0, 611.0, -2.340, -0.33, 0.0, 0.0), (585.0, 566.0, -2.86, 0.23, 0.0, 0.0))
"""LP4 starts where the thesis's agent hit the quay under the 0.25 m/s current (table 4.6, fig. 4.32)."""
CLASSICAL_PHASES = ("LP2-eta", "LP4", "LP5")
CURRENT_PHASES = ("LP4", "LP4-extended", "LP5")
"""Phases also evaluated under the thesis's 0.25 m/s current (LP4-extended has LP4's starts)."""
SHIELDED = (
    "LP2-a",
    "LP2-a-evolved",
    "LP2-eta",
    "LP2-eta-evolved",
    "LP3",
    "LP3-evolved",
    "LP4",
    "LP4-evolved",
    "LP4-current",
    "LP5",
    "LP5-evolved",
)
"""Bundled agents also evaluated with the contact shield (asvdock.safety.shield): the phases with contact targets."""
HAND_WRITTEN = "## Against the targets of issue 5"
"""Heading of the report's hand-written last section, which regeneration keeps."""


def pct(value: float) -> str:
    return "n/a" if value is None or math.isnan(value) else f"{100 * value:.1f} %"


def num(value: float, digits: int = 3) -> str:
    return "n/a" if value is None or (isinstance(value, float) and math.isnan(value)) else f"{value:.{digits}f}"


def thesis_rows(phase: str) -> list[dict[str, str]]:
    with data_path("thesis_tables.csv").open() as handle:
        rows = list(csv.DictReader(line for line in handle if not line.startswith("#")))
    return [r for r in rows if r["phase"] == phase and r["algorithm"] == "PPO"]


def _start_key(x: float, y: float, psi: float, u: float, current: float) -> tuple:
    return (round(x, 3), round(y, 3), round(psi, 3), round(u, 3), current > 0)


def agent_row(name: str, meta: dict) -> str:
    """The bundled-agents table's row: a PPO run's interactions and wall-clock, or for an agent fine-tuned by
    ``asvdock evolve`` those of its CMA-ES stages (n/a where a stage's record lacks them)."""
    algorithm, steps, wall = meta["algorithm"].upper(), f"{meta['trained_steps']:,}", meta.get("wall_seconds")
    stages = evolution_stages(meta)
    if stages:
        algorithm += f" + CMA-ES ({len(stages)} stage{'s' if len(stages) > 1 else ''})"
        steps = f"{sum(stage['interactions'] for stage in stages):,}"
        walls = [stage.get("wall_seconds") for stage in stages]
        wall = None if None in walls else sum(walls)
    minutes = "n/a" if wall is None else f"{wall / 60:.1f}"
    return f"| `{name}` | {meta['config']['phase']} | {algorithm} | {steps} | {minutes} | {EVALUATION_PHASE[name]} |"


def thesis_comparison(agent: str, phase: str) -> tuple[list[str], Evaluation]:
    """Markdown rows: each thesis test start with the thesis's PPO numbers and ours."""
    plain = evaluate_thesis_starts(agent, phase, keep=50)
    compensated = evaluate_thesis_starts(agent, phase, sse=True)  # the thesis used it under current
    ours = {}
    for record in plain.records:
        if record["current_speed_m_s"] == 0:
            ours[_start_key(record["start_x"], record["start_y"], record["start_psi"], record["start_u"], 0)] = record
    for record in compensated.records:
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
            num(mine[k]) for k in ("min_d_d_m", "mean_d_d_m", "min_abs_psi_tilde_rad", "mean_abs_psi_tilde_rad")
        )
        contact = "yes" if mine["contact"] else "no"
        lines.append(
            f"| {row['table']} | {start} | {thesis} | {row['return'] or '-'} | {row['note'] or ''} | "
            f"{our} | {mine['return']:.0f} | {contact} | {'yes' if mine['success'] else 'no'} |"
        )
    return lines, plain


def summary_row(name: str, evaluation: Evaluation, seconds: float) -> str:
    s = evaluation.summary
    low, high = s["success_ci95"]
    steps = sum(r["steps"] for r in evaluation.records)
    return (
        f"| {name} | {pct(s['success_rate'])} ({100 * low:.1f}-{100 * high:.1f}) | {pct(s['contact_rate'])} | "
        f"{pct(s['violation_rate'])} | {num(s['final_position_error_m']['median'])} | "
        f"{num(s['final_heading_error_rad']['median'], 4)} | {num(s['time_to_berth_s']['median'], 0)} | "
        f"{num(s['thrust_energy_kNs']['median'], 0)} | {num(s['mean_f_rate']['median'])} | "
        f"{num(s['mean_alpha_rate']['median'])} | {num(s['return']['median'], 0)} | "
        f"{1e6 * seconds / max(steps, 1):.1f} |"
    )


SUMMARY_HEADER = [
    "| controller | success (95 % CI) | contact | speed violation | final position error median [m] | "
    "final heading error median [rad] | time to berth median [s] | thrust energy median [kN s] | "
    "mean abs. f rate | mean abs. alpha rate | return median | wall per vessel-step [us] |",
    "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
]


def summary_rows(runs: list[tuple[str, str, bool | str, bool]], phase: str, **options) -> list[str]:
    """One table row per ``(label, controller, sse, shield)``, each evaluated on ``phase`` with ``options``."""
    rows = []
    for label, controller, sse, shield in runs:
        start = time.perf_counter()
        result = evaluate(controller, phase, sse=sse, shield=shield, **options)
        rows.append(summary_row(label, result, time.perf_counter() - start))
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--episodes", type=int, default=500)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("experiments/history/results-2026-12-20.md"))
    parser.add_argument("--figures", type=Path, default=Path("docs/figures/results"))
    args = parser.parse_args()
    torch.set_num_threads(1)
    agents = {name: path for name, path in bundled_agents().items() if name in EVALUATION_PHASE}
    if missing := sorted(set(EVALUATION_PHASE) - set(agents)):
        raise SystemExit(f"not bundled, though EVALUATION_PHASE lists them: {', '.join(missing)}")
    out: list[str] = [
        "# Results",
        "",
        f"Generated by `python experiments/history/results_report.py --episodes {args.episodes} --seed {args.seed}` "
        "from the bundled agents; every table below comes from that command. Success is asvdock's default "
        "(`asvdock evaluate`): no contact, no speed-limit violation, final position error <= 1 m and heading "
        "error <= 0.05 rad (means over the last 100 s; LP3 position only). The command runs torch on one "
        "thread, so that its figures do not depend on the machine's cores: with more threads torch sums in "
        "another order, and a few single thesis-start episodes then end a few centimetres apart.",
        "",
        "## The bundled agents",
        "",
        "Interactions and wall-clock are those of the agent's own run; a variant continues from the weights of "
        "the agent named in its config (`init_from`), whose run is listed under its own name.",
        "",
        "| agent | trained on | algorithm | interactions | training wall-clock [min] | evaluated on |",
        "|---|---|---|---:|---:|---|",
    ]
    for name, path in agents.items():
        out.append(agent_row(name, load_agent(path).metadata))
    out += [
        "",
        "The thesis needed 2-7.5 million interactions per phase and 'several hours to several days' per run "
        "(thesis section 4). Wall-clock here is on the 2-core development machine, shared with other work "
        "while training (see docs/performance.md for throughput on its own).",
        "",
        "## What the bundled agents were trained on",
        "",
        "The thesis-faithful phases are unchanged and every agent is evaluated on a thesis phase with the same "
        "metrics; the faithful agents are bundled as `<phase>-thesis`. The variants (`src/asvdock/data/phases/"
        "*-precise.toml`, `*-near-field.toml`, `*-brake.toml`; each file says what it changes and why) answer "
        "six problems:",
        "",
        "- **The reward's optimum is not the berth.** With the thesis's weights, r_obs (C_obs = -2.5, "
        "s_obs = 1 m) still costs about 1.7 per step at the berth, where the safety hull is 0.9 m from the "
        "quay, while r_dd (s_dd = 10 m) loses almost nothing 2 m further out; the agents trained on LP2-eta, "
        "LP4 and LP5 as published therefore hold 2-6 m off the berth (final position errors below) and never "
        "meet the 1 m tolerance. `LP4-precise` and `LP5-precise` narrow both terms (s_obs = 0.3 m, "
        "s_dd = 5 m) and train under a random current (0-0.3 m/s from any direction). LP1 and LP2 need a "
        "narrower distance term still (s_dd = 2 m for LP1-eta, 1 m for LP2-a and, after 2 m, for LP1-a) and "
        "the approach term r_ddot "
        "of LP2-LP4 (LP1-eta-precise), and for LP1-a/LP2-a the distance and heading terms besides r_fa, whose "
        "overlap barely changes when the hull moves 1 m along the rectangle.",
        "- **Agents near the quay keep a safety margin.** Fine-tuned agents settle about 0.9 m to the side of "
        "the berth, away from the quay: exploration noise near the quay risks the -600 contact penalty. That "
        "margin sits right at the 1 m tolerance; a narrower r_dd (LP2-a-precise: s_dd = 1 m) pulls them in, "
        "and so does the gated steady-state compensation (next item) without any current: the "
        "'+ gated compensation' rows.",
        "- **Fine-tuning needs care.** A new PPO on a changed reward starts with a fresh optimiser: at the "
        "preset's learning rate (3e-4) it unlearned berthing (LP2-eta-precise from LP4-precise: 44 % against "
        "the LP4 agent's own 95 % on the LP2-eta starts), at 1e-4 it improved it (LP2-a-precise: 3e-5). On "
        "LP1 the opposite "
        "helped: an entropy bonus (ent_coef = 0.01) moved a quarter of the starts out of a fixed point 3 m "
        "off the target. LP4-precise continued at 1e-4 (`experiments/training-studies/configs/lp4-precise-fine.toml`) berths from the LP2 "
        "starts better than any agent trained on LP2-eta before start replay; `LP2-eta` and the bundled "
        "`LP4` start from it. The LP1 agents switch their azimuths by about half the range every second (the model, "
        "like the thesis's, has no azimuth rate limit); `LP1-eta-smooth` and `LP1-a-smooth` continue them with "
        "the rate penalty of thesis 4.7 (C_a = -0.5 and -0.25, configs `lp1-*-precise-smooth.toml`), which "
        "cuts that six- to twentyfold at some cost in precision (see the tables).",
        "- **A policy without memory cannot cancel a current.** Under the 0.25 m/s current the agents settle "
        "1-2 m downstream of the berth. The thesis's steady-state compensation (table 3.6) integrates the "
        "error from the first second of the approach, so its gains must be tiny (k_i = 1e-4) and it barely "
        "moves in 1200 s; larger gains wind up during the approach and crash the ship. `gated` compensation "
        "(`asvdock evaluate --sse --sse-mode gated`, `asvdock.envs.wrappers.SSE_MODES`) integrates only within "
        "5 m of the target, with k_i = 5e-3 and a 5 m limit. `LP4-extended` (the thesis's extended state: the "
        "last action and its change are observed, so a policy could act as an integrator) was trained under "
        "the random current too: after 3 M interactions it still sat 1.2 m downstream, after 6 M (the bundled "
        "agent) it holds about 0.5 m off under the 0.25 m/s current without any compensation.",
        "- **A metre at the target is a few hundredths of an input.** Observations are normalised by their "
        "running statistics, and starts up to 400 m away give x~ and y~ standard deviations of 40-90 m: a metre "
        "at the target moves the network's input by 0.01-0.03 (`python experiments/agent-analysis/input_scale.py LP3-precise "
        "LP4-precise LP5-precise LP3 LP4 LP5`). The `*-near-field` variants append the target "
        "position saturated beyond 5 m, `x_near, y_near = (x~, y~) / (1 + d_d / 5 m)` "
        "(`asvdock.sim.phase.NEAR_FIELD_OBSERVATIONS`), in whose statistics a metre is 0.6-0.9; the new inputs "
        "start with zero weight, so a continued agent starts exactly where its source was. An agent that reads "
        "them is evaluated (and explained) on the thesis phase with the two inputs computed there: the same "
        "starts, dynamics and success (`asvdock.sim.phase.observing`).",
        "- **Nothing warns a fast ship before a wall.** The obstacle Gaussian (s_obs = 0.3-1 m) is felt about a "
        "metre before a wall and the crash penalty at it; a ship from sea at 2-3.5 m/s needs about 75 s of full "
        "astern to stop. The `*-brake` variants add r_brake = -1 per step while the closing speed c on the "
        "closest obstacle satisfies c^2 > 2 (0.04 m/s^2) d_obs (docs/environments.md).",
        "",
        "`LP4-penalty` is the rate penalty (thesis 4.7) on `LP4-precise` with C_f = -0.7, C_a = -1.5 and "
        "s_dd = 3 m (`experiments/training-studies/configs/lp4-penalty-strong.toml`); weaker penalties halved the rates too little, and "
        "stronger ones with s_dd = 5 m left the ship just over 1 m off the berth. `LP3` is `LP3-precise` "
        "sharpened at learning rate 1e-4 (s_dd = 2 m, then 1 m; `configs/lp3-precise-sdd*-lr1e-4.toml`) and "
        "continued on `LP3-near-field` to 8 M interactions (`experiments/training-studies/configs/lp3-near-field.toml`): before "
        "the near-field inputs most of its failures rested 1-9 m abeam of the target (68 % success), after "
        "them every failure is a contact on the way. It then trained 40 M interactions more with 256 vessels "
        "per rollout at lr 5e-5, a third of its starts replaying (jittered) the 157 of 2000 seed-7 starts it "
        "had failed (`replay_file`, `experiments/training-studies/configs/lp3-near-field-replay.toml`; neither the "
        "validation nor these test starts), and 20 M more replaying the 108 of 2000 seed-8 starts that "
        "agent failed (`lp3-near-field-replay-2.toml`), and a third round the same way (64 of 2000 seed-9 "
        "starts, `lp3-near-field-replay-3.toml`); the faithful agent is `LP3-thesis`. `LP4` is the "
        "fine-tuned LP4-precise continued on `LP4-near-field`, then with s_dd = 2 m, then on `LP4-brake` "
        "(`experiments/training-studies/configs/lp4-near-field*.toml`, `lp4-brake.toml`): it berths to within 0.1 m without "
        'compensation. `LP4-current` is `LP4` continued from its agent file (`init_from = "LP4"`, the '
        "observation statistics frozen, a fresh critic trained alone for 4 M) 20 M interactions on LP4-brake "
        "in batches of 256 vessels at lr 5e-5 with the approach term tripled (C_ddot = 3), a share of its "
        "starts replaying, with their current, the 142 of 2000 seed-7 starts `LP4` failed under the 0.25 m/s "
        "current, then 8 M more with s_dd = 1 m and C_ddot = 4 (`experiments/training-studies/configs/lp4-approach-3.toml`, "
        "`lp4-approach-3-sdd1-ddot4.toml`): `LP4` fails under that current mostly by arriving late, ships "
        "still creeping towards the berth at 1200 s. It is not bundled as `LP4`: its thrusters change 16-42 "
        "times less than `LP4`'s (the rate columns below), so `LP4-penalty`'s target, rates at most half of "
        "`LP4`'s, would lose its meaning. `LP2-eta` is the fine-tuned LP4-precise "
        "(`experiments/training-studies/configs/lp4-precise-fine.toml`), which "
        "berths from the LP2 starts with fewer contacts than `LP4`, continued 10 M interactions on "
        "`LP2-eta-precise` in batches of 256 vessels at lr 5e-5, about a fifth of its starts replaying the "
        "37 of 2000 seed-7 starts it had failed (`experiments/training-studies/configs/lp2-eta-precise-replay.toml`); `LP2-a` "
        "is `experiments/training-studies/configs/lp2-a-precise.toml` continued the same way (`lp2-a-precise-replay.toml`, 35 starts). "
        "`LP5` is the LP5-precise run with training seed 2 "
        "(`experiments/training-studies/configs/lp5-precise-seed2.toml`) continued on `LP5-near-field`, then on `LP5-brake` (5 M), "
        "then with the Gaussian's mean bounded by "
        "tanh and the action noise reset to 0.3 (`bounded_mean`, `exploration_std`; 6 M; "
        "`experiments/training-studies/configs/lp5-near-field.toml`, `lp5-brake.toml`, `lp5-brake-bounded-explore.toml`): most "
        "of the earlier agent's thrust outputs lay far beyond the [-1, 1] clip, where PPO's noise never "
        "changes the applied action and its gradient vanishes (`python experiments/agent-analysis/sea_starts.py`); then 20 M "
        "interactions with 256 vessels per rollout (32,768 per update) and minibatches of 4096 at lr 5e-5, "
        "about a third of the starts replaying (jittered) starts that a 40 M run of the same settings had "
        "failed (`experiments/training-studies/configs/lp5-brake-replay.toml`), and 20 M more replaying the 106 of 2000 "
        "seed-8 starts without current that the 40 M run failed (`lp5-brake-replay-2.toml`), and 20 M more "
        "replaying the 69 of 2000 seed-9 starts that agent failed (`lp5-brake-replay-3.toml`), bundled as "
        "LP5 until 2026-12-18 and now as `LP5-replay`. `LP5` continues `LP5-replay` from its agent file (the "
        "observation statistics frozen, a critic trained alone for 4 M interactions under a twentyfold "
        "speed-limit weight, C_u = -100, `lp5-speed-critic.toml`) for 40 M interactions under that weight, "
        "about half of the starts replaying the 66 of 4000 starts `LP5-replay` sped from "
        "(`lp5-speeding-starts.csv`), the mean's tanh passing back at least a tenth of its gradient in "
        "training (`tanh_gradient_floor = 0.1`; `lp5-tanh-floor.toml`, then `--resume --steps 40000000`): "
        "its thrust outputs lay where the tanh's slope is 0.004-0.0001 (below, after the targets). "
        "`LP5-precise` is the LP5 agent bundled before these (3 M interactions of `experiments/training-studies/configs/lp5-precise.toml`). "
        "Continuing or fine-tuning LP5 agents otherwise (longer, entropy bonus, gamma = 0.995, learning rate "
        "1e-4, from the fine-tuned LP4, mostly sea starts, a stronger braking term, more noise) gave 38-89 % "
        "on validation starts; all of them are rows "
        "of experiments/training-studies/configs/README.md.",
        "",
        "The agents come from committed commands: `asvdock curriculum --config experiments/training-studies/configs/bundled-agents.toml` "
        "(the thesis phases), then `asvdock train --config configs/<run>.toml` for each variant (each config's "
        "first lines give its command and the run it starts from), copied into the package by "
        "`experiments/history/bundle_agents.py` (whose docstring maps every bundled name to its run).",
        "",
        f"## {args.episodes} seeded random starts per phase",
        "",
        "Starts from each phase's own distribution (`asvdock evaluate AGENT --phase P "
        f"--episodes {args.episodes} --seed {args.seed}`); the classical controller of `asvdock.control` on the "
        "same starts. The '+ shield' rows (`--shield`; not in the thesis) run the same agent behind the contact "
        "shield of `asvdock.safety.shield`: before each step it predicts, with the simulator's own model and current, "
        "the agent's action followed by a backup manoeuvre for 120 s (velocity damping; under a current, station "
        "keeping), and wherever that prediction touches a wall or speeds inside the harbour applies instead the "
        "nearest safe one of 8 random perturbations of the action, or the backup manoeuvre; a ship held for 15 s "
        "is moved 30 m off the wall before the agent takes over again; a ship whose backup itself would touch "
        "holds the escape nearest the agent's action, a constant action held 5-40 s that gets it clear "
        "(docs/evaluation.md). It is a safety filter around the "
        "agent, reported beside the plain agent and never in its place; its model is exact here, a vessel "
        "would need margins for model error.",
        "",
    ]
    for phase in dict.fromkeys(EVALUATION_PHASE.values()):
        names = [n for n in agents if EVALUATION_PHASE[n] == phase]
        controllers = names + (["classical"] if phase in CLASSICAL_PHASES else [])
        if not controllers:
            continue
        runs = [(name, str(agents.get(name, name)), False, False) for name in controllers]
        runs += [(f"{name} + gated compensation", str(agents[name]), "gated", False) for name in names]
        runs += [(f"{name} + shield", str(agents[name]), False, True) for name in names if name in SHIELDED]
        out += [f"### {phase}", "", *SUMMARY_HEADER]
        out += summary_rows(runs, phase, episodes=args.episodes, seed=args.seed)
        if phase in CURRENT_PHASES:
            out += ["", f"With the 0.25 m/s current at 45 degrees ({phase}, same starts):", "", *SUMMARY_HEADER]
            out += summary_rows(runs, phase, episodes=args.episodes, seed=args.seed, current=THESIS_CURRENT)
        out.append("")
    out += crash_starts_section(agents)
    out += thesis_sections(agents, args.figures, args.out.parent)
    out += comparison_section()
    args.out.write_text("\n".join(out) + "\n" + hand_written_part(args.out))
    print(f"wrote {args.out}")


def hand_written_part(report: Path) -> str:
    """The part of an existing report from :data:`HAND_WRITTEN` on (empty if there is none)."""
    text = report.read_text() if report.exists() else ""
    start = text.find(HAND_WRITTEN)
    return "" if start < 0 else text[start:]


def crash_starts_section(agents: dict[str, Path]) -> list[str]:
    lines = [
        "## The thesis's crash starts under current (LP4, 0.25 m/s at 45 degrees, 1500 s)",
        "",
        "| controller | start | contact | final position error [m] | success |",
        "|---|---|---|---:|---|",
    ]
    berthing = [n for n in agents if EVALUATION_PHASE[n] in ("LP4", "LP4-extended")]
    runs = [(n, False) for n in berthing] + [("classical", False)] + [(n, "gated") for n in berthing]
    for controller, sse in runs:
        source = str(agents.get(controller, controller))
        phase = EVALUATION_PHASE.get(controller, "LP4")
        result = evaluate(source, phase, starts=np.array(CRASH_STARTS), current=THESIS_CURRENT, max_steps=1500, sse=sse)
        name = f"{controller} + gated compensation" if sse else controller
        for start, record in zip(CRASH_STARTS, result.records, strict=True):
            lines.append(
                f"| {name} | {start[:4]} | {'yes' if record['contact'] else 'no'} | "
                f"{num(record['final_position_error_m'])} | {'yes' if record['success'] else 'no'} |"
            )
    return [*lines, ""]


def thesis_sections(agents: dict[str, Path], figures: Path, report_dir: Path) -> list[str]:
    lines = [
        "## The thesis's test starts, side by side",
        "",
        "Each thesis test episode (PPO rows of `thesis_tables.csv`; 1500 s, LP5 2000 s; rows under current "
        "with steady-state compensation, as the thesis) against the bundled agent from the same start. "
        "Columns: min / mean |d_d| [m], min / mean |psi~| [rad].",
        "",
    ]
    figures.mkdir(parents=True, exist_ok=True)
    for name, path in agents.items():
        phase = EVALUATION_PHASE[name]
        rows, plain = thesis_comparison(str(path), phase)
        if not rows:
            continue
        lines += [
            f"### `{name}` on the {phase} test starts",
            "",
            "| table | start (x, y, psi, u) | thesis d_d / psi~ | thesis return | thesis note | ours d_d / psi~ | "
            "our return | our contact | our success |",
            "|---|---|---|---:|---|---|---:|---|---|",
            *rows,
            "",
        ]
        if plain.trajectories:
            harbour = load_phase(phase).harbour
            figure = trajectory_figure(plain.trajectories[0], harbour, title=f"{name}: first thesis start")
            saved = save_figure(figure, figures / f"{name}-thesis-start")
            lines += [f"![{name} trajectory]({os.path.relpath(saved[0], report_dir)})", ""]
    return lines


def comparison_section() -> list[str]:
    return [
        "## PPO, DDPG, TD3 and SAC",
        "",
        "The comparison with the same interaction budget (thesis section 4.4) is in "
        "[algorithms.md](algorithms.md), written by `experiments/training-studies/algorithm_comparison.py`.",
        "",
    ]


if __name__ == "__main__":
    main()
