"""The median final position error per berth heading of one or more evaluations.

    python experiments/agent-analysis/final_error_by_heading.py DIR/metrics.csv [...]

LP2, LP4 and LP5 draw the berth heading from two (spec section 7), and an agent may come to rest at a
different point for each: the median over all episodes then flips with the share of each heading among
the starts. For each file this prints, per target heading, the successful episodes and their median
final position error [m], and the failed episodes without contact (ships that came to rest, or arrived,
outside the tolerance) and theirs (``asvdock evaluate ... --out DIR`` writes the metrics.csv).
"""

from __future__ import annotations

import argparse
import csv
from collections import defaultdict
from pathlib import Path

import numpy as np


def errors_by_heading(path: Path, outcome: str = "success") -> dict[float, list[float]]:
    """Final position errors [m] of a metrics.csv's episodes by target heading [rad]: the successful ones
    (``outcome="success"``) or the failed ones without contact (``"missed"``)."""
    by_heading: dict[float, list[float]] = defaultdict(list)
    with path.open(newline="") as handle:
        for row in csv.DictReader(handle):
            success = row["success"] == "True"
            if success if outcome == "success" else not success and row["contact"] != "True":
                by_heading[round(float(row["target_psi"]), 4)].append(float(row["final_position_error_m"]))
    return dict(sorted(by_heading.items()))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("metrics", type=Path, nargs="+")
    for path in parser.parse_args().metrics:
        missed = errors_by_heading(path, "missed")
        for heading, errors in errors_by_heading(path).items():
            line = (
                f"{path}: target heading {heading:+.4f} rad: {len(errors)} successes, median {np.median(errors):.3f} m"
            )
            if missed.get(heading):
                line += f"; {len(missed[heading])} failed without contact, median {np.median(missed[heading]):.3f} m"
            print(line)


if __name__ == "__main__":
    main()
