"""PPO policy whose Gaussian mean is bounded to the action box.

With SB3's plain MlpPolicy the mean can drift far outside [-1, 1]; every sampled action is then
clipped to the same thrust, the outcome no longer depends on the sample, the advantage is zero
and the policy is stuck there for good. Our flips fell into exactly that: full roll thrust,
saturated, even after the roll. A tanh on the mean keeps it inside the box, so exploration
around it always changes what the motors do.
"""

from __future__ import annotations

from stable_baselines3.common.policies import ActorCriticPolicy
from torch import nn


class BoundedMeanPolicy(ActorCriticPolicy):
    """ActorCriticPolicy with ``action_net = tanh(Linear)`` (actions still Gaussian, clipped)."""

    def _build(self, lr_schedule) -> None:
        super()._build(lr_schedule)
        # The optimizer already holds the Linear's parameters; Tanh adds none.
        self.action_net = nn.Sequential(self.action_net, nn.Tanh())
