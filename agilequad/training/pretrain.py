"""Behaviour cloning from a teacher (scripted or privileged), before PPO: a profile's ``pretrain`` step.

Where PPO's exploration does not find a manoeuvre (the ctbr flip: docs/notebook/results.md), a scripted
teacher (:mod:`agilequad.training.teachers`) flies it in the training env, and the new policy
learns first to do what the teacher does:

1. **Demonstrations**: the teacher flies ``steps`` env-steps in the run's first training env
   (its realism included). The actions executed carry Gaussian noise (``action_noise``, by
   default the policy's own initial exploration std, in normalised units), the labels are the teacher's clean actions, so the
   demonstrations also show how the teacher recovers from the perturbations PPO's sampling will
   make (DART, Laskey et al. 2017). The observation and reward statistics of the run's
   normalisation are updated on the way, as PPO's rollouts would.
2. **Cloning**: ``epochs`` passes of Adam over the demonstrations: the policy's bounded mean
   regressed on the teacher's normalised actions, the value head on the discounted normalised
   return each state led to (states whose episode the demonstrations did not finish are left
   out of the value loss). The exploration std is left where the profile sets it.
3. **DAgger** (Ross et al. 2011), ``dagger_rounds`` times: the policy flies (its mean plus the
   same noise), the teacher labels the states the policy reached, the new samples join the
   others and the policy is fitted again (``dagger_epochs`` passes), so it learns what to do
   where its own small errors take it, which a clone of the teacher's flights alone never shows.
   With ``dagger_beta`` β, round k flies the mixture of DAgger's paper: each drone's step is the
   teacher's with probability β^k, the policy's otherwise, so early rounds stay near the states
   the teacher keeps to while showing the policy's own departures from them.
   With ``teacher_flies_first: false`` the first round is the policy's as well: a stage that
   starts from a trained policy fits first on its own states, not on the teacher's flights
   alone (which, with a fresh optimizer, set a flying student back before its DAgger rounds
   brought it back).
4. **Failures weighted** (``failure_weight`` w > 1): in the action loss, the samples of episodes
   that failed (crashed, or not inside the task's tolerance at their end) weigh w, the others
   1 (those of episodes a round left unfinished too): the fits lean towards the starts and
   airframes the policy or the teacher does not yet master (hard-example mining), without
   naming them.
5. **Smoothness** (``smoothness`` λ > 0): the loss adds λ times the mean squared change of the
   policy's mean when each normalised observation of the batch moves by Gaussian noise of std
   ``smoothness_noise``: the spatial term of CAPS (Mysore et al. 2021), which keeps a policy's
   answer from swinging with small changes of what it reads, the source of command chatter.

PPO then trains from that policy as from any other start.
"""

from __future__ import annotations

import os
import time
from typing import Any

import numpy as np
import torch
from stable_baselines3.common.vec_env import VecNormalize

from agilequad.envs.actions import action_to_normalised
from agilequad.errors import ConfigError
from agilequad.training.config import check_pretrain
from agilequad.training.teachers import make_teacher


def base_env(venv):
    """The agilequad SB3 env under the VecNormalize and VecMonitor wrappers."""
    return venv.venv.venv if isinstance(venv, VecNormalize) else venv.venv


