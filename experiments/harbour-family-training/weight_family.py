"""Copy a harbour set with one family's harbours repeated, so that a harbour drawn uniformly per episode falls
in that family more often (README.md, evolve 2: the convex harbours, Trondheim's kind, twice).

    python experiments/harbour-family-training/weight_family.py SET OUT --family convex --copies 2

Each extra copy is the same harbour file under a new name (``NAME-copy``, ``NAME-copy2``, ...: names are unique
in a batch) with its own row in OUT/index.csv.
"""

from __future__ import annotations

import argparse
import csv
import re
import shutil
from pathlib import Path


def weight_family(source: Path, out: Path, family: str, copies: int) -> int:
    """Write the weighted set into ``out``; returns its number of harbours."""
    with (source / "index.csv").open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    out.mkdir(parents=True, exist_ok=False)
    extra = []
    for row in rows:
        shutil.copy(source / row["file"], out / row["file"])
        if row["family"] != family:
            continue
        text = (source / row["file"]).read_text()
        for copy in range(1, copies):
            name = f"{row['name']}-copy{'' if copy == 1 else copy}"
            renamed, count = re.subn(rf'^name = "{re.escape(row["name"])}"$', f'name = "{name}"', text, flags=re.M)
            if count != 1:
                raise ValueError(f'{row["file"]}: no line name = "{row["name"]}"')
            (out / f"{name}.toml").write_text(renamed)
            extra.append({**row, "file": f"{name}.toml", "name": name})
    with (out / "index.csv").open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]), lineterminator="\n")
        writer.writeheader()
        writer.writerows(rows + extra)
    return len(rows) + len(extra)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("source", type=Path, help="harbour set (folder with index.csv)")
    parser.add_argument("out", type=Path, help="new folder")
    parser.add_argument("--family", default="convex")
    parser.add_argument("--copies", type=int, default=2, help="times each harbour of the family appears")
    args = parser.parse_args()
    print(f"{weight_family(args.source, args.out, args.family, args.copies)} harbours in {args.out}")


if __name__ == "__main__":
    main()
