"""The classical controller with path planning on generated harbours (docs/harbours.md, "Path planning").

Two start sets per berth, each episode to that berth's LP4 target:

* ``lp4``: ``--starts`` starts of LP4's own distribution (within 400 m of the berth), without the generator's
  straight-approach filter;
* ``detour``: ``--detours`` starts anywhere in the water that need a detour (the path the guidance plans to
  the approach side it picks has a turning point: behind a pier or a moored ship), drawn uniformly
  over the water's bounding box with a uniform heading and zero speed, kept where the safety hull is at least
  :data:`CLEARANCE` inside the free water.

    python experiments/planning/detour_starts.py HARBOUR_DIR --starts 12 --detours 8 --seed 0 --out detours.csv

Writes one row per episode (set, harbour, family, berth, start, detour, success, contact) and prints the
table per family.
"""

from __future__ import annotations

import argparse
import csv
import time
from pathlib import Path

import numpy as np
import shapely

from asvdock.control.gains import ControllerGains
from asvdock.control.guidance import ApproachGuidance
from asvdock.control.planning import hull_reach
from asvdock.envs.common import build_simulator
from asvdock.evaluation.rollout import evaluate
from asvdock.model.geometry import body_to_world
from asvdock.model.harbour import Harbour, load_harbour
from asvdock.model.vessel import load_vessel
from asvdock.sim.phase import Phase, load_phase

CLEARANCE = 5.0
"""[m] A detour start's safety hull lies at least this far inside the free water."""


def needs_detour(guidance: ApproachGuidance, poses: np.ndarray, targets: np.ndarray) -> np.ndarray:
    """``(N,)`` True where the path the guidance plans from ``poses`` ``(N, 3)`` [m, m, rad] (to the approach
    side it picks) has a turning point."""
    _, routes = guidance._choose_side(poses, targets)
    return np.array([len(route) > 0 for route in routes], dtype=bool)


def detour_starts(
    harbour: Harbour, guidance: ApproachGuidance, target: np.ndarray, count: int, rng: np.random.Generator
) -> np.ndarray:
    """Up to ``count`` starts ``(k, 6)`` anywhere in the water that need a detour to ``target`` (5000 draws)."""
    vessel, free = load_vessel(), harbour.free_water().buffer(-CLEARANCE)
    low, high = harbour.docking_area.vertices.min(axis=0), harbour.docking_area.vertices.max(axis=0)
    poses = np.column_stack([rng.uniform(low, high, size=(5000, 2)), rng.uniform(-np.pi, np.pi, 5000)])
    hulls = shapely.polygons(body_to_world(vessel.safety_hull, poses))
    poses = poses[shapely.covers(free, hulls)]
    targets = np.broadcast_to(target, (len(poses), 3))
    kept = poses[needs_detour(guidance, poses, targets)][:count]
    return np.hstack([kept, np.zeros((len(kept), 3))])


def berth_target(phase: Phase) -> np.ndarray:
    """The LP4 target pose ``(3,)`` [m, m, rad] of the phase's berth (its first draw)."""
    sim = build_simulator(phase, 1, None, None, None)
    sim.reset(np.random.default_rng(0))
    return sim.target[0].copy()


def run(folder: Path, starts: int, detours: int, seed: int, max_steps: int) -> list[dict]:
    """Every episode of both sets in every harbour of ``folder`` (its index.csv)."""
    with (folder / "index.csv").open(newline="") as handle:
        index = list(csv.DictReader(handle))
    reach, rows = hull_reach(load_vessel()), []
    for number, entry in enumerate(index):
        harbour = load_harbour(folder / entry["file"])
        guidance = ApproachGuidance(harbour, ControllerGains(), harbour.speed_limit, 1.0, reach)
        for berth in range(len(harbour.berths)):
            phase = load_phase("LP4", harbour=harbour, overrides={"target": {"berth": berth}})
            target = berth_target(phase)
            anywhere = detour_starts(harbour, guidance, target, detours, np.random.default_rng([seed, number, berth]))
            runs = {"lp4": {"episodes": starts, "seed": seed}}
            if len(anywhere):
                runs["detour"] = {"starts": anywhere, "targets": np.broadcast_to(target, (len(anywhere), 3))}
            for name, chosen in runs.items():
                began = time.perf_counter()
                result = evaluate("classical", phase, max_steps=max_steps, **chosen)
                rows += episode_rows(result.records, guidance, name, entry, berth)
                docked = sum(r["success"] for r in result.records)
                print(
                    f"{entry['name']} berth {berth} {name}: {docked}/{len(result.records)} docked "
                    f"({time.perf_counter() - began:.0f} s)",
                    flush=True,
                )
    return rows


def episode_rows(records: list[dict], guidance: ApproachGuidance, name: str, entry: dict, berth: int) -> list[dict]:
    """One output row per episode record."""
    start = np.array([[r["start_x"], r["start_y"], r["start_psi"]] for r in records])
    target = np.array([[r["target_x"], r["target_y"], r["target_psi"]] for r in records])
    detour = needs_detour(guidance, start, target)
    keys = ("start_x", "start_y", "start_psi", "success", "contact", "final_position_error_m")
    return [
        {"set": name, "harbour": entry["name"], "family": entry["family"], "berth": berth, "detour": int(bend)}
        | {key: (int(r[key]) if key in ("success", "contact") else r[key]) for key in keys}
        for r, bend in zip(records, detour, strict=True)
    ]


def table(rows: list[dict]) -> str:
    """Success and contact per start set and family."""
    lines = ["| set | family | episodes | need a detour | docked | contact |", "|---|---|---|---|---|---|"]
    for name in ("lp4", "detour"):
        for family in [*sorted({row["family"] for row in rows}), "all"]:
            chosen = [row for row in rows if row["set"] == name and family in ("all", row["family"])]
            if chosen:
                lines.append(
                    f"| {name} | {family} | {len(chosen)} | {sum(r['detour'] for r in chosen)} | "
                    f"{_share(chosen, 'success')} | {_share(chosen, 'contact')} |"
                )
    return "\n".join(lines)


def _share(rows: list[dict], key: str) -> str:
    count = sum(row[key] for row in rows)
    return f"{count} ({count / len(rows):.1%})"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", type=Path)
    parser.add_argument("--starts", type=int, default=12, help="LP4 starts per berth")
    parser.add_argument("--detours", type=int, default=8, help="Detour starts per berth")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--max-steps", type=int, default=3000, help="Episode length [s]")
    parser.add_argument("--out", type=Path, default=Path("detours.csv"))
    args = parser.parse_args()
    began = time.perf_counter()
    rows = run(args.folder, args.starts, args.detours, args.seed, args.max_steps)
    with args.out.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]), lineterminator="\n")
        writer.writeheader()
        writer.writerows(rows)
    print(table(rows))
    print(f"{len(rows)} episodes in {time.perf_counter() - began:.0f} s; wrote {args.out}")


if __name__ == "__main__":
    main()
