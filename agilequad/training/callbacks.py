"""Training callbacks: progress bar, periodic evaluation, atomic checkpoints, clean interruption."""

from __future__ import annotations

import signal
import threading
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback
from tqdm import tqdm


class ProgressBar(BaseCallback):
    """tqdm bar over env-steps with steps/s and ETA."""

    def __init__(self, total: int, disable: bool = False) -> None:
        super().__init__()
        self.total, self.disable = total, disable
        self.bar: tqdm | None = None

    def _on_training_start(self) -> None:
        self.bar = tqdm(
            total=self.total, initial=self.model.num_timesteps, unit="step", unit_scale=True, disable=self.disable,
            dynamic_ncols=True, mininterval=1.0, smoothing=0.05,
        )  # fmt: skip

    def _on_step(self) -> bool:
        assert self.bar is not None
        self.bar.update(self.training_env.num_envs)
        return True

    def _on_training_end(self) -> None:
        if self.bar is not None:
            self.bar.close()


class RewardTermLogger(BaseCallback):
    """Log the mean episode sum of each reward term as ``rollout/reward_terms/NAME``.

    The SB3 env puts ``episode_reward_terms`` into the info of every finished episode; a reward
    exploit then shows as one curve running away from the rest.
    """

    def __init__(self) -> None:
        super().__init__()
        self._sums: dict[str, float] = {}
        self._episodes = 0

    def _on_step(self) -> bool:
        infos, dones = self.locals.get("infos", ()), self.locals.get("dones")
        for i in range(len(infos)) if dones is None else np.flatnonzero(dones):  # only ended episodes have terms
            terms = infos[i].get("episode_reward_terms")
            if terms:
                self._episodes += 1
                for name, value in terms.items():
                    self._sums[name] = self._sums.get(name, 0.0) + value
        return True

    def _on_rollout_end(self) -> None:
        if self._episodes:
            for name, total in self._sums.items():
                self.logger.record(f"rollout/reward_terms/{name}", total / self._episodes)
        self._sums, self._episodes = {}, 0


class PeriodicEval(BaseCallback):
    """Every ``every`` env-steps, run ``evaluate_fn()`` and log its success rate and metrics."""

    def __init__(
        self,
        every: int,
        evaluate_fn: Callable,
        history: list,
        stop_at_success: float | None = None,
        on_eval: Callable[[dict], None] | None = None,
    ) -> None:
        super().__init__()
        self.every, self.evaluate_fn, self.history, self.on_eval = every, evaluate_fn, history, on_eval
        self.stop_at_success = stop_at_success
        self.reached = False
        self._next = None
        self._t0 = time.perf_counter()

    def _on_training_start(self) -> None:
        self._next = (self.model.num_timesteps // self.every + 1) * self.every

    def _on_step(self) -> bool:
        if self.num_timesteps >= self._next:
            self._next += self.every
            t0 = time.perf_counter()
            result = self.evaluate_fn()
            self.logger.record("eval/success_rate", result.success_rate)
            self.logger.record("eval/mean_return", result.mean_return)
            self.logger.record("eval/mean_length", result.mean_length)
            for name, value in result.metrics.items():
                self.logger.record(f"eval/{name}", value)
            self.logger.record("time/eval_seconds", time.perf_counter() - t0)
            self.logger.dump(self.num_timesteps)
            self.history.append(
                {
                    "timesteps": self.num_timesteps,
                    "wall_seconds": round(time.perf_counter() - self._t0, 2),
                    "success_rate": result.success_rate,
                    "mean_return": result.mean_return,
                }
            )
            if self.on_eval is not None:  # e.g. a sweep reporting to Ray Tune
                self.on_eval(dict(self.history[-1]))
            if self.stop_at_success is not None and result.success_rate >= self.stop_at_success:
                self.reached = True
                return False
        return True


class Checkpoints(BaseCallback):
    """Every ``every`` env-steps call ``save_fn(tag)``; the save itself is atomic."""

    def __init__(self, every: int, save_fn: Callable[[str], Path]) -> None:
        super().__init__()
        self.every, self.save_fn = every, save_fn
        self._next = None

    def _on_training_start(self) -> None:
        self._next = (self.model.num_timesteps // self.every + 1) * self.every

    def _on_step(self) -> bool:
        if self.num_timesteps >= self._next:
            self._next += self.every
            self.save_fn(f"{self.num_timesteps}")
        return True


class StopOnSignal(BaseCallback):
    """Turn SIGINT/SIGTERM into a clean stop at the end of the current env step."""

    def __init__(self) -> None:
        super().__init__()
        self.received: int | None = None
        self._previous = {}

    def _handler(self, signum, frame) -> None:
        if self.received is not None:  # second signal: stop waiting
            raise KeyboardInterrupt
        self.received = signum

    def install(self) -> None:
        if threading.current_thread() is not threading.main_thread():
            return  # signals reach only the main thread (e.g. a Ray Tune trial runs in a thread of its own)
        for sig in (signal.SIGINT, signal.SIGTERM):
            self._previous[sig] = signal.signal(sig, self._handler)

    def uninstall(self) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)
        self._previous.clear()

    def _on_step(self) -> bool:
        return self.received is None