def behaviour_clone(model, venv, spec: dict[str, Any], seed: int) -> dict[str, Any]:
    """Collect the teacher's demonstrations in ``venv`` and fit ``model.policy`` to them (then
    ``dagger_rounds`` of DAgger); returns a summary (env-steps, seconds, success rates, losses)."""
    spec = check_pretrain(spec)
    sim = base_env(venv).sim
    _check_memory(spec, venv.num_envs, sim.obs_dim)
    teacher = make_teacher(spec["teacher"], sim, **spec["teacher_kwargs"])
    noise = spec.get("action_noise")
    if noise is None:
        noise = float(np.exp(model.policy.log_std.detach().cpu().numpy()).mean())
    rng = np.random.default_rng(seed)
    per_round = _per_round(spec, venv.num_envs)
    # Every round's observations, raw, in one array made once; the fit normalises each batch as
    # it draws it, so that a stage holds its samples once.
    observed = np.empty(((1 + spec["dagger_rounds"]) * per_round, sim.obs_dim), np.float32)
    data: list[tuple] = []
    rounds: list[dict[str, Any]] = []
    collect_s = fit_s = 0.0
    losses: dict[str, float] = {}
    for k in range(1 + spec["dagger_rounds"]):
        t0 = time.perf_counter()
        # Round 0: the teacher flies (or, with teacher_flies_first false, the policy); DAgger
        # rounds: the policy flies, the teacher labels.
        first = k == 0 and spec["teacher_flies_first"]
        share = 1.0 if first else (spec["dagger_beta"] ** k if k else 0.0)  # of the steps the teacher flies
        out = observed[k * per_round : (k + 1) * per_round]
        *batch, successes, episodes = _demonstrations(venv, sim, teacher, out, noise, model, rng, share)
        data.append(tuple(batch))
        t1 = time.perf_counter()
        labels, returns, valid, failed = (np.concatenate(parts) for parts in zip(*data))
        weights = None if spec["failure_weight"] == 1.0 else np.where(failed, spec["failure_weight"], 1.0)
        losses = _fit(
            model, _Normalised(venv, observed[: (k + 1) * per_round]), labels, returns, valid, weights, spec,
            seed + k, spec["epochs"] if k == 0 else spec["dagger_epochs"],
        )  # fmt: skip
        collect_s, fit_s = collect_s + t1 - t0, fit_s + time.perf_counter() - t1
        rounds.append({"flown_by": "teacher" if first else "policy", "teacher_share": share, "episodes": int(episodes),
                       "success_rate": successes / max(episodes, 1), **losses})  # fmt: skip
        if weights is not None:
            rounds[-1]["failed_share"] = float(failed.mean())  # of all samples so far
    flown = rounds[0] if spec["teacher_flies_first"] else {"episodes": None, "success_rate": None}  # the teacher's
    return {
        "teacher": spec["teacher"],
        "teacher_kwargs": spec["teacher_kwargs"],
        "env_steps": int(len(observed)),
        "action_noise": noise,
        "teacher_episodes": flown["episodes"],
        "teacher_success_rate": flown["success_rate"],
        "rounds": rounds,
        "collect_seconds": round(collect_s, 2),
        "fit_seconds": round(fit_s, 2),
        **losses,
    }


