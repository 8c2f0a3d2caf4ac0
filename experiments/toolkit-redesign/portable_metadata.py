"""Rewrite the shipped agents' metadata without the training machine's paths (issue 28, 2026-12-21).

    python experiments/toolkit-redesign/portable_metadata.py

The weights are not touched: every file keeps its ``tensor_sha256``, which this script checks. A run of
the thesis curriculum (``runs/bundle/<PHASE>``, experiments/training-studies/configs/bundled-agents.toml) that a shipped agent started
from is recorded as the thesis agent it shipped as (``LP4-thesis-v1``); every other path keeps only its
run or file name (:func:`asvdock.agents.files.portable_reference`). The new file digests replace the old
ones in the manifest and in the scorecards (``docs/scorecards``), whose figures do not change with the
metadata.
"""

from __future__ import annotations

import json
from pathlib import Path, PurePosixPath

from safetensors import safe_open
from safetensors.torch import load_file

from asvdock.agents.files import write_agent_file
from asvdock.agents.registry import manifest
from asvdock.util.files import file_sha256 as sha256_of

REPOSITORY = Path(__file__).resolve().parents[2]


def thesis_run_as_agent(value: str) -> str:
    """``.../bundle/LP4`` (the thesis curriculum's run) -> ``LP4-thesis-v1``; other values unchanged."""
    path = PurePosixPath(value)
    return f"{path.name}-thesis-v1" if path.parent.name == "bundle" else value


def rewrite(path: Path) -> tuple[str, str]:
    with safe_open(path, "np") as handle:
        metadata = json.loads(handle.metadata()["asvdock"])
    before, digest = sha256_of(path), metadata["tensor_sha256"]
    config = metadata.get("config") or {}
    if isinstance(config.get("init_from"), str):
        config["init_from"] = thesis_run_as_agent(config["init_from"])
    write_agent_file(path, load_file(path), metadata)
    with safe_open(path, "np") as handle:
        if json.loads(handle.metadata()["asvdock"])["tensor_sha256"] != digest:
            raise SystemExit(f"{path}: the weights changed")
    return before, sha256_of(path)


def main() -> None:
    replaced = {}
    for agent in manifest().agents.values():
        before, after = rewrite(agent.path)
        replaced[before] = after
        print(f"{agent.name}: {before[:12]} -> {after[:12]}")
    targets = [
        REPOSITORY / "src/asvdock/data/agents/manifest.toml",
        *sorted((REPOSITORY / "docs/scorecards").glob("*.json")),
    ]
    for target in targets:
        text = target.read_text()
        new = text
        for before, after in replaced.items():
            new = new.replace(before, after)
        if new != text:
            target.write_text(new)
            print(f"updated {target.relative_to(REPOSITORY)}")


if __name__ == "__main__":
    main()
