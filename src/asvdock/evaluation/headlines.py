"""The headline figures of the shipped agents in ``data/agents/manifest.toml``.

``python -m asvdock.evaluation.headlines`` evaluates every shipped agent on 500 seeded starts (seed 0) of
the phase it is judged on, the starts of ``asvdock evaluate NAME --episodes 500 --seed 0`` and of the
tables of docs/results.md, and writes its success and contact rates [%] and median final position error
[m] into the manifest's ``headline`` tables (atomically; the rest of the file is left as it is).
"""

from __future__ import annotations

import argparse
import re
import sys
import time
from pathlib import Path

from asvdock.agents.registry import ShippedAgent, manifest
from asvdock.evaluation.rollout import evaluate
from asvdock.util.config import data_path
from asvdock.util.files import write_text_atomically

EPISODES = 500
SEED = 0


def headline(agent: ShippedAgent, episodes: int = EPISODES, seed: int = SEED) -> dict[str, float]:
    """The headline figures of a shipped agent on the phase it is judged on (:func:`figures`)."""
    return figures(agent.name, agent.judged_on, episodes, seed)


def figures(controller: str, phase: str, episodes: int = EPISODES, seed: int = SEED) -> dict[str, float]:
    """Success, contact and speed-violation rates [%] and median final position error [m] of ``controller``
    (a name or an agent file) on ``episodes`` seeded starts of ``phase``."""
    summary = evaluate(controller, phase, episodes=episodes, seed=seed).summary
    return {
        "success_percent": round(100 * summary["success_rate"], 1),
        "contact_percent": round(100 * summary["contact_rate"], 1),
        "speeding_percent": round(100 * summary["violation_rate"], 1),
        "median_final_error_m": round(summary["final_position_error_m"]["median"], 3),
    }


def with_headlines(text: str, figures: dict[str, dict[str, float]]) -> str:
    """``text`` of a manifest with each agent's ``headline`` table set to ``figures[name]`` (inline table)."""
    blocks = re.split(r"(?m)^(?=\[\[)", text)
    for index, block in enumerate(blocks):
        name = re.search(r'(?m)^name = "([^"]+)"', block)
        if not block.startswith("[[agent]]") or name is None or name.group(1) not in figures:
            continue
        inline = ", ".join(f"{key} = {value}" for key, value in figures[name.group(1)].items())
        block = re.sub(r"(?m)^headline = .*\n", "", block).rstrip("\n")
        blocks[index] = f"{block}\nheadline = {{ {inline} }}\n\n"
    return "".join(blocks)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=EPISODES)
    parser.add_argument("--seed", type=int, default=SEED)
    parser.add_argument("--agents", nargs="*", help="Versioned names (default: every shipped agent)")
    args = parser.parse_args(argv)
    agents = manifest().agents
    names = args.agents or list(agents)
    figures = {}
    for number, name in enumerate(names, 1):
        started = time.perf_counter()
        figures[name] = headline(agents[name], args.episodes, args.seed)
        print(f"[{number}/{len(names)}] {name}: {figures[name]} ({time.perf_counter() - started:.0f} s)", flush=True)
    path = Path(data_path("agents", "manifest.toml"))
    write_text_atomically(path, with_headlines(path.read_text(), figures))
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
