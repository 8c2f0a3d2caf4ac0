"""An agent behind the contact shield with other settings (docs/evaluation.md).

    python experiments/training-studies/shield_settings.py LP3 --settings candidates=0,retreat_after_s=none \
        retreat_after_s=none retreat_after_s=30,retreat_m=20 defaults
    python experiments/training-studies/shield_settings.py LP5 --settings candidates=0,retreat_after_s=none \
        retreat_after_s=none retreat_after_s=30,retreat_m=20 defaults
    python experiments/training-studies/shield_settings.py LP4 --current 0.25 45 --settings station_keeping=false,retreat_after_s=none \
        retreat_after_s=none retreat_after_s=30,retreat_m=20 defaults
    python experiments/training-studies/shield_settings.py LP5 --current 0.25 45 --settings station_keeping=false,retreat_after_s=none \
        retreat_after_s=none retreat_after_s=30,retreat_m=20 defaults
    python experiments/training-studies/shield_settings.py LP3 --settings escape=false defaults   # also LP2-a, LP2-eta
    python experiments/training-studies/shield_settings.py LP4 --current 0.25 45 --settings escape=false defaults   # also LP5

Each setting is a comma-separated list of ``ContactShield`` keywords (``candidates=0``: no perturbations,
the backup manoeuvre alone; ``none``, ``true``, ``false`` as in Python), or ``defaults``. The agent runs
on its evaluation phase over the same seeded starts for every setting (300 validation starts of
``--seed 1`` by default).
"""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from asvdock.agents.files import load_agent
from asvdock.evaluation.rollout import evaluate

WORDS = {"none": None, "true": True, "false": False}


def shield_keywords(setting: str) -> dict[str, Any]:
    """``ContactShield`` keywords of one setting, e.g. ``"candidates=16,perturbation=1.2"``."""
    keywords: dict[str, Any] = {}
    for item in setting.split(","):
        if item == "defaults":
            continue
        key, _, value = item.partition("=")
        if not value:
            raise SystemExit(f"setting {item!r} is not KEY=VALUE")
        keywords[key] = WORDS[value.lower()] if value.lower() in WORDS else float(value)
    if "candidates" in keywords:
        keywords["candidates"] = int(keywords["candidates"])
    return keywords


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("agent")
    parser.add_argument("--settings", nargs="+", default=["candidates=0", "defaults"])
    parser.add_argument("--current", nargs=2, type=float, metavar=("SPEED", "DIRECTION"))
    parser.add_argument("--episodes", type=int, default=300)
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    phase = load_agent(args.agent).evaluation_phase
    current = None if args.current is None else (args.current[0], float(np.deg2rad(args.current[1])))
    print(f"{args.agent} on {phase}, {args.episodes} starts of seed {args.seed}, current {args.current}")
    print("| setting | success | contact | speed violation | shield stepped in |")
    print("|---|---:|---:|---:|---:|")
    for setting in args.settings:
        shield = shield_keywords(setting) or True
        s = evaluate(args.agent, phase, episodes=args.episodes, seed=args.seed, current=current, shield=shield).summary
        print(
            f"| {setting} | {100 * s['success_rate']:.1f} % | {100 * s['contact_rate']:.1f} % | "
            f"{100 * s['violation_rate']:.1f} % | {100 * s['shielded_rate']:.1f} % |",
            flush=True,
        )


if __name__ == "__main__":
    main()
