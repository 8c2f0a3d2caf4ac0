"""Share of a training config's starts that replay a start of its ``replay_file``.

``replay_fraction`` is the share of draws; where the phase redraws many of its other draws (LP3's
far ones, LP5's unsafe sea starts) the share of starts is larger. A start counts as replayed when it
lies within the jitter of a replayed state and has that state's velocity::

    python experiments/agent-analysis/replay_share.py experiments/training-studies/configs/lp3-near-field-replay.toml \\
        experiments/training-studies/configs/lp2-eta-precise-replay.toml

Run from the directory the configs' ``replay_file`` paths are relative to (the repository root).
"""

from __future__ import annotations

import argparse

import numpy as np

from asvdock.model.geometry import wrap_angle
from asvdock.rl.config import config_phase, load_train_config
from asvdock.sim.simulator import DockingSimulator


def replayed_share(config_path: str, starts: int, seed: int) -> float:
    phase = config_phase(load_train_config(config_path))
    if not phase.start.replay_states:
        raise SystemExit(f"{config_path}: no replay_file")
    eta, nu_r, *_ = DockingSimulator(phase, starts).sample_starts(np.random.default_rng(seed), starts)
    states = np.array(phase.start.replay_states)
    position, heading = phase.start.replay_jitter
    near = np.abs(eta[:, None, :2] - states[None, :, :2]).max(axis=2) <= position
    turned = np.abs(wrap_angle(eta[:, None, 2] - states[None, :, 2])) <= heading
    moving = np.all(nu_r[:, None, :] == states[None, :, 3:], axis=2)
    return float(np.mean(np.any(near & turned & moving, axis=1)))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("configs", nargs="+")
    parser.add_argument("--starts", type=int, default=4000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    for path in args.configs:
        print(f"{path}: {replayed_share(path, args.starts, args.seed):.1%} of {args.starts} starts replayed")


if __name__ == "__main__":
    main()
