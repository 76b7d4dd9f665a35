"""Gymnasium single-drone envs: the report's ``QuadRotor`` and its task classes.

A single env is the batched simulation with N = 1, so it shares every line of dynamics and
task logic with the vector envs.
"""

from __future__ import annotations

from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

from agilequad.dynamics.params import VehicleParams
from agilequad.envs.actions import action_space, check_flag, to_sim_actions
from agilequad.envs.core import OBS_BOUND
from agilequad.envs.factory import make_batch
from agilequad.envs.options import (
    CTBR_MAX_RATES_RADPS,
    DEFAULT_ACTION_MODE,
    DEFAULT_INTEGRATOR,
    DEFAULT_SUBSTEPS,
    DT_S,
    MAX_BODY_RATE_RADPS,
    RATE_LOOP_HZ,
    SimOptions,
)
from agilequad.envs.realism import Realism
from agilequad.errors import OptionError


class QuadRotor(gym.Env):
    """One quadrotor flying ``task``; actions are the thrusts ``[F_FR, F_RL, F_FL, F_RR]`` in newtons
    (or, with ``action_mode="ctbr"``, ``[collective thrust N, p, q, r rad/s]``).

    Args:
        task: a registered task name (``flip``, ``dive``, ``slalom``, ``hover``).
        render_mode: ``"rgb_array"`` (headless pybullet frames), ``"human"`` (pybullet GUI) or None.
        reward_variant: the task's reward table (``"default"``; ``"report"`` for the report's tasks).
        reward_weights: single weights overriding the variant, e.g. ``{"crash": -2000}``.
        params: :class:`~agilequad.dynamics.VehicleParams` (or a dict of its fields).
        dt: control step, s (or give ``control_rate_hz``).
        integrator: ``"rk4"`` or ``"euler"``.
        substeps: physics steps per control step.
        max_episode_steps: time limit in control steps (truncation); default: the task's.
        max_body_rate_radps: gyro limit; a faster spin ends the episode as the task's failure.
        realism: vehicle spread, motor lag, latency, sensor noise and wind drawn at every reset: a
            preset (``"none"``, ``"realistic"``, ``"hard"``), a dict or a
            :class:`~agilequad.envs.realism.Realism` (docs/robustness.md).
        action_history: append the last K commanded actions (newest first) to the observation.
        observation_history: then append the task's observations of the last K steps before this
            one (newest first), as the sensors saw them.
        observation_filters: then, per time constant τ (s), moving averages of the task's
            observation and of the command over about τ (docs/conventions.md).
        normalize_actions: take actions in [-1, 1]^4, mapped affinely to the action mode's bounds
            (a = -1 is the lower bound, a = +1 the upper; docs/conventions.md), as SB3's
            ``MlpPolicy`` expects; False (default): the env's own units.
        action_mode: ``"thrust"`` (four motor thrusts, the default) or ``"ctbr"`` (collective thrust
            and body rates, flown by an on-board rate loop; docs/conventions.md).
        control_rate_hz: control steps per second (20 by default; 50 and 100 are supported): episode
            lengths, hold times and thresholds stay in seconds.
        rate_loop_hz: rate of the ctbr mode's on-board rate loop (the physics substep).
        ctbr_max_rates_radps: the ctbr mode's body-rate setpoint bounds (p, q, r), rad/s.
        aggressiveness: the speed-safety dial (docs/agility.md): a number in [0, 1], ``"random"``
            or a range; the last observation entry. None: no dial.
        fast_weights: single weights of the dial's fast end.
        dial_narrows_realism: a training aid: the dial also scales the drawn realism's deviations
            from the ideal vehicle by 1 - aggressiveness.
        vehicle: the airframe, ``"report"`` (None), ``"crazyflie"`` or ``"racer5"``
            (docs/vehicles.md); ``params`` as a dict changes single fields of it.
        airframe_observation: append the airframe's features of this episode (privileged, for a
            teacher; docs/conventions.md).
        **options: the task's declared options (docs/conventions.md lists them per task).

    The keywords from ``reward_variant`` to ``airframe_observation`` are the fields of
    :class:`~agilequad.envs.options.SimOptions`, in its order (tests/test_envs.py checks it).
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array", "human"], "render_fps": 20}
    task_name: ClassVar[str | None] = None

    def __init__(
        self,
        task: str | None = None,
        render_mode: str | None = None,
        *,
        reward_variant: str = "default",
        reward_weights: dict[str, float] | None = None,
        params: VehicleParams | dict | None = None,
        dt: float = DT_S,
        integrator: str = DEFAULT_INTEGRATOR,
        substeps: int = DEFAULT_SUBSTEPS,
        max_episode_steps: int | None = None,
        max_body_rate_radps: float = MAX_BODY_RATE_RADPS,
        realism: Realism | str | dict | None = None,
        action_history: int = 0,
        action_mode: str = DEFAULT_ACTION_MODE,
        control_rate_hz: float | None = None,
        rate_loop_hz: float = RATE_LOOP_HZ,
        ctbr_max_rates_radps: tuple[float, float, float] = CTBR_MAX_RATES_RADPS,
        observation_history: int = 0,
        observation_filters: tuple[float, ...] = (),
        aggressiveness: float | str | tuple[float, float] | None = None,
        fast_weights: dict[str, float] | None = None,
        dial_narrows_realism: bool = False,
        vehicle: str | None = None,
        airframe_observation: bool = False,
        normalize_actions: bool = False,
        **options: Any,
    ) -> None:
        given = locals()
        sim = SimOptions(**{name: given[name] for name in SimOptions.names()})
        task = task or self.task_name
        if task is None:
            raise OptionError("QuadRotor needs a task name, e.g. QuadRotor('hover') or gym.make('agilequad/Hover-v0')")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise OptionError(
                f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}"
            )
        self.sim = make_batch(task, 1, sim, **options)
        self.task = self.sim.task
        self.render_mode = render_mode
        self.observation_space = gym.spaces.Box(-OBS_BOUND, OBS_BOUND, (self.sim.obs_dim,), np.float32)
        self.normalize_actions = check_flag(normalize_actions, "normalize_actions")
        self.action_space = action_space(self.sim, self.normalize_actions)
        self.metadata = {**self.metadata, "render_fps": round(1.0 / self.sim.dt)}
        self._renderer = None
        self._ended: tuple | None = None  # the last step's result once an episode has ended

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.sim.rngs[0] = self.np_random
        self.sim.reset()
        self._ended = None
        if self._renderer is not None:
            self._renderer.start_episode(self.sim.episode_data(0))
        return self.sim.obs[0].astype(np.float32), {}

    def step(self, action):
        if self._ended is not None:
            # Gymnasium's convention (as CartPole): stepping an ended episode is the caller's bug;
            # warn and return the final observation again, with no reward, instead of flying on.
            gym.logger.warn("step() called after the episode ended (terminated or truncated); call reset() first")
            obs, _, terminated, truncated, info = self._ended
            return obs.copy(), 0.0, terminated, truncated, dict(info)
        sim = self.sim
        a = np.asarray(action)
        if a.shape != (4,):
            what = "collective thrust N, body rates rad/s" if sim.ctbr else "thrusts in newtons"
            raise ValueError(f"action must have shape (4,) ({what}), got {a.shape}")
        sim.step(to_sim_actions(sim, a.reshape(1, 4), self.normalize_actions))
        terminated = bool(sim.terminated[0])
        truncated = bool(sim.truncated[0])
        info = {"reward_terms": self.task.named_terms(sim.terms[0]), "is_success": bool(sim.success[0])}
        if terminated or truncated:
            info["episode_metrics"] = sim.episode_metrics(0)
            if sim.divergence[0]:
                info["diverged"] = sim.divergence_reason(0)
        result = (sim.obs[0].astype(np.float32), float(sim.reward[0]), terminated, truncated, info)
        if terminated or truncated:
            self._ended = result
        return result

    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array' or 'human'")
            return None
        if self._renderer is None:
            from agilequad.scene import SceneRenderer  # pybullet loads only when rendering

            self._renderer = SceneRenderer(self.task, self.sim.params, gui=self.render_mode == "human")
            self._renderer.start_episode(self.sim.episode_data(0))
        frame = self._renderer.draw(self.sim.states[0])
        return frame if self.render_mode == "rgb_array" else None

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


class QuadRotorFlip(QuadRotor):
    """Roll flip (report §4.1); ``recover=True`` also requires levelling out and holding 2 m."""

    task_name = "flip"


class QuadRotorDive(QuadRotor):
    """Dive from about 20 m to the zone at (0, 0, 1) m (report §4.2)."""

    task_name = "dive"


class QuadRotorSlalom(QuadRotor):
    """Slalom through five gates along world +y (report §4.3)."""

    task_name = "slalom"