def _per_round(spec: dict[str, Any], n_envs: int) -> int:
    """The samples a round flies: ``steps`` rounded up to a whole step of every env."""
    return -(-spec["steps"] // n_envs) * n_envs


def sample_bytes(spec: dict[str, Any], n_envs: int, obs_dim: int) -> int:
    """What a stage's samples take at their most (its last fit): every round's observations raw,
    float32, with the labels, returns and flags beside them (twice: each round's and the joined)."""
    samples = _per_round(spec, n_envs) * (1 + spec["dagger_rounds"])
    return samples * (4 * obs_dim + 2 * (4 * 4 + 4 + 2))


def _check_memory(spec: dict[str, Any], n_envs: int, obs_dim: int) -> None:
    """A stage whose samples would not fit in this machine's memory stops before it flies (the
    kernel would otherwise kill the run without a word)."""
    need, have = sample_bytes(spec, n_envs, obs_dim), physical_memory()
    if have and need > 0.8 * have:
        raise ConfigError(
            f"pretrain stage: {spec['steps']:,} steps x {1 + spec['dagger_rounds']} rounds of {obs_dim} observations "
            f"need {need / 2**30:.1f} GiB, more than 80 % of this machine's {have / 2**30:.1f} GiB; "
            "fly fewer steps or DAgger rounds"
        )


def physical_memory() -> int:
    """This machine's memory in bytes (0 where the system does not say)."""
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        return 0


def _demonstrations(venv, sim, teacher, out, std, model, rng, teacher_share):
    """One round's flights into ``out`` (its observations, raw: a whole number of steps of every
    env), and their labels, returns, flags and counts."""
    n = venv.num_envs
    rounds = len(out) // n
    gamma = model.gamma
    obs = out.reshape(rounds, n, sim.obs_dim)
    labels = np.empty((rounds, n, 4), np.float32)
    rewards = np.empty((rounds, n))
    dones = np.empty((rounds, n), bool)
    won = np.zeros((rounds, n), bool)
    seen = venv.reset()
    successes = episodes = 0
    for k in range(rounds):
        obs[k], labels[k] = teacher_labels(teacher, venv, sim)
        flown = labels[k] if teacher_share == 1.0 else _policy_mean(model, seen)
        if 0.0 < teacher_share < 1.0:
            flown = np.where((rng.random(n) < teacher_share)[:, None], labels[k], flown)
        executed = np.clip(flown + std * rng.standard_normal((n, 4)), -1.0, 1.0)
        seen, rewards[k], dones[k], infos = venv.step(executed.astype(np.float32))
        for i in np.flatnonzero(dones[k]):
            episodes += 1
            won[k, i] = bool(infos[i].get("is_success", False))
            successes += won[k, i]
    # Discounted returns backwards; a state counts for the value head once its episode ended.
    returns = np.zeros((rounds, n))
    valid = np.zeros((rounds, n), bool)
    running, ended = np.zeros(n), np.zeros(n, bool)
    for k in range(rounds - 1, -1, -1):
        running = np.where(dones[k], 0.0, running) * gamma + rewards[k]
        ended |= dones[k]
        returns[k], valid[k] = running, ended
    failed = failed_samples(dones, won)
    labels, returns, valid, failed = (a.reshape(rounds * n, *a.shape[2:]) for a in (labels, returns, valid, failed))
    return labels, returns.astype(np.float32), valid, failed, successes, episodes


def teacher_labels(teacher, venv, sim) -> tuple[np.ndarray, np.ndarray]:
    """The batch's present states as the teacher reads them (raw, not normalised), and its
    actions on them normalised as the policy's by the simulator's bounds, clipped to [-1, 1]."""
    raw = venv.get_original_obs() if isinstance(venv, VecNormalize) else sim.obs
    action = teacher(np.asarray(raw, np.float64))
    return raw, np.clip(action_to_normalised(action, sim.action_low, sim.action_high), -1.0, 1.0)


def failed_samples(dones: np.ndarray, won: np.ndarray) -> np.ndarray:
    """Which samples (rounds, n) belong to an episode that ended without success: ``dones`` marks
    the steps that ended an episode, ``won`` those that ended it with success; the steps of an
    episode still running at the last round are not failed."""
    failed = np.zeros(dones.shape, bool)
    ending = np.zeros(dones.shape[1], bool)  # the outcome of each drone's episode, going backwards
    for k in range(len(dones) - 1, -1, -1):
        ending = np.where(dones[k], ~won[k], ending)
        failed[k] = ending
    return failed


class _Normalised:
    """Raw observations that read normalised by the run's present statistics, a batch at a time
    (``x[rows]``: float32 rows; ``len(x)``): VecNormalize's formula and float64 arithmetic, so the
    same numbers as its ``normalize_obs``, with the statistics' square root taken once."""

    def __init__(self, venv, raw: np.ndarray) -> None:
        self.raw = raw
        self.stats = None
        if isinstance(venv, VecNormalize) and venv.norm_obs:
            rms = venv.obs_rms
            self.stats = (rms.mean, np.sqrt(rms.var + venv.epsilon), venv.clip_obs)

    def __len__(self) -> int:
        return len(self.raw)

    def __getitem__(self, rows) -> torch.Tensor:
        block = self.raw[rows]
        if self.stats is not None:
            mean, std, clip = self.stats
            out = np.empty(block.shape, np.float32)
            for at in range(0, len(block), 8192):  # float64 temporaries of a few MB, not of the whole read
                part = np.subtract(block[at : at + 8192], mean)  # float64, as VecNormalize computes it
                np.clip(np.divide(part, std, out=part), -clip, clip, out=part)
                out[at : at + 8192] = part
            block = out
        return torch.as_tensor(block)


def _policy_mean(model, obs) -> np.ndarray:
    """The policy's bounded mean action (N, 4) for normalised observations ``obs``."""
    with torch.no_grad():
        x = torch.as_tensor(np.asarray(obs), dtype=torch.float32)
        return model.policy.get_distribution(x).distribution.mean.numpy()


def _fit(model, obs, labels, returns, valid, weights, spec, seed, epochs) -> dict[str, float]:
    """``epochs`` passes of Adam over the samples; ``weights`` (per sample, or None: all 1) weigh
    the action loss."""
    policy = model.policy
    params = [p for name, p in policy.named_parameters() if name != "log_std"]
    optimizer = torch.optim.Adam(params, lr=spec["learning_rate"])
    gen = torch.Generator().manual_seed(seed)
    x, y = obs, torch.as_tensor(labels)  # x: a _Normalised, read a batch at a time
    ret, mask = torch.as_tensor(returns), torch.as_tensor(valid, dtype=torch.float32)
    w = None if weights is None else torch.as_tensor(weights, dtype=torch.float32)
    bs, n = spec["batch_size"], len(x)
    before = _losses_over(policy, x, y, ret, mask)[0]
    policy.set_training_mode(True)
    for _ in range(epochs):
        order = torch.randperm(n, generator=gen)
        for start in range(0, n, bs):
            b = order[start : start + bs]
            xb = x[b.numpy()]
            action_loss, value_loss = _losses(policy, xb, y[b], ret[b], mask[b], None if w is None else w[b])
            loss = action_loss + 0.5 * value_loss
            if spec["smoothness"]:
                moved = xb + spec["smoothness_noise"] * torch.randn(xb.shape, generator=gen)
                mean = policy.get_distribution(torch.cat([xb, moved])).distribution.mean
                loss = loss + spec["smoothness"] * ((mean[: len(xb)] - mean[len(xb) :]) ** 2).mean()
            optimizer.zero_grad()
            loss.backward()
            torch.nn.utils.clip_grad_norm_(params, 0.5)
            optimizer.step()
    policy.set_training_mode(False)
    action_loss, value_loss = _losses_over(policy, x, y, ret, mask)
    return {"action_mse_before": before, "action_mse": action_loss, "value_mse": value_loss}


def _losses_over(policy, x, y, ret, mask, chunk: int = 65_536) -> tuple[float, float]:
    """The action and value losses over all samples, a chunk at a time."""
    action_sum = value_sum = 0.0
    with torch.no_grad():
        for start in range(0, len(x), chunk):
            b = slice(start, start + chunk)
            mean = policy.get_distribution(x[b]).distribution.mean
            value = policy.predict_values(x[b]).squeeze(-1)
            action_sum += float(((mean - y[b]) ** 2).sum())
            value_sum += float((mask[b] * (value - ret[b]) ** 2).sum())
    return action_sum / (len(x) * y.shape[1]), value_sum / max(float(mask.sum()), 1.0)


def _losses(policy, x, y, ret, mask, weight=None):
    mean = policy.get_distribution(x).distribution.mean
    value = policy.predict_values(x).squeeze(-1)
    if weight is None:
        action_loss = ((mean - y) ** 2).mean()
    else:
        action_loss = (weight * ((mean - y) ** 2).mean(dim=1)).sum() / weight.sum()
    value_loss = (mask * (value - ret) ** 2).sum() / mask.sum().clamp(min=1.0)
    return action_loss, value_loss


__all__ = ["base_env", "behaviour_clone", "failed_samples"]
