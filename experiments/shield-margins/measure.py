"""The contact shield under model error and noisy sensing: its contact rate with and without a margin.

Usage (from the repository root; about 5 min per condition on one core):

    python experiments/shield-margins/measure.py OUT [--episodes 50] [--agent LP4]

For each condition (nominal; model error F = 0.4; GNSS noise 1 m with heading noise 1 deg and the observer;
both) and shield margin (0 and 0.5 m), the agent runs behind the shield on the same seeded LP4 starts
(``asvdock.evaluation.rollout.evaluate``, seed 0). Each run's summary is written to ``OUT/NAME.json`` as it
ends (a rerun skips the runs already there), and ``OUT/table.md`` holds the table of all of them.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from asvdock.evaluation.rollout import evaluate, json_ready
from asvdock.util.files import write_text_atomically

SENSING = {"gnss_sigma_m": 1.0, "heading_sigma_deg": 1.0}
CONDITIONS = {
    "nominal": {},
    "model-error-0.4": {"model_error": 0.4},
    "gnss-1m": {"sensing": SENSING},
    "model-error-0.4-gnss-1m": {"model_error": 0.4, "sensing": SENSING},
}
MARGINS = (0.0, 0.5)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path)
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument("--agent", default="LP4")
    args = parser.parse_args()
    rows = []
    for name, options in CONDITIONS.items():
        for margin in MARGINS:
            path = args.out / f"{name}-margin-{margin:g}.json"
            if not path.exists():
                result = evaluate(
                    args.agent, "LP4", episodes=args.episodes, seed=0, shield={"margin_m": margin}, **options
                )
                record = {"condition": name, "margin_m": margin, "options": options, "summary": result.summary}
                write_text_atomically(path, json.dumps(json_ready(record), indent=2) + "\n")
                print(f"wrote {path}", flush=True)
            rows.append(json.loads(path.read_text()))
    lines = [
        "| condition | shield margin [m] | success | contact | speeding | shielded episodes |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for row in rows:
        s = row["summary"]
        lines.append(
            f"| {row['condition']} | {row['margin_m']:g} | {s['success_rate']:.0%} | {s['contact_rate']:.0%} "
            f"| {s['violation_rate']:.0%} | {s['shielded_rate']:.0%} |"
        )
    write_text_atomically(args.out / "table.md", "\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
