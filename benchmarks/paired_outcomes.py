"""Compare two agents episode by episode on the same starts.

    python benchmarks/paired_outcomes.py BASE/metrics.csv OTHER/metrics.csv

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

from scipy.stats import binomtest

START_COLUMNS = ("episode", "start_x", "start_y", "start_psi", "start_u", "target_x", "target_y", "target_psi")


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


def read_outcomes(path: Path) -> list[dict[str, str]]:
    """The rows of a metrics.csv written by ``asvdock evaluate --out``."""
    with path.open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    if not rows:
        raise SystemExit(f"{path}: no episodes")
    missing = {"success", "contact", *START_COLUMNS} - set(rows[0])
    if missing:
        raise SystemExit(f"{path}: not an asvdock metrics.csv (missing columns: {', '.join(sorted(missing))})")
    return rows


def paired_outcome(base: list[dict[str, str]], other: list[dict[str, str]], column: str) -> PairedOutcome:
    """Count where ``column`` ("success" or "contact") is true in either evaluation; both must hold the
    same starts in the same order, else a SystemExit names the first that differs."""
    if len(base) != len(other):
        raise SystemExit(f"the evaluations hold {len(base)} and {len(other)} episodes: not the same starts")
    for base_row, other_row in zip(base, other, strict=True):
        if any(base_row[key] != other_row[key] for key in START_COLUMNS):
            raise SystemExit(f"episode {base_row['episode']} starts differently: not the same starts")
    base_flags = [row[column] == "True" for row in base]
    other_flags = [row[column] == "True" for row in other]
    pairs = list(zip(base_flags, other_flags, strict=True))
    return PairedOutcome(
        episodes=len(pairs),
        base_count=sum(base_flags),
        other_count=sum(other_flags),
        only_base=sum(b and not o for b, o in pairs),
        only_other=sum(o and not b for b, o in pairs),
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("base", type=Path)
    parser.add_argument("other", type=Path)
    args = parser.parse_args()
    base, other = read_outcomes(args.base), read_outcomes(args.other)
    for column in ("success", "contact"):
        outcome = paired_outcome(base, other, column)
        print(
            f"{column}: base {outcome.base_count} / {outcome.episodes} ({outcome.base_count / outcome.episodes:.2%}), "
            f"other {outcome.other_count} ({outcome.other_count / outcome.episodes:.2%}); "
            f"only base {outcome.only_base}, only other {outcome.only_other}, "
            f"exact McNemar p = {outcome.p_value:.2g}"
        )


if __name__ == "__main__":
    main()
