"""PPO policy whose Gaussian mean is bounded to the action box.

With SB3's plain MlpPolicy the mean can drift far outside [-1, 1]; every sampled action is then
clipped to the same thrust, the outcome no longer depends on the sample, the advantage is zero
and the policy is stuck there for good. Our flips fell into exactly that: full roll thrust,
saturated, even after the roll. A tanh on the mean keeps it inside the box, so exploration
around it always changes what the motors do.

A tanh has its own trap: a mean held at the bound (full thrust on one side, bang-bang, as a
fast roll wants) sits where tanh' = 1 - tanh^2 is ~1e-4, so an advantage barely moves it.
``mean_grad_floor`` (an option, off by default) keeps the forward pass, and so every model file
and export, exactly tanh, but back-propagates at least that slope. Tried on the flip that spun
on into the gyro limit (docs/notebook/results.md) it kept the exploration wider but did not free it; what
did was the reward (`recovery_rate_change`).
"""

from __future__ import annotations

import math
import warnings

import torch
from stable_baselines3.common.distributions import DiagGaussianDistribution
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.torch_layers import FlattenExtractor
from torch import nn

PLAIN_LOAD_WARNING = (
    "agilequad: this policy expects observations normalised with the statistics stored in its zip and returns "
    "actions in [-1, 1], not newtons; fly it with agilequad.load_pilot(path), which adds both"
)
HALF_LOG_2PI = 0.5 * math.log(2.0 * math.pi)


class _TanhGradFloor(torch.autograd.Function):
    """tanh forward; backward with slope max(1 - tanh^2, floor)."""

    @staticmethod
    def forward(ctx, u, floor):
        y = torch.tanh(u)
        ctx.save_for_backward(y)
        ctx.floor = floor
        return y

    @staticmethod
    def backward(ctx, grad):
        (y,) = ctx.saved_tensors
        return grad * torch.clamp(1.0 - y * y, min=ctx.floor), None


def _tanh_of_doubled(doubled: torch.Tensor) -> torch.Tensor:
    """tanh(u) as 2 sigmoid(2u) - 1, from 2u, in place: within 2e-7 of ``torch.tanh``, in half the
    time of its vectorised kernel on an AVX2 CPU (docs/benchmarks.md)."""
    return doubled.sigmoid_().mul_(2.0).sub_(1.0)


def tanh_(u: torch.Tensor) -> torch.Tensor:
    """The hidden layers' tanh (:class:`FastTanh`'s arithmetic) in place, outside autograd."""
    return _tanh_of_doubled(u.mul_(2.0))


def tanh_layers(x: torch.Tensor, layers) -> list[torch.Tensor]:
    """``x`` and each layer's output ``tanh(x W^T + b)`` (:func:`tanh_`), outside autograd."""
    out = [x]
    for layer in layers:
        out.append(tanh_(torch.addmm(layer.bias, out[-1], layer.weight.t())))
    return out


class _Tanh(torch.autograd.Function):
    """:func:`tanh_`'s arithmetic; backward 1 - tanh^2, as PyTorch's."""

    @staticmethod
    def forward(ctx, u):
        y = _tanh_of_doubled(torch.mul(u, 2.0))
        ctx.save_for_backward(y)
        return y

    @staticmethod
    def backward(ctx, grad):
        (y,) = ctx.saved_tensors
        return torch.ops.aten.tanh_backward(grad, y)


class FastTanh(nn.Tanh):
    """The hidden layers' tanh, computed by :class:`_Tanh`. No parameters: a zip saved with
    ``nn.Tanh`` loads into it unchanged (``agilequad export`` writes the weights, not this graph)."""

    def forward(self, u: torch.Tensor) -> torch.Tensor:
        return _Tanh.apply(u)


class BoundedMean(nn.Module):
    """tanh, whose gradient is at least ``grad_floor`` (0: plain tanh, the gradient too)."""

    def __init__(self, grad_floor: float = 0.0) -> None:
        super().__init__()
        if not 0.0 <= grad_floor <= 1.0:
            raise ValueError(f"mean_grad_floor must be in [0, 1], got {grad_floor!r}")
        self.grad_floor = float(grad_floor)

    def forward(self, u: torch.Tensor) -> torch.Tensor:
        if self.grad_floor > 0.0 and torch.is_grad_enabled():
            return _TanhGradFloor.apply(u, self.grad_floor)
        return torch.tanh(u)


def log_prob_offset(log_std: torch.Tensor) -> torch.Tensor:
    """A diagonal Gaussian's log-density at its mean, negated: sum(log std) + d log sqrt(2 pi)."""
    return log_std.sum() + HALF_LOG_2PI * log_std.shape[0]


