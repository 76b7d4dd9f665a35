"""The learner: FastPPO's update is SB3's PPO update, computed without autograd, and its rollouts
are SB3's; the policy's pieces (bounded mean, fast tanh, the fused forward, closed-form
log-probabilities, fused Adam) and the allocator setting agree with what they replace."""

import copy
import subprocess
import sys

import numpy as np
import pytest
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm
from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

from agilequad.envs.sb3 import BatchVecNormalize, QuadRotorSB3VecEnv
from agilequad.evaluation import Pilot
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


def test_mean_grad_floor_keeps_tanh_forward_and_survives_save_and_load(tmp_path):
    import torch
    from stable_baselines3 import PPO

    from agilequad.envs.sb3 import QuadRotorSB3VecEnv
    from agilequad.training.policy import BoundedMean, BoundedMeanPolicy

    u = torch.tensor([0.0, 1.0, 5.0, -6.0], requires_grad=True)
    floored = BoundedMean(0.1)(u)
    floored.sum().backward()
    assert torch.equal(floored.detach(), torch.tanh(u.detach()))  # the forward pass is tanh exactly
    slope = 1.0 - torch.tanh(u.detach()) ** 2
    assert torch.allclose(u.grad, torch.clamp(slope, min=0.1))  # saturated: 0.1, not ~1e-4
    u.grad = None
    BoundedMean(0.0)(u).sum().backward()
    assert torch.allclose(u.grad, slope)  # no floor: the plain tanh gradient
    with pytest.raises(ValueError, match="mean_grad_floor"):
        BoundedMean(2.0)

    model = PPO(BoundedMeanPolicy, QuadRotorSB3VecEnv("hover", 2), n_steps=8, batch_size=16,
                policy_kwargs={"mean_grad_floor": 0.2}, device="cpu")  # fmt: skip
    model.save(tmp_path / "m.zip")
    loaded = PPO.load(tmp_path / "m.zip", device="cpu")
    assert loaded.policy.action_net[1].grad_floor == 0.2


@pytest.mark.parametrize("use_sde", [False, True], ids=["gaussian", "gsde"])
def test_a_pilot_flies_a_policy_straight_after_an_update(use_sde):
    from stable_baselines3 import PPO

    venv = QuadRotorSB3VecEnv("hover", 2)
    model = PPO("MlpPolicy", venv, n_steps=8, batch_size=16, n_epochs=1, seed=0, device="cpu", use_sde=use_sde)
    model.learn(16)  # the policy now holds the last minibatch's distribution, inside a graph
    pilot = Pilot(model.policy, {"task": "hover", "obs_dim": venv.task.obs_dim, "env_kwargs": {}})
    obs = venv.reset()
    actions = pilot(obs)  # before predict, which would replace that distribution
    expected, _ = model.predict(obs, deterministic=True)
    low, high = pilot.action_low, pilot.action_high
    assert np.allclose(actions, low + (np.clip(expected, -1, 1) + 1) / 2 * (high - low), atol=1e-4)


def test_fused_adam_takes_the_same_steps_as_the_plain_one():
    import torch
    from stable_baselines3 import PPO

    from agilequad.training.train import use_fused_adam

    venv = QuadRotorSB3VecEnv("hover", 2)
    plain, fused = (PPO("MlpPolicy", venv, n_steps=8, batch_size=16, seed=0, device="cpu") for _ in range(2))
    use_fused_adam(fused)
    assert not plain.policy.optimizer.param_groups[0]["fused"]
    rng = torch.Generator().manual_seed(0)
    for _ in range(5):
        grads = [torch.randn(p.shape, generator=rng) for p in plain.policy.parameters()]
        for model in (plain, fused):
            for p, g in zip(model.policy.parameters(), grads):
                p.grad = g.clone()
            model.policy.optimizer.step()
    for a, b in zip(plain.policy.parameters(), fused.policy.parameters()):
        assert torch.allclose(a, b, atol=1e-6)
    moved = max(
        (a - b).abs().max().item()
        for a, b in zip(plain.policy.parameters(), PPO("MlpPolicy", venv, seed=0, device="cpu").policy.parameters())
    )
    assert moved > 1e-3  # the steps did move the parameters


def test_fast_tanh_is_tanh_forward_and_backward():
    import torch

    from agilequad.training.policy import FastTanh

    u = torch.cat([torch.linspace(-30.0, 30.0, 20001), torch.tensor([0.0, 1e-30, -1e-6, float("inf"), -float("inf")])])
    u.requires_grad_(True)
    fast = FastTanh()(u)
    (fast * torch.cos(u.detach())).sum().backward()  # an upstream gradient that varies
    fast_grad, u.grad = u.grad.clone(), None
    exact = torch.tanh(u)
    (exact * torch.cos(u.detach())).sum().backward()
    finite = torch.isfinite(u.detach())
    assert torch.allclose(fast.detach(), exact.detach(), rtol=0.0, atol=3e-7)
    assert torch.allclose(fast_grad[finite], u.grad[finite], rtol=0.0, atol=1e-6)


