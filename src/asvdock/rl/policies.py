"""Policies for Stable-Baselines3's PPO: bounded, clipped and squashed Gaussian means, their saturation
penalties, and reading an actor's linear layers from any of the four algorithms.
"""

from __future__ import annotations

import numpy as np
import torch
from stable_baselines3 import PPO, SAC
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.distributions import SquashedDiagGaussianDistribution
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.preprocessing import get_action_dim
from stable_baselines3.common.running_mean_std import RunningMeanStd
from torch import nn

from asvdock.rl.config import TrainConfig


class FrozenStatistics(RunningMeanStd):
    """Running mean and variance that ignore new data (``freeze_obs_statistics``): set once, by the
    transfer or a checkpoint, then fixed."""

    def update(self, arr: np.ndarray) -> None:
        """Keep the statistics as they are."""


TANH_SATURATION_BOUND = 2.0
"""|z| beyond which ``saturation_penalty`` acts before a tanh: tanh(2) = 0.964 of the range, tanh'(2) = 0.07."""


CLIP_SATURATION_BOUND = 1.0
"""|mean| beyond which ``saturation_penalty`` acts on a linear mean: the action clip."""


class PenalisedMeanPolicy(ActorCriticPolicy):
    """SB3's PPO policy whose network output (the mean, or what makes it) may carry ``saturation_penalty``
    beyond ``saturation_bound``; the parameters are ``MlpPolicy``'s."""

    saturation_bound = CLIP_SATURATION_BOUND

    def __init__(self, *args, saturation_penalty: float = 0.0, **kwargs):
        super().__init__(*args, **kwargs)
        self.saturation_penalty = saturation_penalty

    def _penalised_output(self, latent_pi: torch.Tensor) -> torch.Tensor:
        output = self.action_net(latent_pi)
        if self.saturation_penalty and torch.is_grad_enabled():
            output = SaturationPenalty.apply(output, self.saturation_penalty, self.saturation_bound)
        return output


class ClippedMeanPolicy(PenalisedMeanPolicy):
    """``MlpPolicy`` (a Gaussian with a linear mean, the action clipped to [-1, 1]) with
    ``saturation_penalty`` on the mean beyond the clip, where noise never changes the applied action."""

    def _get_action_dist_from_latent(self, latent_pi: torch.Tensor):
        return self.action_dist.proba_distribution(self._penalised_output(latent_pi), self.log_std)


class BoundedMeanPolicy(PenalisedMeanPolicy):
    """SB3's PPO policy with the mean of its Gaussian squashed into (-1, 1) by tanh (``bounded_mean``).

    The environment clips actions to [-1, 1]; where SB3's unbounded mean lies beyond that, noise of
    the trained agents' size (a standard deviation near 0.1) never changes the applied action and
    the policy gradient there is zero. Its parameters are those of ``MlpPolicy``, so weights transfer
    between the two; an exported agent ends in tanh. For Box actions (a diagonal Gaussian), as every
    phase has. ``saturation_penalty`` acts on the output before the tanh; ``tanh_gradient_floor`` floors
    the tanh's gradient in training (:class:`FlooredTanh`).
    """

    saturation_bound = TANH_SATURATION_BOUND

    def __init__(self, *args, tanh_gradient_floor: float = 0.0, **kwargs):
        super().__init__(*args, **kwargs)
        self.tanh_gradient_floor = tanh_gradient_floor

    def _get_action_dist_from_latent(self, latent_pi: torch.Tensor):
        output = self._penalised_output(latent_pi)
        if self.tanh_gradient_floor and torch.is_grad_enabled():
            mean = FlooredTanh.apply(output, self.tanh_gradient_floor)
        else:
            mean = torch.tanh(output)
        return self.action_dist.proba_distribution(mean, self.log_std)


