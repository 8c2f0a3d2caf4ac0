"""Callbacks that run inside Stable-Baselines3's training loop: checkpoints, progress bar, run state."""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import VecNormalize

from asvdock.rl.checkpoints import export_agent, save_checkpoint
from asvdock.rl.config import TrainConfig


# --------------------------------------------------------------------------- callbacks
class RunCallback(BaseCallback):
    """Checkpoints every ``checkpoint_every`` interactions and shows a progress bar with recent return.

    PPO checkpoints when the rollout after the one that crossed the interval starts, that is after
    that rollout's update, so that a resumed run continues at an update boundary with nothing lost
    (the checkpoint's resume state, :func:`asvdock.rl.checkpoints.resume_state`, is taken there too,
    and so is the final one after ``learn`` returns: the resumed run is the uninterrupted one);
    off-policy algorithms at the step that crosses it. No interval checkpoint is taken at the run's
    last step, where the final one (:meth:`checkpoint`, by the runner) follows: each checkpoint is
    at a new step count, and none is ever written over another."""

    def __init__(
        self, venv: VecNormalize, run_dir: Path, config: TrainConfig, state: dict[str, Any], progress: bool
    ) -> None:
        super().__init__()
        self.venv, self.run_dir, self.config, self.state = venv, run_dir, config, state
        self.next_checkpoint = 0
        self.written_at: int | None = None
        self.progress = progress
        self.bar = None
        self.segment_start = time.monotonic()

    def _on_training_start(self) -> None:
        self.next_checkpoint = self.model.num_timesteps + self.config.checkpoint_every
        if self.progress:
            from tqdm.auto import tqdm

            self.bar = tqdm(
                total=self.config.steps,
                initial=self.model.num_timesteps,
                unit="step",
                unit_scale=True,
                desc=f"{self.config.phase} {self.config.algo}",
                file=sys.stderr,
            )

    def _on_step(self) -> bool:
        if self.bar is not None:
            self.bar.update(self.training_env.num_envs)
            if self.n_calls % 50 == 0 and self.model.ep_info_buffer:
                self.bar.set_postfix(mean_return=f"{np.mean([e['r'] for e in self.model.ep_info_buffer]):.0f}")
        steps = self.model.num_timesteps
        if not isinstance(self.model, PPO) and self.next_checkpoint <= steps < self.config.steps:
            self.checkpoint()
        return True

    def _on_rollout_start(self) -> None:
        if isinstance(self.model, PPO) and self.next_checkpoint <= self.model.num_timesteps < self.config.steps:
            self.checkpoint()

    def checkpoint(self) -> None:
        """Write a checkpoint (and with ``keep_agents`` the actor) at the current step count, once."""
        if self.written_at == self.model.num_timesteps:
            return
        self.written_at = self.model.num_timesteps
        self.state["wall_seconds"] = self.state.get("wall_seconds_before", 0.0) + time.monotonic() - self.segment_start
        save_checkpoint(self.model, self.venv, self.run_dir, self.state)
        if self.config.keep_agents:
            snapshot = self.run_dir / "agents" / f"step-{self.model.num_timesteps:012d}.safetensors"
            export_agent(self.model, self.venv, self.config, snapshot, self.state)
        self.next_checkpoint = self.model.num_timesteps + self.config.checkpoint_every

    def _on_training_end(self) -> None:
        if self.bar is not None:
            self.bar.close()
