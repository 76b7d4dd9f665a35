"""PPO with the update's gradients written out: SB3's algorithm, its arithmetic in fewer operations.

SB3's ``PPO.train`` builds an autograd graph for every minibatch of the two tanh networks and
back-propagates through it. For :class:`~agilequad.training.policy.BoundedMeanPolicy` (two
tanh MLPs, a tanh-bounded Gaussian mean, a state-independent log-std) the gradients of PPO's
loss have a short closed form, and :class:`FastPPO` computes them directly: per minibatch the
same matrix products autograd would run and a handful of element-wise operations, no graph, and
the rollout buffer shuffled once per epoch rather than gathered field by field for every
minibatch. The loss, its gradients, the gradient clipping, the Adam step and every logged value
are SB3's (tested equal to SB3's update to float rounding, tests/test_learner.py); what changes is
the time (docs/benchmarks.md).

For anything the closed form does not cover (gSDE, a clipped value function, another policy or
action space) :meth:`FastPPO.train` is SB3's own. A model trained by it saves and loads as an
ordinary SB3 ``PPO`` zip.

The gradients, for a minibatch of ``m`` samples with normalised advantages ``A``, ratio
``r = exp(log_prob - old_log_prob)``, ``z = (action - mean) / std``:

- policy loss ``-mean(min(A r, A clip(r)))``: ``dL/dr = -A/m`` where the unclipped term is the
  smaller (or the two are equal, as inside the clip range; PyTorch's ``min`` then splits the
  gradient in halves that add up to the same), else 0; ``dL/dlog_prob = dL/dr * r``;
- ``log_prob = -sum(z^2)/2 - sum(log_std) - d log(2 pi)/2``: ``d/dmean = z / std``,
  ``d/dlog_std = z^2 - 1``; the entropy loss adds ``-ent_coef`` to each log-std;
- ``mean = tanh(u)``: ``du = dmean (1 - mean^2)`` (at least ``mean_grad_floor``, as the policy's
  backward has it); the hidden layers' tanh likewise, then the Linear layers' usual products;
- value loss ``vf_coef mean((returns - v)^2)``: ``dv = 2 vf_coef (v - returns) / m``;
- with an anchor (:attr:`FastPPO.anchor`, a teacher and a weight w), the loss adds
  ``w mean((mean - label)^2)`` over the minibatch's ``m x d`` entries, ``label`` the teacher's
  normalised action on that state: ``d/dmean += 2 w (mean - label) / (m d)``. PPO then improves on
  the flights while the teacher's answers hold the policy near what it was cloned to (the
  behaviour-cloning term of DAPG, Rajeswaran et al. 2018), which PPO alone takes away.
"""

from __future__ import annotations

import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3 import PPO
from stable_baselines3.common.utils import explained_variance, obs_as_tensor
from torch import nn

from agilequad.training.policy import BoundedMeanPolicy, log_prob_offset, tanh_layers

BUFFER_FIELDS = ("observations", "actions", "values", "log_probs", "advantages", "returns")


