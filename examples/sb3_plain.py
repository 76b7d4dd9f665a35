"""Plain Stable-Baselines3 learns every agilequad task: SB3's own ``PPO`` on ``make_vec_env``, with
the settings of agilequad's training profiles (their ideal-vehicle stages). The hover uses SB3's
``MlpPolicy``; the dive, slalom and flip agilequad's ``BoundedMeanPolicy`` (``MlpPolicy`` with tanh
on the action mean), as the profiles do.

    python examples/sb3_plain.py TASK [--timesteps N] [--seed 0] [--out DIR]

TASK is hover, dive, slalom or flip. It trains (the flip first learns the roll alone, as the
profile's curriculum does), saves ``DIR/model.zip`` and ``DIR/vecnormalize.pkl`` as rl-zoo3 does,
flies 100 fresh episodes deterministically and prints the success rate. Then

    agilequad import DIR/model.zip --task TASK --vecnormalize DIR/vecnormalize.pkl --trust-pickle \\
        --env-kwargs '<the ENV_KWARGS it printed>' --out pilot.zip
    agilequad eval TASK --model pilot.zip

judges it with agilequad's own tools. docs/python.md gives the env-steps each task needed.
"""

import argparse
import json
import time
from pathlib import Path

import numpy as np
from stable_baselines3 import PPO
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import VecNormalize

import agilequad  # noqa: F401  (registers the agilequad/... env ids)

PPO_SETTINGS = dict(
    n_steps=64, batch_size=4096, n_epochs=5, gamma=0.99, gae_lambda=0.95, clip_range=0.2, ent_coef=0.0,
    max_grad_norm=0.5, policy_kwargs={"log_std_init": -1.0, "net_arch": [128, 128]},
)  # fmt: skip
N_ENVS = 256
BOUNDED = "bounded"
"""agilequad's BoundedMeanPolicy: SB3's MlpPolicy with tanh on the action mean. With MlpPolicy's
unbounded mean the dive's policy drifts past the thrust limits, where clipping hides the gradient:
0 % at 3 M env-steps (docs/python.md)."""

TASKS = {
    # env_kwargs of the task; then stages: (env-steps, env_kwargs changes, learning rate); the last runs to the end
    "hover": dict(
        env_kwargs={
            "error_integral": True,
            "error_integral_radius_m": 1.0,
            "action_history": 2,
            "reward_weights": {"in_tolerance": 5.0},
        },  # fmt: skip
        stages=[(None, {}, 1e-3)],
        timesteps=1_500_000,
        ppo={"batch_size": 2048},
    ),
    # the dive trains under the randomised vehicle from the start, as its profile does (on the ideal
    # vehicle alone it settled on hovering: 0 % at 3 M env-steps, docs/python.md)
    "dive": dict(
        env_kwargs={}, stages=[(None, {"realism": "realistic"}, 3e-4)], timesteps=3_000_000, ppo={}, policy=BOUNDED
    ),
    "slalom": dict(
        env_kwargs={
            "end_on_miss": True,
            "start_height_spread_m": 1.0,
            "start_lateral_spread_m": 1.0,
            "reward_weights": {"height_approach": 10.0},
        },  # fmt: skip
        stages=[(None, {"start_gate": "through"}, 1e-3)],
        timesteps=3_500_000,
        ppo={},
    ),
    "flip": dict(
        env_kwargs={"recover": True, "reward_weights": {"recovery_rate": -1.0, "recovery_rate_change": -10.0}},
        stages=[(1_000_000, {"recover": False, "reward_variant": "roll"}, 3e-4), (None, {}, 3e-4)],
        timesteps=4_000_000,
        ppo={},
    ),
}


def vec_env(task: str, env_kwargs: dict, n_envs: int, seed: int):
    kwargs = {"normalize_actions": True, **env_kwargs}  # MlpPolicy acts in [-1, 1]; mapped to the thrusts
    return make_vec_env(f"agilequad/{task.capitalize()}-v0", n_envs=n_envs, env_kwargs=kwargs, seed=seed)


def success_rate(model, task: str, env_kwargs: dict, obs_rms, episodes: int = 100, seed: int = 10_000) -> float:
    """Deterministic episodes on fresh seeds, with the training statistics frozen."""
    env = VecNormalize(vec_env(task, env_kwargs, episodes, seed), training=False, norm_reward=False)
    env.obs_rms = obs_rms
    obs, done, succeeded = env.reset(), np.zeros(episodes, bool), np.zeros(episodes, bool)
    while not done.all():
        obs, _, ended, infos = env.step(model.predict(obs, deterministic=True)[0])
        for i in np.flatnonzero(ended & ~done):
            succeeded[i] = infos[i].get("is_success", False)
        done |= ended
    return float(succeeded.mean())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("task", choices=sorted(TASKS))
    parser.add_argument("--timesteps", type=int, help="env-steps in all (default: the task's, docs/python.md)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, help="where to save the model (default: sb3-TASK)")
    args = parser.parse_args()
    spec = TASKS[args.task]
    total, out = args.timesteps or spec["timesteps"], args.out or Path(f"sb3-{args.task}")
    model, venv, start = None, None, time.perf_counter()
    for k, (until, changes, learning_rate) in enumerate(spec["stages"]):
        kwargs = {**spec["env_kwargs"], **changes}
        stage = VecNormalize(vec_env(args.task, kwargs, N_ENVS, args.seed + k), gamma=0.99)
        if venv is not None:  # the next stage goes on with the statistics learnt so far
            stage.obs_rms, stage.ret_rms = venv.obs_rms, venv.ret_rms
        venv = stage
        settings = {**PPO_SETTINGS, **spec["ppo"], "learning_rate": learning_rate}
        if model is None:
            policy = "MlpPolicy"
            if spec.get("policy") == BOUNDED:
                from agilequad.training.policy import BoundedMeanPolicy as policy

                # this script normalises the observations itself: no warning for a plain predict
                settings["policy_kwargs"] = {**settings["policy_kwargs"], "plain_load_warning": False}
            model = PPO(policy, venv, seed=args.seed, device="cpu", **settings)
        else:
            model.set_env(venv)
            model.learning_rate = learning_rate
            model._setup_lr_schedule()
        model.learn(total_timesteps=(until or total) - model.num_timesteps, reset_num_timesteps=False)
    minutes = (time.perf_counter() - start) / 60
    out.mkdir(parents=True, exist_ok=True)
    model.save(out / "model.zip")
    venv.save(str(out / "vecnormalize.pkl"))
    rate = success_rate(model, args.task, spec["env_kwargs"], venv.obs_rms)
    print(f"{args.task}, plain SB3 PPO: {model.num_timesteps:,} env-steps in {minutes:.1f} min; "
          f"success {rate:.0%} of 100 fresh episodes; ENV_KWARGS {json.dumps(spec['env_kwargs'])}")  # fmt: skip


if __name__ == "__main__":
    main()