def test_policies_fly_their_hidden_layers_with_fast_tanh_and_agree_with_tanh():
    import torch
    from torch import nn

    from agilequad.models import load_model
    from agilequad.pilots import pilot_path
    from agilequad.training.policy import FastTanh

    model, _ = load_model(pilot_path("hover"))
    extractor = model.policy.mlp_extractor
    layers = [*extractor.policy_net, *extractor.value_net]
    assert sum(type(layer) is FastTanh for layer in layers) == 4 and not any(type(m) is nn.Tanh for m in layers)
    obs = torch.randn(512, model.observation_space.shape[0], generator=torch.Generator().manual_seed(0))

    def exact(net):  # the same Linear layers with torch.tanh between them
        x = obs
        for layer in net:
            x = torch.tanh(x) if isinstance(layer, nn.Tanh) else layer(x)
        return x

    with torch.no_grad():
        for net in (extractor.policy_net, extractor.value_net):
            assert torch.allclose(net(obs), exact(net), rtol=0.0, atol=1e-6)


@pytest.mark.parametrize("net_arch", [[128, 128], {"pi": [128, 128], "vf": [64, 64]}, [32]])
def test_the_rollout_forward_samples_what_sb3s_would(net_arch):
    import torch
    from stable_baselines3.common.policies import ActorCriticPolicy

    from agilequad.training.policy import BoundedMeanPolicy

    env = QuadRotorSB3VecEnv("flip", 4)
    policy = BoundedMeanPolicy(
        env.observation_space, env.action_space, lambda _: 1e-3, net_arch=net_arch, log_std_init=-0.7
    )
    assert policy._rollout_layers() is not None
    obs = torch.randn(300, env.observation_space.shape[0], generator=torch.Generator().manual_seed(1))
    with torch.no_grad():
        for deterministic in (False, True):
            torch.manual_seed(7)
            fused = policy(obs, deterministic)
            torch.manual_seed(7)
            reference = ActorCriticPolicy.forward(policy, obs, deterministic)  # SB3's, through the modules
            for got, want in zip(fused, reference):
                assert got.shape == want.shape
                assert torch.allclose(got, want, rtol=0.0, atol=2e-6)
            assert not torch.equal(fused[0], policy(obs, deterministic)[0]) or deterministic  # a fresh draw each call
    with torch.enable_grad():  # inside autograd (an update), SB3's path, with a graph to the weights
        actions, values, log_prob = policy(obs)
        assert values.requires_grad and log_prob.requires_grad


def test_the_closed_form_log_probability_and_entropy_are_sb3s_and_so_are_their_gradients():
    import torch
    from stable_baselines3.common.policies import ActorCriticPolicy

    from agilequad.training.policy import BoundedMeanPolicy

    env = QuadRotorSB3VecEnv("hover", 4, action_history=2, error_integral=True)
    policy = BoundedMeanPolicy(env.observation_space, env.action_space, lambda _: 1e-3, log_std_init=-1.3)
    generator = torch.Generator().manual_seed(2)
    obs = torch.randn(500, env.observation_space.shape[0], generator=generator)
    actions = torch.rand(500, 4, generator=generator) * 2.2 - 1.1  # some outside the box, as clipped samples are not

    def loss_and_grads(evaluate):
        values, log_prob, entropy = evaluate(policy, obs, actions)
        loss = (values.flatten() * torch.cos(log_prob)).mean() - 0.01 * entropy.mean() + log_prob.mean()
        grads = torch.autograd.grad(loss, list(policy.parameters()))
        return (values, log_prob, entropy), grads

    (ours, our_grads), (theirs, their_grads) = (
        loss_and_grads(f) for f in (BoundedMeanPolicy.evaluate_actions, ActorCriticPolicy.evaluate_actions)
    )
    for got, want in zip(ours, theirs):
        assert got.shape == want.shape and torch.allclose(got, want, rtol=1e-6, atol=1e-5)
    for got, want in zip(our_grads, their_grads):
        assert torch.allclose(got, want, rtol=1e-5, atol=1e-6)


