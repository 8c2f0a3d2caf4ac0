"""Copy trained agents into the package (``src/asvdock/data/agents``) under their bundled names.

    python experiments/history/bundle_agents.py --runs runs [--only LP4-current ...]

Which run becomes which bundled agent is the table below; experiments/history/results-2026-12-20.md says the
same. Agents trained on a variant phase get ``evaluate_on`` (the thesis phase they
vary) in their metadata, so that ``asvdock evaluate LP5`` judges them on LP5.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from asvdock.agents.files import load_agent
from asvdock.util.config import data_path

BUNDLE = {
    "LP1-a": ("lp1-a-precise-sdd1/agent.safetensors", "LP1-a"),
    "LP1-a-smooth": ("lp1-a-precise-smooth/agent.safetensors", "LP1-a"),
    "LP1-a-thesis": ("bundle/LP1-a/agent.safetensors", None),
    "LP1-eta": ("lp1-eta-precise/agent.safetensors", "LP1-eta"),
    "LP1-eta-smooth": ("lp1-eta-precise-smooth/agent.safetensors", "LP1-eta"),
    "LP1-eta-thesis": ("bundle/LP1-eta/agent.safetensors", None),
    "LP2-a": ("lp2-a-precise-replay/agent.safetensors", "LP2-a"),
    "LP2-a-thesis": ("bundle/LP2-a/agent.safetensors", None),
    "LP2-eta": ("lp2-eta-precise-replay/agent.safetensors", "LP2-eta"),
    "LP2-eta-thesis": ("bundle/LP2-eta/agent.safetensors", None),
    "LP3": ("lp3-near-field-replay-3/agent.safetensors", "LP3"),
    "LP3-thesis": ("bundle/LP3/agent.safetensors", None),
    "LP3-precise": ("bundle/LP3-precise/agent.safetensors", "LP3"),
    "LP4": ("lp4-brake/agent.safetensors", "LP4"),
    "LP4-current": ("lp4-approach-3-sdd1-ddot4/agent.safetensors", "LP4"),
    "LP4-precise": ("lp4-precise/agent.safetensors", "LP4"),
    "LP4-thesis": ("bundle/LP4/agent.safetensors", None),
    "LP4-penalty": ("lp4-penalty-strong/agent.safetensors", "LP4-penalty"),
    "LP4-penalty-thesis": ("bundle/LP4-penalty/agent.safetensors", None),
    "LP4-extended": ("lp4-extended-precise/agent.safetensors", "LP4-extended"),
    "LP5": ("lp5-tanh-floor/agent.safetensors", "LP5"),
    "LP5-precise": ("lp5-precise-3M.safetensors", "LP5"),
    "LP5-replay": ("lp5-brake-replay-3/agent.safetensors", "LP5"),
    "LP5-thesis": ("bundle/LP5/agent.safetensors", None),
}
"""Bundled name -> (agent file under --runs, thesis phase to evaluate on if trained on a variant).

Every run comes from a committed config (the first line of each names its command):

- ``runs/bundle``: ``asvdock curriculum --config experiments/training-studies/configs/bundled-agents.toml --out runs/bundle`` (the
  thesis phases), then ``experiments/training-studies/configs/precise-agents.toml`` into the same directory (LP3-precise);
- ``runs/lp4-precise`` (bundled as LP4-precise, the agent docs/explain.md analyses) and
  ``runs/lp5-precise``: ``asvdock train --config experiments/training-studies/configs/lp4-precise.toml`` and ``experiments/training-studies/configs/lp5-precise.toml``.
  ``lp5-precise-3M.safetensors`` is the agent the LP5 run wrote at its configured 3 M steps, copied
  aside before the run was continued (``--resume --steps 6000000``), which scored lower on 200
  seeded starts (84.0 % against 85.5 %);
- ``runs/lp4-precise-fine`` (it berths from the LP2 starts better than any agent trained on LP2-eta
  before start replay, and than LP4-brake; ``runs/lp2-eta-precise-replay`` from it, with the starts
  it failed replayed, is bundled as LP2-eta), ``runs/lp4-penalty-strong``, ``runs/lp4-extended-precise``
  (then ``--resume --steps 6000000``),
  ``runs/lp1-eta-precise`` (then ``--resume --steps 6000000``), ``runs/lp1-eta-precise-smooth``,
  ``runs/lp1-a-precise``, then ``runs/lp1-a-precise-sdd1`` (from it, bundled as LP1-a),
  ``runs/lp3-precise-sdd2-lr1e-4`` (from ``runs/bundle/LP3-precise``), then ``runs/lp3-precise-sdd1-lr1e-4``
  (from it),
  ``runs/lp1-a-precise-smooth`` and ``runs/lp2-a-precise`` (then ``runs/lp2-a-precise-replay`` from it,
  from ``experiments/training-studies/configs/``, bundled as LP2-a): ``asvdock train
  --config configs/<run name>.toml --out runs/<run name>``;
- from ``experiments/training-studies/configs/`` the same way: ``runs/lp3-near-field`` (from ``runs/lp3-precise-sdd1-lr1e-4``,
  then ``--resume --steps 4000000``, ``6000000`` and ``8000000``), then ``runs/lp3-near-field-replay`` from
  it (then ``--resume --steps 40000000``), then ``runs/lp3-near-field-replay-2`` and ``-replay-3`` in turn
  (the replayed starts, ``experiments/training-studies/configs/lp3-failed-starts*.csv``, come from the evaluations their
  configs name), bundled as LP3; ``runs/lp4-near-field`` (from ``runs/lp4-precise-fine``), then
  ``runs/lp4-near-field-sdd2`` (then ``--resume --steps 4000000``) and ``runs/lp4-brake`` from it, bundled
  as LP4; ``runs/lp5-near-field`` (from ``runs/lp5-precise-seed2``), then ``runs/lp5-brake`` from it
  (then ``--resume --steps 5000000``), then ``runs/lp5-brake-bounded-explore`` from that (then
  ``--resume --steps 6000000``), then ``runs/lp5-brake-replay`` from that, ``runs/lp5-brake-replay-2``
  and ``-replay-3`` in turn (the replayed starts, ``experiments/training-studies/configs/lp5-failed-starts*.csv``, come
  from the evaluations the configs name), bundled as LP5 until 2026-12-18 and now as LP5-replay; the LP5 agent
  bundled before these is kept as LP5-precise; ``runs/lp5-speed-critic`` (from LP5-replay's agent file,
  ``init_from = "LP5-replay"``), then ``runs/lp5-tanh-floor`` from it (then ``--resume --steps 40000000``),
  bundled as LP5;
  ``runs/lp4-approach-3`` (from the bundled LP4's agent file, ``init_from = "LP4"``), then
  ``runs/lp4-approach-3-sdd1-ddot4`` from it, bundled as LP4-current.
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=Path, default=Path("runs"))
    parser.add_argument("--only", nargs="+", choices=sorted(BUNDLE), help="bundle only these names")
    args = parser.parse_args()
    folder = data_path("agents")
    folder.mkdir(parents=True, exist_ok=True)
    for name, (run, evaluate_on) in BUNDLE.items():
        if args.only and name not in args.only:
            continue
        agent = load_agent(args.runs / run)
        if evaluate_on:
            agent.metadata["evaluate_on"] = evaluate_on
        path = agent.save(folder / f"{name}.safetensors")
        print(f"{name}: {args.runs / run} ({agent.metadata['trained_steps']:,} steps) -> {path}")


if __name__ == "__main__":
    main()