class FastPPO(PPO):
    """SB3's PPO whose update computes PPO's gradients in closed form (module docstring), and
    whose rollouts handle the few drones whose episodes ended as arrays: their time-out
    bootstraps in one pass of the critic, their episode records without visiting every drone.

    ``anchor``, ``(teacher, weight)`` or None: a teacher (:mod:`agilequad.training.teachers`)
    labels every state of the rollouts, and the update adds ``weight`` times the squared distance
    of the policy's mean to those labels to PPO's loss (module docstring)."""

    anchor = None

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "anchor", "_anchor_labels"]

    def collect_rollouts(self, env, callback, rollout_buffer, n_rollout_steps: int) -> bool:
        """SB3's ``OnPolicyAlgorithm.collect_rollouts`` (the same steps, callbacks and buffer
        contents) with the values of time-out episodes' terminal observations computed together."""
        if self.use_sde or not isinstance(self.action_space, spaces.Box) or self.policy.squash_output:
            return super().collect_rollouts(env, callback, rollout_buffer, n_rollout_steps)
        policy = self.policy
        policy.set_training_mode(False)
        rollout_buffer.reset()
        callback.on_rollout_start()
        low, high = self.action_space.low, self.action_space.high
        if self.anchor is not None:
            self._anchor_labels = np.empty((n_rollout_steps, env.num_envs, *self.action_space.shape), np.float32)
        for step in range(n_rollout_steps):
            if self.anchor is not None:  # the teacher's answer on the state about to be acted on
                self._anchor_labels[step] = self._anchor_label(env)
            with torch.no_grad():
                actions, values, log_probs = policy(obs_as_tensor(self._last_obs, self.device))
            actions = actions.numpy()
            new_obs, rewards, dones, infos = env.step(np.clip(actions, low, high))
            self.num_timesteps += env.num_envs
            callback.update_locals(locals())  # what callbacks read of SB3's loop: infos, dones, rewards, ...
            if not callback.on_step():
                return False
            self._update_info_buffer(infos, dones)
            timed_out = [
                i
                for i in np.flatnonzero(dones)
                if infos[i].get("terminal_observation") is not None and infos[i].get("TimeLimit.truncated", False)
            ]
            if timed_out:  # bootstrap from the value of where the time limit cut the episode off
                terminal = np.stack([infos[i]["terminal_observation"] for i in timed_out])
                with torch.no_grad():
                    terminal_values = policy.predict_values(obs_as_tensor(terminal, self.device)).flatten()
                rewards[timed_out] += self.gamma * terminal_values.numpy()
            rollout_buffer.add(self._last_obs, actions, rewards, self._last_episode_starts, values, log_probs)
            self._last_obs, self._last_episode_starts = new_obs, dones
        with torch.no_grad():
            values = policy.predict_values(obs_as_tensor(new_obs, self.device))
        rollout_buffer.compute_returns_and_advantage(last_values=values, dones=dones)
        callback.update_locals(locals())
        callback.on_rollout_end()
        return True

    def _anchor_label(self, env) -> np.ndarray:
        """The anchor's teacher's action on the state about to be acted on, as the pretrain's labels."""
        from agilequad.training.pretrain import teacher_labels

        sim = env
        while not hasattr(sim, "sim"):  # under the normaliser and the VecMonitor
            sim = sim.venv
        sim, teacher = sim.sim, self.anchor[0]
        if getattr(teacher, "sim", sim) is not sim:  # a teacher of another batch would read its own drones
            raise ValueError(
                "the anchor's teacher flies another simulator than the rollouts': set it again after set_env"
            )
        return teacher_labels(teacher, env, sim)[1]

    def _update_info_buffer(self, infos, dones=None) -> None:
        """SB3's, visiting only the drones whose episodes ended (the only infos with records)."""
        if dones is None:
            return super()._update_info_buffer(infos, dones)
        for i in np.flatnonzero(dones):
            episode, success = infos[i].get("episode"), infos[i].get("is_success")
            if episode is not None:
                self.ep_info_buffer.append(episode)
            if success is not None:
                self.ep_success_buffer.append(success)

    def train(self) -> None:
        layers = self._closed_form_layers()
        if layers is None:
            if self.anchor is not None:
                raise ValueError("an anchor needs the closed-form update: a BoundedMeanPolicy without gSDE")
            return super().train()
        policy, buf = self.policy, self.rollout_buffer
        policy.set_training_mode(True)
        self._update_learning_rate(policy.optimizer)
        clip = float(self.clip_range(self._current_progress_remaining))
        if not buf.generator_ready:  # as RolloutBuffer.get: flatten (n_steps, n_envs) once
            for name in BUFFER_FIELDS:
                setattr(buf, name, buf.swap_and_flatten(getattr(buf, name)))
            buf.generator_ready = True
        data = [torch.from_numpy(getattr(buf, name)) for name in BUFFER_FIELDS]
        if self.anchor is not None:
            data.append(torch.from_numpy(buf.swap_and_flatten(self._anchor_labels)))
        n = len(data[0])
        stats = []  # per minibatch: policy loss, value loss, entropy loss, clip fraction, approx kl
        continue_training = True
        for epoch in range(self.n_epochs):
            order = torch.from_numpy(np.random.permutation(n))  # the draws RolloutBuffer.get makes
            obs, actions, _, old_log_prob, advantages, returns, *labels = (x.index_select(0, order) for x in data)
            old_log_prob, advantages, returns = old_log_prob.flatten(), advantages.flatten(), returns.flatten()
            epoch_stats = []
            for start in range(0, n, self.batch_size):
                part = slice(start, start + self.batch_size)
                batch = (x[part] for x in (obs, actions, old_log_prob, advantages, returns))
                grads, row = self._gradients(layers, *batch, clip, labels[0][part] if labels else None)
                epoch_stats.append(row)
                if self.target_kl is not None and row[4].item() > 1.5 * self.target_kl:
                    continue_training = False
                    if self.verbose >= 1:
                        print(f"Early stopping at step {epoch} due to reaching max kl: {row[4].item():.2f}")
                    break
                self._step(grads)
            stats.append(torch.stack(epoch_stats))
            self._n_updates += 1
            if not continue_training:
                break
        self._log(torch.cat(stats).tolist(), stats[-1][:, 4].tolist(), clip)

    def _closed_form_layers(self):
        """(actor Linears, critic Linears, mean Linear, value Linear, mean's gradient floor) when
        the closed form covers this model, else None."""
        policy = self.policy
        if (
            not isinstance(policy, BoundedMeanPolicy)
            or policy._fused_layers is None
            or self.clip_range_vf is not None
            or not isinstance(self.action_space, spaces.Box)
        ):
            return None
        pi_layers, vf_layers = policy._fused_layers
        mean_layer, bound = policy.action_net
        covered = {
            id(p) for layer in (*pi_layers, *vf_layers, mean_layer, policy.value_net) for p in layer.parameters()
        }
        if {id(p) for p in policy.parameters()} != covered | {id(policy.log_std)}:
            return None
        return pi_layers, vf_layers, mean_layer, policy.value_net, bound.grad_floor

    @torch.no_grad()
    def _gradients(self, layers, obs, actions, old_log_prob, advantages, returns, clip, labels=None):
        """PPO's loss gradients for one minibatch, as [(parameter, gradient)], and its logged
        values (with ``labels``, the anchor's term and its mean squared error last)."""
        pi_layers, vf_layers, mean_layer, value_layer, floor = layers
        log_std = self.policy.log_std
        m = len(obs)
        # The actor and its loss.
        hidden_pi = tanh_layers(obs, pi_layers)
        mean = torch.tanh(torch.addmm(mean_layer.bias, hidden_pi[-1], mean_layer.weight.t()))
        inv_std = torch.exp(-log_std)
        z = (actions - mean) * inv_std
        offset = log_prob_offset(log_std)
        log_ratio = -0.5 * (z * z).sum(dim=1) - offset - old_log_prob
        ratio = torch.exp(log_ratio)
        if self.normalize_advantage and m > 1:
            advantages = (advantages - advantages.mean()) / (advantages.std() + 1e-8)
        unclipped, clipped = advantages * ratio, advantages * torch.clamp(ratio, 1 - clip, 1 + clip)
        policy_loss = -torch.minimum(unclipped, clipped).mean()
        d_log_prob = torch.where(unclipped <= clipped, unclipped, 0.0) * (-1.0 / m)
        d_mean = d_log_prob[:, None] * z * inv_std
        if labels is not None:
            miss = mean - labels
            d_mean += miss * (2.0 * self.anchor[1] / miss.numel())
        d_u = (
            d_mean * torch.clamp(1.0 - mean * mean, min=floor)
            if floor > 0
            else torch.ops.aten.tanh_backward(d_mean, mean)
        )
        d_log_std = (d_log_prob[:, None] * (z * z - 1.0)).sum(dim=0) - self.ent_coef
        grads = [
            (mean_layer.weight, d_u.t().mm(hidden_pi[-1])),
            (mean_layer.bias, d_u.sum(dim=0)),
            (log_std, d_log_std),
        ]
        _backward(d_u.mm(mean_layer.weight), hidden_pi, pi_layers, grads)
        # The critic and its loss.
        hidden_vf = tanh_layers(obs, vf_layers)
        values = torch.addmm(value_layer.bias, hidden_vf[-1], value_layer.weight.t()).flatten()
        error = values - returns
        value_loss = (error * error).mean()
        d_v = error * (2.0 * self.vf_coef / m)
        grads += [(value_layer.weight, d_v[None, :].mm(hidden_vf[-1])), (value_layer.bias, d_v.sum().reshape(1))]
        _backward(d_v[:, None] * value_layer.weight, hidden_vf, vf_layers, grads)
        entropy_loss = -(offset + 0.5 * mean.shape[1])
        row = [
            policy_loss,
            value_loss,
            entropy_loss,
            ((ratio - 1).abs() > clip).float().mean(),
            ((ratio - 1) - log_ratio).mean(),
        ]
        if labels is not None:
            row.append((miss * miss).mean())
        return grads, torch.stack(row)

    @torch.no_grad()
    def _step(self, grads) -> None:
        """Clip the gradients' global norm to ``max_grad_norm`` (as ``clip_grad_norm_``) and step Adam."""
        norm = torch.linalg.vector_norm(torch.stack([torch.linalg.vector_norm(g) for _, g in grads]))
        scale = torch.clamp(self.max_grad_norm / (norm + 1e-6), max=1.0)
        for param, grad in grads:
            param.grad = grad.mul_(scale)
        self.policy.optimizer.step()

    def _log(self, rows: list[list[float]], last_kl: list[float], clip: float) -> None:
        """What SB3's train() records, under the same names."""
        policy_loss, value_loss, entropy_loss, clip_fraction, _, *anchor = np.mean(rows, axis=0)
        if anchor:
            self.logger.record("train/anchor_mse", anchor[0])
        last = rows[-1]
        self.logger.record("train/entropy_loss", entropy_loss)
        self.logger.record("train/policy_gradient_loss", policy_loss)
        self.logger.record("train/value_loss", value_loss)
        self.logger.record("train/approx_kl", np.mean(last_kl))
        self.logger.record("train/clip_fraction", clip_fraction)
        self.logger.record("train/loss", last[0] + self.ent_coef * last[2] + self.vf_coef * last[1])
        buf = self.rollout_buffer
        self.logger.record("train/explained_variance", explained_variance(buf.values.flatten(), buf.returns.flatten()))
        self.logger.record("train/std", torch.exp(self.policy.log_std).mean().item())
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        self.logger.record("train/clip_range", clip)


def _backward(grad: torch.Tensor, outputs: list[torch.Tensor], layers: list[nn.Linear], grads: list) -> None:
    """Back-propagate ``grad`` (w.r.t. the last output) through the tanh layers into ``grads``."""
    for k in range(len(layers) - 1, -1, -1):
        layer = layers[k]
        d_u = torch.ops.aten.tanh_backward(grad, outputs[k + 1])
        grads += [(layer.weight, d_u.t().mm(outputs[k])), (layer.bias, d_u.sum(dim=0))]
        if k:
            grad = d_u.mm(layer.weight)
