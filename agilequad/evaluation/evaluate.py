"""Evaluate a pilot on N episodes with independent seeds, all drones flown as one batch."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from agilequad.envs import make_batch
from agilequad.evaluation.stats import wilson_interval

EVAL_SEED = 1_000_000
"""First evaluation seed; training seeds stay far below it, so the two never overlap."""


@dataclass
class EvalResult:
    task: str
    episodes: int
    seed: int
    successes: int
    success_rate: float
    success_ci95: tuple[float, float]
    mean_return: float
    std_return: float
    mean_length: float
    metrics: dict[str, float]
    """Mean of each task metric over the episodes where it is defined (e.g. course time: finishers)."""
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    per_episode: list[dict[str, float]] = field(default_factory=list)
    labels: dict[str, str] = field(default_factory=dict)
    """Metric -> label with unit, from the task's presentation (the table's rows)."""

    def to_dict(self, per_episode: bool = False) -> dict[str, Any]:
        out = asdict(self)
        out.pop("labels")
        if not per_episode:
            out.pop("per_episode")
        return _clean(out)

    def table(self) -> str:
        lo, hi = self.success_ci95
        rows = [
            ("task", self.task),
            ("episodes", f"{self.episodes} (seeds {self.seed}..{self.seed + self.episodes - 1})"),
            ("success rate", f"{100 * self.success_rate:.1f} %  [95 % CI {100 * lo:.1f}-{100 * hi:.1f} %]"),
            ("mean return", f"{self.mean_return:.1f} ± {self.std_return:.1f}"),
            ("mean episode length", f"{self.mean_length:.1f} steps"),
        ]
        if "crashed" in self.metrics:
            rows.append(("crash rate", f"{100 * self.metrics['crashed']:.1f} %"))
        for key, label in self.labels.items():
            value = self.metrics.get(key, float("nan"))
            rows.append((label, "n/a" if math.isnan(value) else f"{value:.3f}"))
        width = max(len(k) for k, _ in rows)
        return "\n".join(f"{k:<{width}}  {v}" for k, v in rows)


def _clean(value):
    """JSON-ready: NaN as None, floats to 12 significant digits (a time of 123 steps of 0.05 s is
    6.15, not the 6.1499999999999986 its sum comes to)."""
    if isinstance(value, float) and math.isnan(value):
        return None
    if isinstance(value, float) and math.isfinite(value):
        return float(f"{value:.12g}")
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    return value


def summarise(task, seed, returns, lengths, success, rows, env_kwargs, labels) -> EvalResult:
    n = len(returns)
    k = int(np.sum(success))
    metrics = {}
    for name in rows[0]:
        values = np.array([r[name] for r in rows], dtype=float)
        finite = values[np.isfinite(values)]
        metrics[name] = float(finite.mean()) if finite.size else float("nan")
    per_episode = [
        {
            "seed": seed + i,
            "return": float(returns[i]),
            "length": int(lengths[i]),
            "success": bool(success[i]),
            **rows[i],
        }
        for i in range(n)
    ]
    return EvalResult(
        task=task,
        episodes=n,
        seed=seed,
        successes=k,
        success_rate=k / n,
        success_ci95=wilson_interval(k, n),
        mean_return=float(np.mean(returns)),
        std_return=float(np.std(returns)),
        mean_length=float(np.mean(lengths)),
        metrics=metrics,
        env_kwargs=env_kwargs,
        per_episode=per_episode,
        labels=dict(labels),
    )


def evaluate(
    task: str,
    pilot: Callable[[np.ndarray], np.ndarray],
    episodes: int = 100,
    seed: int = EVAL_SEED,
    env_kwargs: dict[str, Any] | None = None,
    record: bool = False,
) -> EvalResult | tuple[EvalResult, dict[str, np.ndarray]]:
    """Fly ``episodes`` drones at once, drone i reset with seed ``seed + i``, one episode each.

    ``pilot`` maps observations (N, obs_dim) to thrusts (N, 4) in newtons (or the env's actions
    in its action mode), or has ``bind(sim)`` that makes such a map for the batch just reset (a
    controller, agilequad.control.ControllerPilot). With ``record``,
    also returns the trajectories: states (T+1, N, 13), thrusts (T, N, 4), task states
    (T+1, N, K), time (T+1,), each episode's length, its episode data (course, target, ...) and
    vehicle; entries past a drone's length are after its episode ended and mean nothing.
    """
    if episodes < 1:
        raise ValueError(f"episodes must be positive, got {episodes}")
    env_kwargs = dict(env_kwargs or {})
    sim = make_batch(task, episodes, **env_kwargs)
    sim.seed([seed + i for i in range(episodes)])
    sim.reset()
    if hasattr(pilot, "bind"):  # a controller (agilequad.control), made for this batch's episodes
        pilot = pilot.bind(sim)
    active = np.ones(episodes, dtype=bool)
    returns = np.zeros(episodes)
    lengths = np.zeros(episodes, dtype=np.int64)
    success = np.zeros(episodes, dtype=bool)
    rows: list[dict[str, float] | None] = [None] * episodes
    states, thrusts, task_states = [sim.states.copy()], [], [sim.task_state.copy()]
    while active.any():
        sim.step(pilot(sim.obs.astype(np.float32)).astype(np.float32))  # float32, as a Gymnasium action
        returns[active] += sim.reward[active]
        lengths[active] += 1
        done = (sim.terminated | sim.truncated) & active
        for i in np.flatnonzero(done):
            success[i] = sim.success[i]
            rows[i] = sim.episode_metrics(i)
        active &= ~done
        if record:
            states.append(sim.states.copy())
            thrusts.append(sim.thrusts.copy())
            task_states.append(sim.task_state.copy())
    result = summarise(task, seed, returns, lengths, success, rows, env_kwargs, sim.task.presentation.summary)
    if not record:
        return result
    traj = {
        "states": np.array(states),
        "thrusts": np.array(thrusts),
        "task_states": np.array(task_states),
        "task_columns": sim.task.state_columns,
        "time": np.arange(len(states)) * sim.dt,
        "lengths": lengths,
        "episode_data": {name: values.copy() for name, values in sim.episode.items()},
        "vehicles": list(sim.vehicles),
    }
    return result, traj


def evaluate_single(
    task: str,
    pilot: Callable[[np.ndarray], np.ndarray],
    episodes: int = 100,
    seed: int = EVAL_SEED,
    env_kwargs: dict[str, Any] | None = None,
) -> EvalResult:
    """The same evaluation, one Gymnasium env at a time (slow; for checking the batched one)."""
    import gymnasium as gym

    from agilequad.tasks.registry import env_id

    env_kwargs = dict(env_kwargs or {})
    env = gym.make(env_id(task), **env_kwargs)
    returns, lengths, success, rows = [], [], [], []
    for i in range(episodes):
        obs, _ = env.reset(seed=seed + i)
        fly = pilot.bind(env.unwrapped.sim) if hasattr(pilot, "bind") else pilot
        total, n = 0.0, 0
        while True:
            obs, r, term, trunc, info = env.step(fly(obs[None])[0].astype(np.float32))
            total += r
            n += 1
            if term or trunc:
                break
        returns.append(total)
        lengths.append(n)
        success.append(info["is_success"])
        rows.append(info["episode_metrics"])
    labels = env.unwrapped.task.presentation.summary
    return summarise(task, seed, np.array(returns), np.array(lengths), np.array(success), rows, env_kwargs, labels)