class BoundedMeanPolicy(ActorCriticPolicy):
    """ActorCriticPolicy with ``action_net = tanh(Linear)`` (actions still Gaussian, clipped).

    ``mean_grad_floor`` (policy_kwargs, default 0): the least slope the tanh back-propagates.
    ``plain_load_warning`` (default True): False for a policy that runs inside its own normalised
    env, as rl-zoo3's does (``agilequad zoo-config`` sets it).

    Loaded plainly (``PPO.load(path).predict(obs)``) it warns once, in one line, that it needs
    the normalisation and action mapping :func:`agilequad.load_pilot` adds.
    """

    agilequad_managed = False

    def __init__(self, *args, mean_grad_floor: float = 0.0, plain_load_warning: bool = True, **kwargs) -> None:
        self.mean_grad_floor = mean_grad_floor  # read by _build, which the base __init__ calls
        self.plain_load_warning = plain_load_warning
        super().__init__(*args, **kwargs)

    def _get_constructor_parameters(self) -> dict:
        return {**super()._get_constructor_parameters(), "mean_grad_floor": self.mean_grad_floor,
                "plain_load_warning": self.plain_load_warning}  # fmt: skip

    def _build(self, lr_schedule) -> None:
        super()._build(lr_schedule)
        for net in (self.mlp_extractor.policy_net, self.mlp_extractor.value_net):
            for k, layer in enumerate(net):
                if type(layer) is nn.Tanh:
                    net[k] = FastTanh()
        # The optimizer already holds the Linear's parameters; the bound adds none.
        self.action_net = nn.Sequential(self.action_net, BoundedMean(self.mean_grad_floor))
        self._fused_layers = self._rollout_layers()  # the network's shape is fixed from here on

    def forward(self, obs: torch.Tensor, deterministic: bool = False):
        """Actions, values and log-probabilities, as SB3's. Outside autograd (a rollout) the actor's
        and critic's first layers run as one matrix product and the Gaussian is sampled and scored
        in closed form: the same draws from torch's generator, in about two thirds of the time
        (docs/benchmarks.md). Inside autograd, or for a network this does not cover, SB3's own."""
        if torch.is_grad_enabled() or self._fused_layers is None:
            return super().forward(obs, deterministic)
        pi_layers, vf_layers = self._fused_layers
        x = self.extract_features(obs)
        width = pi_layers[0].out_features
        first = tanh_(
            torch.addmm(
                torch.cat([pi_layers[0].bias, vf_layers[0].bias]),
                x,
                torch.cat([pi_layers[0].weight, vf_layers[0].weight]).t(),
            )
        )
        latent_pi = tanh_layers(first[:, :width], pi_layers[1:])[-1]
        latent_vf = tanh_layers(first[:, width:], vf_layers[1:])[-1]
        values = self.value_net(latent_vf)
        mean = self.action_net(latent_pi)
        log_std = self.log_std
        constant = log_prob_offset(log_std)
        if deterministic:
            return mean, values, (-constant).expand(mean.shape[0])
        noise = torch.empty_like(mean).normal_()  # as torch.distributions.Normal.rsample draws it
        actions = mean + noise * log_std.exp()
        return actions, values, -0.5 * (noise * noise).sum(dim=1) - constant

    def evaluate_actions(self, obs: torch.Tensor, actions: torch.Tensor):
        """Values, log-probabilities and entropy for PPO's loss, as SB3's; for the diagonal Gaussian
        the last two in closed form, without building a ``torch.distributions.Normal`` (and checking
        its arguments) for every minibatch."""
        if not self._closed_form():
            return super().evaluate_actions(obs, actions)
        latent_pi, latent_vf = self.mlp_extractor(self.extract_features(obs))
        mean = self.action_net(latent_pi)
        log_std = self.log_std
        z = (actions - mean) * torch.exp(-log_std)
        offset = log_prob_offset(log_std)
        log_prob = -0.5 * (z * z).sum(dim=1) - offset
        entropy = (offset + 0.5 * mean.shape[1]).expand(mean.shape[0])
        return self.value_net(latent_vf), log_prob, entropy

    def _closed_form(self) -> bool:
        """A diagonal Gaussian (no gSDE) over one shared features extractor: what the closed forms cover."""
        return not self.use_sde and self.share_features_extractor and type(self.action_dist) is DiagGaussianDistribution

    def _rollout_layers(self) -> tuple[list[nn.Linear], list[nn.Linear]] | None:
        """The Linear layers of the actor's and critic's hidden nets, when :meth:`forward` can fuse
        them: :meth:`_closed_form`, a flattening extractor, every hidden layer a Linear followed by a
        :class:`FastTanh`."""
        if not self._closed_form() or type(self.features_extractor) is not FlattenExtractor:
            return None
        out = []
        for net in (self.mlp_extractor.policy_net, self.mlp_extractor.value_net):
            layers = list(net)
            if not layers or len(layers) % 2:
                return None
            linears = layers[0::2]
            if not all(type(a) is nn.Linear and type(t) is FastTanh for a, t in zip(linears, layers[1::2])):
                return None
            out.append(linears)
        return out[0], out[1]

    def predict(self, observation, state=None, episode_start=None, deterministic=False):
        if self.plain_load_warning and not self.agilequad_managed and not getattr(self, "_warned", False):
            self._warned = True
            warnings.warn(PLAIN_LOAD_WARNING, UserWarning, stacklevel=3)  # at the caller of model.predict
        return super().predict(observation, state, episode_start, deterministic)