class FlooredTanh(torch.autograd.Function):
    """tanh forward; backward ``grad * max(tanh'(z), floor)`` (``tanh_gradient_floor``): a mean held at an
    end of the range by a saturated tanh moves with the policy gradient as fast as from the middle. The
    floor acts in both directions: lifting only the steps back towards the range turns the policy
    gradient's noise at a saturated mean, zero on average, into a steady pull inwards
    (experiments/training-studies/configs/README.md, lp5-tanh-floor-inward)."""

    @staticmethod
    def forward(ctx, output: torch.Tensor, floor: float) -> torch.Tensor:
        squashed = torch.tanh(output)
        ctx.save_for_backward(squashed)
        ctx.floor = floor
        return squashed

    @staticmethod
    def backward(ctx, grad: torch.Tensor):
        (squashed,) = ctx.saved_tensors
        return grad * (1.0 - squashed * squashed).clamp(min=ctx.floor), None


class SaturationPenalty(torch.autograd.Function):
    """Identity forward; backward adds the gradient of ``w * mean over the batch of sum(relu(|z| - b)^2)``,
    the loss of ``saturation_penalty``, to the incoming one. SB3's PPO builds its loss inside
    ``train()``; entering here, where the policy makes the mean, keeps that loop as it is (a loss on the
    output before the tanh as rlkit's DDPG ``policy_pre_activation_weight``)."""

    @staticmethod
    def forward(ctx, output: torch.Tensor, weight: float, bound: float) -> torch.Tensor:
        ctx.save_for_backward(output)
        ctx.weight, ctx.bound = weight, bound
        return output.clone()

    @staticmethod
    def backward(ctx, grad: torch.Tensor):
        (output,) = ctx.saved_tensors
        excess = torch.relu(output.abs() - ctx.bound) * output.sign()
        return grad + ctx.weight * 2.0 * excess / output.shape[0], None, None


class SquashedGaussianPolicy(ActorCriticPolicy):
    """SB3's PPO policy with squashed-Gaussian actions ``a = tanh(u)``, ``u ~ N(mean, std)`` (``squashed_gaussian``).

    The log-likelihood is the Gaussian's of ``u = atanh(a)`` less ``sum log(1 - a^2)`` (SB3's
    ``SquashedDiagGaussianDistribution``, as SAC), so, unlike a clipped Gaussian, every sampled
    action is applied as drawn and the likelihood is that of the applied action. The deterministic
    action is ``tanh(mean)``: the same parameters as ``MlpPolicy`` and the same exported actor as
    :class:`BoundedMeanPolicy`, so an agent trained with ``bounded_mean`` continues in it where it
    was. SB3 allows ``squash_output`` only with gSDE, hence the distribution is swapped after
    construction.
    """

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.action_dist = SquashedDiagGaussianDistribution(get_action_dim(self.action_space))
        self._squash_output = True


def policy_class(config: TrainConfig) -> type[ActorCriticPolicy] | str:
    if config.squashed_gaussian:
        return SquashedGaussianPolicy
    if config.bounded_mean:
        return BoundedMeanPolicy
    return ClippedMeanPolicy if config.saturation_penalty else "MlpPolicy"


# --------------------------------------------------------------------------- export
def actor_layers(model: BaseAlgorithm) -> tuple[list[nn.Linear], str]:
    """The actor's linear layers in order, and its output kind (linear or tanh)."""
    policy = model.policy
    if isinstance(model, PPO):
        hidden = [m for m in policy.mlp_extractor.policy_net if isinstance(m, nn.Linear)]
        bounded = policy.squash_output or isinstance(policy, BoundedMeanPolicy)
        return [*hidden, policy.action_net], "tanh" if bounded else "linear"
    if isinstance(model, SAC):
        hidden = [m for m in policy.actor.latent_pi if isinstance(m, nn.Linear)]
        return [*hidden, policy.actor.mu], "tanh"
    return [m for m in policy.actor.mu if isinstance(m, nn.Linear)], "tanh"
