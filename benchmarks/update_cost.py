"""What PPO's update costs, and what would make it cheaper, on one stored rollout.

    python benchmarks/update_cost.py [--task hover] [--reps 8] [--threads 2]

Builds the first stage of a task's default profile (where a time-to-skill trial spends its
time), collects rollouts, stores one, then times ``PPO.train`` on that same rollout, the variants
taking turns so that the VM's drift falls on all of them alike:

- ``sb3``: SB3's update with SB3's default Adam (before ``agilequad train`` stepped it fused);
- ``fused-adam``: SB3's update with ``torch.optim.Adam(fused=True)`` (``agilequad train`` before
  ``FastPPO``);
- ``fast``: :class:`agilequad.training.learner.FastPPO`'s update (PPO's gradients in closed form,
  no autograd graph) with the fused Adam, as ``agilequad train`` runs it; its parameters are
  checked against SB3's after a whole update first;
- ``bf16``: SB3's update under bfloat16 autocast (the CPU's AMX units);
- ``relu``: ReLU hidden layers instead of tanh (a network of its own, its own rollout);
- ``overlapped``: a rollout and the update at once, in two threads (the rollout flown by a copy
  of the policy), against the two one after the other.

Prints medians in milliseconds; says nothing else ran only if nothing else did (check ``top``).
"""

from __future__ import annotations

import argparse
import copy
import statistics
import threading
import time

import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.buffers import RolloutBuffer

from agilequad.training.config import load_profile, ppo_kwargs
from agilequad.training.learner import BUFFER_FIELDS, FastPPO
from agilequad.training.train import keep_freed_memory, make_train_env, stage_at, use_fused_adam


class StoredRollout:
    """A model with one rollout collected; ``restore()`` puts weights, optimizer and data back."""

    def __init__(self, task: str, policy_kwargs: dict | None = None) -> None:
        hp = load_profile(task)
        stage = stage_at(hp, 0)
        kwargs = ppo_kwargs({**hp, **stage})
        kwargs["policy_kwargs"] = {**kwargs.get("policy_kwargs", {}), **(policy_kwargs or {})}
        self.model = FastPPO(
            env=make_train_env(task, hp, stage=stage, seed=0), seed=0, device="cpu", verbose=0, **kwargs
        )
        self.model.learn(total_timesteps=2 * self.model.n_steps * self.model.n_envs)  # past the first updates
        self.callback = self.model._init_callback(None)
        self.collect(self.model.rollout_buffer)
        self.weights = copy.deepcopy(self.model.policy.state_dict())
        self.optimizer = copy.deepcopy(self.model.policy.optimizer.state_dict())
        buf = self.model.rollout_buffer
        self.data = {k: getattr(buf, k).copy() for k in BUFFER_FIELDS}
        self.ready = buf.generator_ready

    def collect(self, buffer) -> None:
        self.model.collect_rollouts(self.model.env, self.callback, buffer, self.model.n_steps)

    def restore(self, fused: bool = False) -> None:
        """Back to the stored state, Adam plain (as saved) or stepped fused as ``agilequad train`` does."""
        policy, buf = self.model.policy, self.model.rollout_buffer
        policy.load_state_dict(self.weights)
        policy.optimizer.load_state_dict(copy.deepcopy(self.optimizer))  # loading aliases the saved tensors
        if fused:
            use_fused_adam(self.model)
        for k, v in self.data.items():
            setattr(buf, k, v.copy())
        buf.generator_ready = self.ready
        np.random.seed(0)


def timed(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--task", default="hover")
    parser.add_argument("--reps", type=int, default=8)
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args()
    keep_freed_memory()  # as agilequad train does
    torch.set_num_threads(args.threads)
    run = StoredRollout(args.task)
    model = run.model

    run.restore()
    PPO.train(model)
    reference = {k: v.clone() for k, v in model.policy.state_dict().items()}
    run.restore()
    FastPPO.train(model)
    gap = max((reference[k] - v).abs().max().item() for k, v in model.policy.state_dict().items())
    print(f"FastPPO vs SB3 after one update: parameters differ by at most {gap:.1e}")

    relu = StoredRollout(args.task, {"activation_fn": torch.nn.ReLU})

    def bf16() -> None:
        with torch.autocast("cpu", dtype=torch.bfloat16):
            PPO.train(model)

    variants = {
        "sb3": (run.restore, lambda: PPO.train(model)),
        "fused-adam": (lambda: run.restore(fused=True), lambda: PPO.train(model)),
        "fast": (lambda: run.restore(fused=True), lambda: FastPPO.train(model)),
        "bf16": (run.restore, bf16),
        "relu": (relu.restore, lambda: PPO.train(relu.model)),
    }
    times: dict[str, list[float]] = {name: [] for name in variants}
    order = list(variants)
    for rep in range(args.reps):
        for name in order[rep % len(order) :] + order[: rep % len(order)]:  # each variant leads in turn
            prepare, update = variants[name]
            prepare()
            times[name].append(timed(update))
    run.restore()

    # A rollout while the update runs: the rollout needs a policy of its own.
    learner = model.policy
    learner.action_dist.distribution = None  # the last minibatch's, in a graph: not copyable
    behaviour = copy.deepcopy(learner)
    spare = RolloutBuffer(
        model.n_steps, model.observation_space, model.action_space, device="cpu",
        gamma=model.gamma, gae_lambda=model.gae_lambda, n_envs=model.n_envs,
    )  # fmt: skip

    def rollout() -> None:
        model.policy = behaviour
        run.collect(spare)
        model.policy = learner

    def update() -> None:
        trainer = copy.copy(model)  # its own policy attribute, whatever the rollout sets on the model
        trainer.policy = learner
        PPO.train(trainer)

    def both() -> None:
        worker = threading.Thread(target=update)
        worker.start()
        rollout()
        worker.join()

    serial, overlapped = [], []
    for _ in range(args.reps):
        run.restore()
        serial.append(timed(rollout) + timed(update))
        run.restore()
        overlapped.append(timed(both))

    print(f"{args.task}, first stage, one rollout of {model.n_steps * model.n_envs:,} env-steps, "
          f"torch threads {args.threads}, medians of {args.reps}:")  # fmt: skip
    print("| update | ms |")
    print("| --- | --- |")
    for name, values in times.items():
        print(f"| {name} | {1e3 * statistics.median(values):.0f} |")
    print(f"| rollout then update | {1e3 * statistics.median(serial):.0f} |")
    print(f"| rollout and update overlapped | {1e3 * statistics.median(overlapped):.0f} |")


if __name__ == "__main__":
    main()
