"""PPO policy whose Gaussian mean is bounded to the action box.

With SB3's plain MlpPolicy the mean can drift far outside [-1, 1]; every sampled action is then
clipped to the same thrust, the outcome no longer depends on the sample, the advantage is zero
and the policy is stuck there for good. Our flips fell into exactly that: full roll thrust,
saturated, even after the roll. A tanh on the mean keeps it inside the box, so exploration
around it always changes what the motors do.
"""

from __future__ import annotations

import warnings

from stable_baselines3.common.policies import ActorCriticPolicy
from torch import nn

PLAIN_LOAD_WARNING = (
    "agilequad: this policy expects observations normalised with the statistics stored in its zip and returns "
    "actions in [-1, 1], not newtons; fly it with agilequad.load_pilot(path), which adds both"
)


class BoundedMeanPolicy(ActorCriticPolicy):
    """ActorCriticPolicy with ``action_net = tanh(Linear)`` (actions still Gaussian, clipped).

    Loaded plainly (``PPO.load(path).predict(obs)``) it warns once, in one line, that it needs
    the normalisation and action mapping :func:`agilequad.load_pilot` adds.
    """

    agilequad_managed = False

    def _build(self, lr_schedule) -> None:
        super()._build(lr_schedule)
        # The optimizer already holds the Linear's parameters; Tanh adds none.
        self.action_net = nn.Sequential(self.action_net, nn.Tanh())

    def predict(self, observation, state=None, episode_start=None, deterministic=False):
        if not self.agilequad_managed and not getattr(self, "_warned", False):
            self._warned = True
            warnings.warn(PLAIN_LOAD_WARNING, UserWarning, stacklevel=3)  # at the caller of model.predict
        return super().predict(observation, state, episode_start, deterministic)