def test_keep_freed_memory_stops_the_page_faults_of_fresh_activations():
    # A minibatch's worth of fresh 1 MB activations, all freed at its end, 50 times over: with
    # glibc's default the freed heap top is trimmed and every new block page-faults in again.
    code = (
        "import resource, sys\n"
        "import numpy as np\n"
        "from agilequad.training.train import keep_freed_memory\n"
        "if sys.argv[1] == 'keep':\n"
        "    keep_freed_memory()\n"
        "def minibatch():\n"
        "    blocks = [np.ones(1 << 18, dtype=np.float32) for _ in range(8)]\n"
        "    del blocks\n"
        "minibatch()\n"
        "f0 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt\n"
        "for _ in range(50):\n"
        "    minibatch()\n"
        "print(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - f0)\n"
    )
    faults = {
        mode: int(subprocess.run([sys.executable, "-c", code, mode], capture_output=True, text=True, check=True).stdout)
        for mode in ("default", "keep")
    }
    # Measured: 100,816 page faults with glibc's default (50 x 8 MB of 4 KB pages), 0 kept.
    assert faults["keep"] * 4 < faults["default"], faults


class _Teacher:
    """A stateful teacher for the anchor's tests: a fixed function of the state it is shown, and
    a record of what it was shown."""

    def __init__(self, sim) -> None:
        self.sim, self.seen = sim, []

    def __call__(self, obs):
        self.seen.append(obs.copy())
        low, high = self.sim.action_low, self.sim.action_high
        return low + (high - low) * (0.5 + 0.4 * np.tanh(obs[:, 13:17]))


def _anchored(weight, **kwargs):
    model = _model(**kwargs)
    model.anchor = (_Teacher(model.env.sim), weight)
    model.collect_rollouts(model.env, model._init_callback(None), model.rollout_buffer, model.n_steps)
    return model


def test_the_anchor_labels_each_state_before_it_is_acted_on():
    from agilequad.envs.actions import action_to_normalised

    model = _anchored(1.0)
    teacher, sim = model.anchor[0], model.env.sim
    assert len(teacher.seen) == model.n_steps  # once a step: a stateful teacher sees each state once
    for step, shown in enumerate(list(teacher.seen)):
        assert np.allclose(shown, model.rollout_buffer.observations[step], atol=1e-6)  # no normaliser here
        want = np.clip(action_to_normalised(teacher(shown), sim.action_low, sim.action_high), -1, 1)
        assert np.allclose(model._anchor_labels[step], want, atol=1e-6)


@pytest.mark.parametrize("settings", [{}, {"policy_kwargs": {"log_std_init": -0.5, "mean_grad_floor": 0.2}}])
def test_the_anchors_gradient_is_its_squared_error_differentiated(settings):
    model = _anchored(2.5, **settings)
    layers = model._closed_form_layers()
    buf = model.rollout_buffer
    obs, actions, _, old_log_prob, advantages, returns = (
        torch.from_numpy(buf.swap_and_flatten(getattr(buf, name).copy()))[:64] for name in FIELDS
    )
    labels = torch.from_numpy(buf.swap_and_flatten(model._anchor_labels))[:64]
    args = (obs, actions, old_log_prob.flatten(), advantages.flatten(), returns.flatten(), 0.2)
    plain, plain_row = model._gradients(layers, *args)
    anchored, row = model._gradients(layers, *args, labels)
    mean = model.policy.get_distribution(obs).distribution.mean
    loss = 2.5 * ((mean - labels) ** 2).mean()
    params = [p for p, _ in plain]
    wanted = torch.autograd.grad(loss, params, allow_unused=True)
    for (p, with_anchor), (_, without), want in zip(anchored, plain, wanted):
        want = torch.zeros_like(p) if want is None else want  # the critic's and the std's: untouched
        assert torch.allclose(with_anchor - without, want, rtol=1e-4, atol=1e-7)
    assert torch.equal(row[:5], plain_row) and torch.isclose(row[5], loss / 2.5)


def test_an_anchored_update_pulls_the_policy_to_its_teacher_and_saves_without_it(tmp_path):
    model = _anchored(100.0)
    buf = model.rollout_buffer
    labels = torch.from_numpy(buf.swap_and_flatten(model._anchor_labels))
    obs = torch.from_numpy(buf.swap_and_flatten(buf.observations.copy()))

    def miss(parameters):
        policy = copy.deepcopy(model.policy)
        torch.nn.utils.vector_to_parameters(torch.nn.utils.parameters_to_vector(parameters), policy.parameters())
        with torch.no_grad():
            return float(((policy.get_distribution(obs).distribution.mean - labels) ** 2).mean())

    before = miss(model.policy.parameters())
    anchored, logged = _update(model, FastPPO.train)
    teacher, model.anchor = model.anchor, None
    plain, _ = _update(model, FastPPO.train)
    assert miss(anchored) < 0.7 * before and miss(anchored) < 0.7 * miss(plain)
    assert logged["anchor_mse"] > 0
    model.anchor = teacher
    model.save(tmp_path / "m.zip")  # the teacher (a simulator's) is not saved with the model
    assert FastPPO.load(tmp_path / "m.zip", device="cpu").anchor is None
