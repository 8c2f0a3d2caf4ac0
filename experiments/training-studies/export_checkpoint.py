"""Export a training checkpoint as an agent file, to evaluate a run part-way (asvdock.rl.runner.export_checkpoint).

    python experiments/training-studies/export_checkpoint.py runs/NAME/checkpoints/step-000009142272 /tmp/at-9M.safetensors
    asvdock evaluate /tmp/at-9M.safetensors --phase LP5 --episodes 1000 --seed 1

A run keeps only its newest checkpoints; the part-way figures in experiments/training-studies/configs/README.md come
from checkpoints copied aside while the run trained, each folder with its run's ``config.json`` given
by ``--config``.
"""

from __future__ import annotations

import argparse

from asvdock.rl.runner import export_checkpoint


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("checkpoint", help="a checkpoint folder, DIR/checkpoints/step-N")
    parser.add_argument("out", help="the agent file to write (.safetensors)")
    parser.add_argument("--config", help="the run's config.json (default: that of the run holding the checkpoint)")
    args = parser.parse_args()
    print(export_checkpoint(args.checkpoint, args.out, args.config))


if __name__ == "__main__":
    main()
