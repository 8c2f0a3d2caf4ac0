"""Compare two agents episode by episode on the same starts.

    python experiments/agent-analysis/paired_outcomes.py BASE/metrics.csv OTHER/metrics.csv

Two evaluations of one seed (``asvdock evaluate AGENT --episodes N --seed S --out DIR``) run the same
starts, so their difference is best read pairwise: the starts only BASE docks from, the starts only
OTHER docks from, and an exact McNemar test on those two counts (the two-sided binomial test of the
discordant pairs at one half; scipy's ``binomtest``). This prints that for success and for contact.
A gain of a few tenths of a percent, which the two success rates' confidence intervals cannot
separate, is real when the discordant starts fall this unevenly.
"""

from __future__ import annotations

import argparse
import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.stats import binomtest

from asvdock.evaluation.starts import read_starts_file

OUTCOMES = ("success", "contact")


@dataclass(frozen=True)
class PairedOutcome:
    """How one outcome (success or contact) of two evaluations differs over their shared starts."""

    episodes: int
    base_count: int
    other_count: int
    only_base: int
    only_other: int

    @property
    def p_value(self) -> float:
        """Exact two-sided McNemar p-value of the discordant starts (1.0 when there are none)."""
        discordant = self.only_base + self.only_other
        return binomtest(self.only_other, discordant, 0.5).pvalue if discordant else 1.0


@dataclass(frozen=True)
class Evaluation:
    """The starts ``(E, 6)``, targets ``(E, 3)`` and outcome flags of one metrics.csv."""

    starts: np.ndarray
    targets: np.ndarray
    flags: dict[str, np.ndarray]


def read_evaluation(path: Path) -> Evaluation:
    """A metrics.csv written by ``asvdock evaluate --out``; a SystemExit says what is wrong with it."""
    try:
        starts, targets = read_starts_file(path, role="evaluation")
    except (FileNotFoundError, ValueError) as error:
        raise SystemExit(str(error)) from error
    with path.open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    if missing := [column for column in OUTCOMES if column not in rows[0]]:
        raise SystemExit(f"evaluation {path}: lacks the column {missing[0]!r} of an evaluation's metrics.csv")
    flags = {column: np.array([row[column] == "True" for row in rows]) for column in OUTCOMES}
    return Evaluation(starts, targets, flags)


def check_same_starts(base: Evaluation, other: Evaluation) -> None:
    """A SystemExit unless both evaluations ran the same starts and targets in the same order."""
    if len(base.starts) != len(other.starts):
        raise SystemExit(
            f"the evaluations hold {len(base.starts)} and {len(other.starts)} episodes: not the same starts"
        )
    same = np.all(base.starts == other.starts, axis=1) & np.all(base.targets == other.targets, axis=1)
    if not same.all():
        raise SystemExit(f"episode {int(np.flatnonzero(~same)[0])} starts differently: not the same starts")


def paired_outcome(base: np.ndarray, other: np.ndarray) -> PairedOutcome:
    """Count where one outcome's flags are true in either of two evaluations of the same starts."""
    return PairedOutcome(
        episodes=len(base),
        base_count=int(base.sum()),
        other_count=int(other.sum()),
        only_base=int((base & ~other).sum()),
        only_other=int((other & ~base).sum()),
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("base", type=Path)
    parser.add_argument("other", type=Path)
    args = parser.parse_args()
    base, other = read_evaluation(args.base), read_evaluation(args.other)
    check_same_starts(base, other)
    for column in OUTCOMES:
        outcome = paired_outcome(base.flags[column], other.flags[column])
        print(
            f"{column}: base {outcome.base_count} / {outcome.episodes} ({outcome.base_count / outcome.episodes:.2%}), "
            f"other {outcome.other_count} ({outcome.other_count / outcome.episodes:.2%}); "
            f"only base {outcome.only_base}, only other {outcome.only_other}, "
            f"exact McNemar p = {outcome.p_value:.2g}"
        )


if __name__ == "__main__":
    main()
