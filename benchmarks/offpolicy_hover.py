"""Off-policy learners on the hover: SAC or TD3 from SB3 (PyTorch) or from sbx (JAX).

    python benchmarks/offpolicy_hover.py [--lib sb3|sbx] [--algo sac|td3] [--n-envs 16]
        [--gradient-steps 1] [--budget-s 300] [--eval-every 50000] [--seed 0]

The env is the default hover profile's first stage (the ideal vehicle, the same env options),
with VecNormalize on observations and rewards as PPO trains; every ``--eval-every`` env-steps
the deterministic policy flies the 100 evaluation episodes that ``agilequad train`` evaluates
with (same env options, same seeds). Stops at the first evaluation at or above 95 % or at the
wall-clock budget, and prints one line per evaluation: env-steps, gradient steps, wall-clock
(evaluations included, as in time to skill), success. ``--lib sbx`` needs the extra
``pip install 'agilequad[jax]'`` (sbx-rl and JAX).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from agilequad.evaluation import evaluate
from agilequad.training.config import load_profile
from agilequad.training.pretrain import base_env
from agilequad.training.train import TRAIN_EVAL_SEED, env_kwargs_of, make_train_env, stage_at


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--lib", choices=["sb3", "sbx"], default="sb3")
    parser.add_argument("--algo", choices=["sac", "td3"], default="sac")
    parser.add_argument("--n-envs", type=int, default=16)
    parser.add_argument("--gradient-steps", type=int, default=1, help="gradient steps per step of the n-envs batch")
    parser.add_argument("--batch-size", type=int, default=256)
    parser.add_argument("--learning-starts", type=int, default=10_000)
    parser.add_argument("--budget-s", type=float, default=300.0)
    parser.add_argument("--eval-every", type=int, default=50_000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    if args.lib == "sbx":
        try:
            from sbx import SAC, TD3
        except ImportError:
            raise SystemExit("--lib sbx needs sbx: pip install 'agilequad[jax]'") from None
    else:
        from stable_baselines3 import SAC, TD3
    hp = load_profile("hover")
    stage = stage_at(hp, 0)
    venv = make_train_env("hover", {**hp, "n_envs": args.n_envs}, stage=stage, seed=args.seed)
    algo = {"sac": SAC, "td3": TD3}[args.algo]
    model = algo("MlpPolicy", venv, batch_size=args.batch_size, learning_starts=args.learning_starts,
                 gradient_steps=args.gradient_steps, train_freq=1, gamma=hp["gamma"], seed=args.seed, verbose=0)  # fmt: skip
    to_thrusts = base_env(venv).to_thrusts
    eval_kwargs = env_kwargs_of({"hyperparams": hp})

    def pilot(obs: np.ndarray) -> np.ndarray:
        action, _ = model.predict(venv.normalize_obs(obs), deterministic=True)
        return to_thrusts(action)

    print(f"{args.lib} {args.algo.upper()}, hover (first stage of the default profile), {args.n_envs} drones, "
          f"{args.gradient_steps} gradient step(s) of {args.batch_size} per batch step, seed {args.seed}")  # fmt: skip
    print("| env-steps | gradient steps | wall-clock [s] | success |")
    print("| --- | --- | --- | --- |")
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < args.budget_s:
        model.learn(args.eval_every, reset_num_timesteps=False)
        success = evaluate("hover", pilot, 100, TRAIN_EVAL_SEED, eval_kwargs).success_rate
        wall = time.perf_counter() - t0
        grad_steps = getattr(model, "_n_updates", 0)
        print(f"| {model.num_timesteps:,} | {grad_steps:,} | {wall:.1f} | {100 * success:.0f} % |", flush=True)
        if success >= 0.95:
            break


if __name__ == "__main__":
    main()
