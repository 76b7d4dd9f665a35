"""FastPPO's update is SB3's PPO update, computed without autograd, and its rollouts are SB3's."""

import copy

import numpy as np
import pytest
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm
from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

from agilequad.envs.sb3 import BatchVecNormalize, QuadRotorSB3VecEnv
from agilequad.training.learner import BUFFER_FIELDS as FIELDS
from agilequad.training.learner import FastPPO
from agilequad.training.policy import BoundedMeanPolicy
from agilequad.training.train import use_fused_adam

LOGGED = ("policy_gradient_loss", "value_loss", "entropy_loss", "clip_fraction", "approx_kl", "loss", "std")


def _model(**kwargs):
    env = QuadRotorSB3VecEnv("hover", 16, action_history=2, error_integral=True)
    env.seed(3)
    settings = {"n_steps": 32, "batch_size": 128, "n_epochs": 3, "learning_rate": 1e-3, "seed": 0}
    settings.update(kwargs)
    policy_kwargs = settings.pop("policy_kwargs", {"log_std_init": -1.0})
    model = FastPPO(BoundedMeanPolicy, env, device="cpu", policy_kwargs=policy_kwargs, **settings)
    model.learn(2 * 32 * 16)  # two updates in, so that Adam has moments and the ratios are not all 1
    use_fused_adam(model)
    return model


def _update(model, update):
    """One update from the model's present state and rollout, which it then gets back; the
    parameters and the logged values after the update."""
    buf = model.rollout_buffer
    saved = (
        copy.deepcopy(model.policy.state_dict()),
        copy.deepcopy(model.policy.optimizer.state_dict()),
        {name: getattr(buf, name).copy() for name in FIELDS},
        buf.generator_ready,
        model._n_updates,
    )
    np.random.seed(11)  # the minibatch order
    update(model)
    logged = {k.split("/")[1]: v for k, v in model.logger.name_to_value.items() if k.startswith("train/")}
    after = [p.detach().clone() for p in model.policy.parameters()]
    weights, optimizer, data, buf.generator_ready, model._n_updates = saved
    model.policy.load_state_dict(weights)
    model.policy.optimizer.load_state_dict(optimizer)
    for name, value in data.items():
        setattr(buf, name, value)
    return after, logged


@pytest.mark.parametrize(
    "settings",
    [
        {},
        {"ent_coef": 0.01, "normalize_advantage": False, "clip_range": 0.05, "max_grad_norm": 0.05},
        {"policy_kwargs": {"log_std_init": -0.5, "mean_grad_floor": 0.2, "net_arch": {"pi": [64, 32], "vf": [48]}}},
        {"target_kl": 3e-3},  # stops early, after a few steps of the first epoch
    ],
)
def test_the_closed_form_update_is_sb3s(settings):
    model = _model(**settings)
    assert model._closed_form_layers() is not None
    theirs, their_log = _update(model, PPO.train)
    ours, our_log = _update(model, FastPPO.train)
    before = list(model.policy.parameters())
    moved = max((a - b).abs().max().item() for a, b in zip(theirs, before))
    assert moved > 1e-4  # the update did something to compare
    for got, want in zip(ours, theirs):
        assert torch.allclose(got, want, rtol=1e-5, atol=1e-6), (got - want).abs().max()
    for key in LOGGED:
        assert our_log[key] == pytest.approx(float(their_log[key]), rel=1e-4, abs=1e-7), key
    assert our_log["n_updates"] == their_log["n_updates"]
    if "target_kl" in settings:
        assert our_log["n_updates"] == model._n_updates + 1  # stopped in the first epoch, as SB3 did


def test_what_the_closed_form_does_not_cover_trains_with_sb3s_update():
    for model in (_model(clip_range_vf=0.2), _model(use_sde=True, policy_kwargs={"log_std_init": -2.0})):
        assert model._closed_form_layers() is None
        theirs, _ = _update(model, PPO.train)
        ours, _ = _update(model, FastPPO.train)
        for got, want in zip(ours, theirs):
            assert torch.equal(got, want)


def _rollout(collect, normaliser):
    env = VecMonitor(QuadRotorSB3VecEnv("hover", 16, max_episode_steps=20))  # time-outs inside a rollout
    env.seed(5)
    model = FastPPO(BoundedMeanPolicy, normaliser(env), n_steps=48, batch_size=96, seed=0, device="cpu")
    model.learn(1)  # set up, one rollout and update in
    callback = model._init_callback(None)
    torch.manual_seed(9)
    for _ in range(3):
        collect(model, model.env, callback, model.rollout_buffer, model.n_steps)
    return model


def test_the_rollout_is_sb3s():
    ours = _rollout(FastPPO.collect_rollouts, BatchVecNormalize)
    for theirs in (
        _rollout(OnPolicyAlgorithm.collect_rollouts, BatchVecNormalize),
        _rollout(OnPolicyAlgorithm.collect_rollouts, VecNormalize),  # SB3's normaliser, one drone at a time
    ):
        assert ours.num_timesteps == theirs.num_timesteps
        for name in (*FIELDS, "rewards", "episode_starts"):
            ours_, theirs_ = getattr(ours.rollout_buffer, name), getattr(theirs.rollout_buffer, name)
            assert np.allclose(ours_, theirs_, atol=1e-6), name
        assert np.allclose(_episodes(ours), _episodes(theirs), atol=1e-4)
        assert list(ours.ep_success_buffer) == list(theirs.ep_success_buffer)
    assert sum(length == 20 for _, length in _episodes(ours)) >= 16  # time-outs, which bootstrap


def _episodes(model):
    return [(info["r"], info["l"]) for info in model.ep_info_buffer]  # not "t", the wall-clock
