"""Where PPO training time goes: rollout (simulator vs policy), advantages, update, evaluation.

    python benchmarks/train_profile.py [--task dive] [--steps 1000000] [--threads 2] [--stage last]
        [--learner fast|sb3]

Trains a stage of the default profile (its last, randomised one by default; ``--stage first`` is
the one a time-to-skill trial spends its time in) through the code behind ``agilequad train`` and
times SB3's phases by wrapping them; prints a markdown table. ``--learner sb3`` trains with SB3's
own ``PPO`` class instead of ``agilequad train``'s :class:`~agilequad.training.learner.FastPPO`.
"""

from __future__ import annotations

import argparse
import time
from collections import defaultdict

import torch
from stable_baselines3 import PPO
from stable_baselines3.common.buffers import RolloutBuffer

from agilequad.envs.sb3 import QuadRotorSB3VecEnv
from agilequad.evaluation import EVAL_SEED, Pilot, evaluate
from agilequad.models import normalisation_state
from agilequad.training.config import algorithm_kwargs, load_profile
from agilequad.training.learner import FastPPO
from agilequad.training.train import (
    keep_freed_memory,
    make_train_env,
    model_meta,
    resolve_config,
    stage_at,
    use_fused_adam,
)

TIMES: dict[str, float] = defaultdict(float)


def timed(name, fn):
    def wrapper(*args, **kwargs):
        t0 = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            TIMES[name] += time.perf_counter() - t0

    return wrapper


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--task", default="dive")
    parser.add_argument("--steps", type=int, default=1_000_000)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument(
        "--stage",
        choices=["first", "last"],
        default="last",
        help="the profile's first stage (what time to skill measures) or its last (most of a run)",
    )
    parser.add_argument(
        "--learner", choices=["fast", "sb3"], default="fast", help="FastPPO (agilequad train's) or SB3's PPO"
    )
    args = parser.parse_args()
    keep_freed_memory()  # as agilequad train does
    torch.set_num_threads(args.threads)
    hp = load_profile(args.task)
    config = resolve_config(args.task, "default", overrides={}, seed=0)
    stage = stage_at(hp, 0 if args.stage == "first" else hp["n_timesteps"] - 1)
    venv = make_train_env(args.task, hp, stage=stage, seed=0)
    QuadRotorSB3VecEnv.step_wait = timed("simulator (env step, autoreset, infos)", QuadRotorSB3VecEnv.step_wait)
    RolloutBuffer.compute_returns_and_advantage = timed("advantages (GAE)", RolloutBuffer.compute_returns_and_advantage)
    algorithm = FastPPO if args.learner == "fast" else PPO
    model = algorithm(env=venv, seed=0, device="cpu", verbose=0, **algorithm_kwargs({**hp, **stage}))
    use_fused_adam(model)  # as agilequad train does
    model.collect_rollouts = timed("rollout, in all", model.collect_rollouts)
    model.train = timed("update (5 epochs of minibatch SGD)", model.train)
    t0 = time.perf_counter()
    model.learn(total_timesteps=args.steps)
    total = time.perf_counter() - t0
    pilot = Pilot(model.policy, model_meta(config, model, venv=venv, run_dir=None), normalisation_state(venv))
    t1 = time.perf_counter()
    evaluate(args.task, pilot, 100, EVAL_SEED, {"reward_variant": hp["reward_variant"], **hp.get("env_kwargs", {})})
    eval_s = time.perf_counter() - t1
    sim = TIMES["simulator (env step, autoreset, infos)"]
    rollout = TIMES["rollout, in all"]
    print(f"{args.task}, {args.learner} learner, {model.num_timesteps:,} env-steps, realism {stage.get('realism')}, torch threads {args.threads}: "
          f"{total:.1f} s ({model.num_timesteps / total:,.0f} env-steps/s); nothing else running")  # fmt: skip
    print("| phase | seconds | share |")
    print("| --- | --- | --- |")
    rows = [
        ("simulator: the batched env step, autoreset, infos", sim),
        ("policy forward, VecNormalize, VecMonitor, buffer writes", rollout - sim - TIMES["advantages (GAE)"]),
        ("advantages (GAE)", TIMES["advantages (GAE)"]),
        ("update (5 epochs of minibatch SGD)", TIMES["update (5 epochs of minibatch SGD)"]),
        ("other (SB3 loop, logging)", total - rollout - TIMES["update (5 epochs of minibatch SGD)"]),
    ]
    for name, seconds in rows:
        print(f"| {name} | {seconds:.1f} | {100 * seconds / total:.0f} % |")
    print(f"| one evaluation, 100 episodes (every 250 k steps in a run) | {eval_s:.1f} | — |")


if __name__ == "__main__":
    main()
