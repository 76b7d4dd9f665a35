"""Plain Stable-Baselines3 PPO learns to hover: SB3's own ``PPO`` and ``MlpPolicy`` on
``make_vec_env``, with the settings of agilequad's hover profile (its first, ideal-vehicle stage).

    python examples/sb3_hover.py [--timesteps 1500000] [--seed 0] [--out hover-sb3]

It trains, saves ``OUT/model.zip`` and ``OUT/vecnormalize.pkl`` as rl-baselines3-zoo does, then flies
100 fresh episodes deterministically and prints the success rate. ``agilequad import
OUT/model.zip --task hover --vecnormalize OUT/vecnormalize.pkl --trust-pickle --out pilot.zip``
then makes a pilot of it for ``agilequad eval``. docs/python.md gives the env-steps it needs.
"""

import argparse
import time
from pathlib import Path

import numpy as np
from stable_baselines3 import PPO
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import VecNormalize

import agilequad  # noqa: F401  (registers the agilequad/... env ids)

ENV_ID = "agilequad/Hover-v0"
ENV_KWARGS = {
    "normalize_actions": True,  # MlpPolicy acts in [-1, 1]: mapped to thrusts in [0, 3.68] N
    "error_integral": True,  # the position error's integral in the observation (integral action)
    "error_integral_radius_m": 1.0,
    "action_history": 2,  # the last two commands in the observation
    "reward_weights": {"in_tolerance": 5.0},
}
PPO_SETTINGS = dict(
    learning_rate=1e-3, n_steps=64, batch_size=2048, n_epochs=5, gamma=0.99, gae_lambda=0.95,
    clip_range=0.2, ent_coef=0.0, max_grad_norm=0.5, policy_kwargs={"log_std_init": -1.0, "net_arch": [128, 128]},
)  # fmt: skip
N_ENVS = 256


def success_rate(model, venv: VecNormalize, episodes: int = 100, seed: int = 10_000) -> float:
    """Deterministic episodes on fresh seeds, with the training statistics frozen."""
    env = VecNormalize(make_vec_env(ENV_ID, n_envs=episodes, env_kwargs=ENV_KWARGS, seed=seed), training=False,
                       norm_reward=False)  # fmt: skip
    env.obs_rms = venv.obs_rms
    obs, done, succeeded = env.reset(), np.zeros(episodes, bool), np.zeros(episodes, bool)
    while not done.all():
        obs, _, ended, infos = env.step(model.predict(obs, deterministic=True)[0])
        for i in np.flatnonzero(ended & ~done):
            succeeded[i] = infos[i].get("is_success", False)
        done |= ended
    return float(succeeded.mean())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--timesteps", type=int, default=1_500_000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("hover-sb3"))
    args = parser.parse_args()
    venv = VecNormalize(make_vec_env(ENV_ID, n_envs=N_ENVS, env_kwargs=ENV_KWARGS, seed=args.seed), gamma=0.99)
    model = PPO("MlpPolicy", venv, seed=args.seed, device="cpu", **PPO_SETTINGS)
    start = time.perf_counter()
    model.learn(total_timesteps=args.timesteps)
    minutes = (time.perf_counter() - start) / 60
    args.out.mkdir(parents=True, exist_ok=True)
    model.save(args.out / "model.zip")
    venv.save(str(args.out / "vecnormalize.pkl"))
    rate = success_rate(model, venv)
    print(f"hover, plain SB3 PPO: {model.num_timesteps:,} env-steps in {minutes:.1f} min; "
          f"success {rate:.0%} of 100 fresh episodes")  # fmt: skip


if __name__ == "__main__":
    main()
