"""The batched simulation every env view shares: N drones, one task, masked autoreset."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from gymnasium.utils import seeding

from agilequad.dynamics.actuation import A_GAIN0, A_LATENCY, A_TAU_DOWN, A_TAU_UP, integrate_actuated, sense
from agilequad.dynamics.params import P_ARM, P_GRAVITY, P_IXX, P_IZZ, P_MASS, P_TORQUE_RATIO, VehicleParams
from agilequad.dynamics.rate_control import C_GAIN_P, C_GAIN_R, N_CONTROL, pack_controller
from agilequad.dynamics.rigid_body import DIVERGENCE_REASONS, INTEGRATORS, STATE_DIM, integrate_inplace
from agilequad.dynamics.vehicles import ANY_VEHICLE, GENERALIST, N_AIRFRAME_FEATURES, airframe_features, curve_command
from agilequad.envs.options import SimOptions, dial_range
from agilequad.envs.realism import RealismState
from agilequad.errors import OptionError
from agilequad.tasks.base import StepInputs, StepOutputs, Task

OBS_BOUND = 1e6
"""Finite observation-space bound: far beyond anything a drone reaches before termination."""


class QuadBatch:
    """N drones flying ``task``. All arrays have the drone index as their leading axis.

    ``step`` does dynamics, task evaluation and truncation; ``reset(idx)`` re-samples only the
    drones in ``idx``. Each drone has its own random generator, so a batch of N behaves exactly
    like N single envs seeded alike.

    ``options`` (:class:`~agilequad.envs.options.SimOptions`, validated already) says how it is
    simulated. Its ``params`` is one :class:`VehicleParams` for every drone or a sequence of N, one
    per drone; the first is the *nominal* vehicle (``self.params``), the one policy actions are
    scaled to. Its ``realism`` draws each drone's vehicle, motors, latency, sensor noise and wind at
    every reset; off by default.
    """

    def __init__(self, task: Task, num_drones: int = 1, options: SimOptions | None = None) -> None:
        if isinstance(num_drones, bool) or int(num_drones) != num_drones or num_drones < 1:
            raise OptionError(f"num_drones must be a positive integer, got {num_drones!r}")
        self.options = o = options if options is not None else SimOptions()
        params, action_history, observation_history = o.vehicle_params, o.action_history, o.observation_history
        max_episode_steps = o.max_episode_steps
        self.ctbr_max_rates = o.ctbr_max_rates_radps
        self.max_body_rate = float(o.max_body_rate_radps)
        self.task = task
        self.n = n = int(num_drones)
        self.dt = float(o.dt)
        self.integrator = o.integrator
        self.substeps = int(o.substeps)
        self.max_episode_steps = int(max_episode_steps or round(task.episode_s / self.dt))
        self._method = INTEGRATORS[o.integrator]

        self.states = np.zeros((n, STATE_DIM))  # (N, 13) rigid-body state, see dynamics
        self.prev_states = np.zeros((n, STATE_DIM))  # (N, 13) state before the last step
        self.thrusts = np.zeros((n, 4))  # (N, 4) N, last applied
        self.task_state = np.zeros((n, task.n_state_columns))  # (N, K) task bookkeeping
        self.episode = task.empty_episode(n)  # name -> (N, ...) episode data drawn at reset
        self.steps = np.zeros(n, dtype=np.int64)  # (N,) steps since reset
        self.action_history = action_history
        self.observation_history = observation_history
        self._set_up_dial(o.aggressiveness)
        self._set_up_observation(o)
        self.reward = np.zeros(n)  # (N,)
        self.terms = np.zeros((n, len(task.term_names)))  # (N, T) weighted reward terms
        self.terminated = np.zeros(n, dtype=bool)
        self.truncated = np.zeros(n, dtype=bool)
        self.success = np.zeros(n, dtype=bool)
        self.status = np.zeros(n, dtype=np.int8)  # (N,) integration status of the last step
        self.divergence = np.zeros(n, dtype=np.int8)  # (N,) why the episode diverged (0: it did not)
        self.rngs = [seeding.np_random()[0] for _ in range(n)]
        self._all = np.arange(n)
        self.action_mode = o.action_mode
        self.ctbr = o.ctbr
        self.commanded = o.action_mode == "command"  # normalised motor commands through each drone's thrust curve
        self.any_vehicle = o.vehicle == ANY_VEHICLE  # each drone draws its airframe at every reset
        self._curves = np.tile(o.airframe.thrust_curve, (n, 1))  # (N, 3) each drone's thrust curve c0, c1, c2
        self._sent = np.zeros((n, 4))  # (N, 4) the last motor commands in [0, 1] (command mode)
        self.rate_loop_hz = float(o.rate_loop_hz)
        self._control = np.zeros((n, N_CONTROL))  # (N, C) the on-board rate loop's tuning, per drone
        self._applied = np.zeros((n, 4))  # (N, 4) N, mean motor commands of the rate loop last step
        self.set_vehicles(params)
        self.thrusts[:] = self.hover_thrusts[:, None]
        self.airframe = o.airframe
        self.realism = o.flown_realism
        self._actuated = self.realism.actuated or self.ctbr or self.any_vehicle  # checked every step
        self._noisy = self.realism.noisy
        self._draws = self.realism.enabled or self.any_vehicle  # reset draws each drone's vehicle
        self._real: RealismState | None = None
        if self._draws or self.ctbr:
            if self.realism.enabled and len({tuple(v.packed()) for v in self.vehicles}) > 1:
                raise OptionError("realism draws each drone's vehicle itself; pass one nominal VehicleParams with it")
            loop = int(np.ceil(self.rate_loop_hz * self.dt - 1e-9)) if self.ctbr else 1
            self._real = RealismState(
                self.realism,
                n,
                self.dt,
                self.params.packed(),
                min_substeps=max(loop, self.substeps),
                motor_lag=self.airframe.motor_lag(),
            )
            if not self._draws:
                self._real.motors[:] = self.hover_thrusts[:, None]
            self.substeps = self._real.substeps  # the lag table is worked out for it
        self._inputs = StepInputs(self.prev_states, self.states, self.thrusts, self.task_state, self.episode, self.dt)
        self._outputs = StepOutputs(self.obs, self.reward, self.terms, self.terminated, self.success)
        self._stages = self._pipeline()

    def _set_up_observation(self, o: SimOptions) -> None:
        """The observation's layout (docs/conventions.md) and its arrays."""
        n, task = self.n, self.task
        self.airframe_observation = bool(o.airframe_observation)
        self._past_start = task.obs_dim + 4 * o.action_history  # where the earlier observations start
        self._past_end = self._past_start + task.obs_dim * o.observation_history
        self.observation_filters = o.observation_filters
        self._features_start = self._past_end + (task.obs_dim + 4) * len(o.observation_filters)
        n_airframe = N_AIRFRAME_FEATURES if self.airframe_observation else 0
        self.obs_dim = self._features_start + n_airframe + (self.dial_range is not None)
        """The task's observation, the last ``action_history`` commanded thrusts (N, newest first), then
        the task's observations of the ``observation_history`` steps before this one (newest first),
        then per ``observation_filters`` time constant the moving averages of the task's observation
        and of the command, then, with ``airframe_observation``, the airframe's features, then,
        with the dial, the drone's aggressiveness."""
        self.obs = np.zeros((n, self.obs_dim))  # (N, obs_dim)
        self._commands = np.zeros((n, o.action_history, 4))  # (N, K, 4) N, newest first
        self._past = np.zeros((n, o.observation_history, task.obs_dim))  # (N, H, D) earlier observations, newest first
        self._filtered = np.zeros((n, len(o.observation_filters), task.obs_dim + 4))  # (N, F, D + 4) moving averages
        self._filter_share = 1.0 - np.exp(-o.dt / np.array(o.observation_filters))[:, None]  # (F, 1) moved a step

    def _set_up_dial(self, aggressiveness) -> None:
        """The speed-safety dial (docs/conventions.md): its range, each drone's setting and weights."""
        self.dial_range = dial_range(aggressiveness)
        """(low, high) of the speed-safety dial drawn per drone at every reset, or None: no dial."""
        self.aggressiveness = aggressiveness
        if self.dial_range is not None:
            self.task.enable_dial()
        self.dial = np.zeros(self.n)  # (N,) aggressiveness of each drone's episode (0 without the dial)
        self._dial_weights = np.tile(self.task.weights, (self.n, 1))  # (N, T) reward weights at each drone's dial

    # ------------------------------------------------------------------------------ vehicles

    def set_vehicles(self, params: VehicleParams | Sequence[VehicleParams] | None, idx=None) -> None:
        """Fly ``params`` (one for all, or one per drone in ``idx``) from now on.

        Without ``idx`` this sets every drone and the nominal vehicle (the first one).
        """
        if params is None or isinstance(params, (VehicleParams, dict)):
            vehicles = [VehicleParams.coerce(params)]
        else:
            vehicles = [VehicleParams.coerce(p) for p in params]
        if idx is None:
            if len(vehicles) not in (1, self.n):
                raise OptionError(f"need one VehicleParams or {self.n} (one per drone), got {len(vehicles)}")
            self.params = vehicles[0]
            every = vehicles * self.n if len(vehicles) == 1 else vehicles
            self._packed_params = np.ascontiguousarray([v.packed() for v in every])
            self.max_thrusts = np.array([v.max_thrust_n for v in every])  # (N,) N
            self.hover_thrusts = np.array([v.hover_thrust_n for v in every])  # (N,) N
            self._control[:] = [pack_controller(v) for v in every]
            return
        idx = np.atleast_1d(np.asarray(idx, dtype=np.int64))
        if len(vehicles) == 1:
            vehicles = vehicles * len(idx)
        if len(vehicles) != len(idx):
            raise OptionError(f"need one VehicleParams or {len(idx)} (one per index), got {len(vehicles)}")
        for i, v in zip(idx, vehicles):
            self._packed_params[i] = v.packed()
            self.max_thrusts[i] = v.max_thrust_n
            self.hover_thrusts[i] = v.hover_thrust_n
            self._control[i] = pack_controller(v)

    def vehicle(self, i: int) -> VehicleParams:
        """The vehicle drone ``i`` flies now (with realism: this episode's draw)."""
        p = self._packed_params[i]
        hover = p[P_MASS] * p[P_GRAVITY] / 4.0
        c = self._control[i]
        return VehicleParams(
            p[0], p[1], p[2], p[3], p[4], p[5], p[6], max_thrust_factor=self.max_thrusts[i] / hover,
            rate_gain_rp_per_s=c[C_GAIN_P], rate_gain_yaw_per_s=c[C_GAIN_R],
        )  # fmt: skip

    @property
    def vehicles(self) -> list[VehicleParams]:
        return [self.vehicle(i) for i in range(self.n)]

    @property
    def max_thrust(self) -> float:
        """Upper thrust limit of the nominal vehicle, N."""
        return self.params.max_thrust_n

    @property
    def action_low(self) -> np.ndarray:
        """Lower action bounds (4,) of the nominal vehicle: 0 N per motor, or (0 N, -rates) in ctbr."""
        if self.ctbr:
            return np.array([0.0, *(-r for r in self.ctbr_max_rates)])
        return np.zeros(4)  # thrusts or motor commands

    @property
    def action_high(self) -> np.ndarray:
        """Upper action bounds (4,): max thrust per motor, (4 x max thrust, rates) in ctbr, 1 in command."""
        if self.ctbr:
            return np.array([4.0 * self.max_thrust, *self.ctbr_max_rates])
        return np.full(4, 1.0 if self.commanded else self.max_thrust)

    # --------------------------------------------------------------------------- simulation

    def seed(self, seeds) -> None:
        """Re-seed each drone's generator; ``seeds`` is one int (or None) per drone."""
        for i, s in enumerate(seeds):
            if s is not None:
                self.rngs[i] = seeding.np_random(int(s))[0]

    def reset(self, idx: np.ndarray | None = None) -> np.ndarray:
        """Re-sample drones ``idx`` (all if None) and return the observation array (N, obs_dim)."""
        idx = self._all if idx is None else np.asarray(idx, dtype=np.int64)
        if idx.size == 0:
            return self.obs
        start = self.task.sample([self.rngs[i] for i in idx])
        self.states[idx] = start.states
        self.task_state[idx] = start.task_state
        for name, values in start.episode.items():
            self.episode[name][idx] = values
        self.prev_states[idx] = self.states[idx]
        real = self._real
        if self.any_vehicle:
            self._draw_airframes(idx)
        draws = real.draw([self.rngs[i] for i in idx]) if self._draws else None
        if self.dial_range is not None:  # drawn after the rest, so that a seed's start is the same without the dial
            low, high = self.dial_range
            self.dial[idx] = [low if low == high else self.rngs[i].uniform(low, high) for i in idx]
        if draws is not None:
            narrow = self.dial[idx] if self.options.dial_narrows_realism else None
            share = self.realism.nominal_share
            if share > 0.0:  # drawn after the dial, so that a seed's flight is the same without the share
                nominal = np.array([self.rngs[i].random() < share for i in idx], dtype=np.float64)
                narrow = nominal if narrow is None else np.maximum(narrow, nominal)
            real.apply(draws, idx, self._packed_params, self.hover_thrusts, narrow)
        self.thrusts[idx] = self.hover_thrusts[idx, None]
        if self.ctbr:  # the pilot "sent" a hover command before the episode, and the motors obey it
            collective = 4.0 * self.hover_thrusts[idx] / real.actuation[idx, :4].mean(axis=1)
            real.history[idx] = 0.0
            real.history[idx, :, 0] = collective[:, None]
            real.motors[idx] = self.hover_thrusts[idx, None]
        self.steps[idx] = 0
        self.divergence[idx] = 0
        if self.dial_range is not None:
            task = self.task
            self._dial_weights[idx] = task.weights + self.dial[idx, None] * (task.weights_fast - task.weights)
            self.obs[idx, -1] = self.dial[idx]
        self.task.observe(self._observed(idx), self.thrusts, self.task_state, self.episode, self.obs, idx)
        if self.commanded:  # the pilot "sent" the hover command before the episode
            self._sent[idx] = self._hover_commands(idx)[:, None]
        if self.action_history or self.observation_filters:  # before the first step, the hover command
            first = real.history[idx, 0] if self.ctbr else (self._sent if self.commanded else self.thrusts)[idx]
        if self.action_history:
            self._commands[idx] = first[:, None, :]
            self.obs[idx, self.task.obs_dim : self._past_start] = self._commands[idx].reshape(len(idx), -1)
        if self.observation_history:  # before the first step, the earlier observations are the first one
            self._past[idx] = self.obs[idx, None, : self.task.obs_dim]
            self.obs[idx, self._past_start : self._past_end] = self._past[idx].reshape(len(idx), -1)
        if self.observation_filters:  # and the moving averages start at the first observation
            self._filtered[idx] = np.concatenate([self.obs[idx, : self.task.obs_dim], first], axis=1)[:, None, :]
            self.obs[idx, self._past_end : self._features_start] = self._filtered[idx].reshape(len(idx), -1)
        if self.airframe_observation:
            start = self._features_start
            self.obs[idx, start : start + N_AIRFRAME_FEATURES] = self._airframe_features(idx)
        return self.obs

    def _airframe_features(self, idx: np.ndarray) -> np.ndarray:
        """Drones ``idx``'s airframe as it flies this episode (realism's draw included), the
        ``airframe_observation`` entries (docs/conventions.md): what a teacher may know and a pilot
        must infer."""
        p = self._packed_params[idx]
        mass, arm = p[:, P_MASS], p[:, P_ARM] / math.sqrt(2.0)
        real = self._real
        if real is None:
            gain = np.ones(len(idx))
            lag = np.tile(self.airframe.motor_lag(), (len(idx), 1))
            latency = np.zeros(len(idx))
        else:
            act = real.actuation[idx]
            gain = act[:, A_GAIN0 : A_GAIN0 + 4].mean(axis=1)
            lag, latency = act[:, [A_TAU_UP, A_TAU_DOWN]], act[:, A_LATENCY]
        c = self._curves[idx]
        return airframe_features(
            mass, 4.0 * self.max_thrusts[idx] * gain / (mass * p[:, P_GRAVITY]), p[:, P_IXX] / (mass * arm * arm),
            p[:, P_IZZ] / p[:, P_IXX], arm, p[:, P_TORQUE_RATIO], lag, latency, c[:, 2] / np.maximum(c[:, 1] + c[:, 2], 1e-12),
        )  # fmt: skip

    def _observed(self, idx: np.ndarray | None = None) -> np.ndarray:
        """The states as the sensors report them: the true ones, or with realism's noise on drones ``idx``."""
        real = self._real
        if real is None or not self._noisy:
            return self.states
        if idx is None:
            sense(self.n, self.states, real.sigma, real.rng_state, real.sensed)
        else:
            streams = real.rng_state[idx]
            sensed = np.empty((len(idx), STATE_DIM))
            sense(len(idx), self.states[idx], real.sigma[idx], streams, sensed)
            real.rng_state[idx] = streams
            real.sensed[idx] = sensed
        return real.sensed

    def validate_actions(self, actions) -> np.ndarray:
        a = np.asarray(actions, dtype=np.float64)
        what = "collective thrust in newtons, body rates in rad/s" if self.ctbr else "thrusts in newtons"
        if a.shape != (self.n, 4):
            if self.n == 1 and a.shape == (4,):
                a = a.reshape(1, 4)
            else:
                raise ValueError(f"actions must have shape ({self.n}, 4) ({what}), got {a.shape}")
        if not np.isfinite(a).all():
            bad = np.argwhere(~np.isfinite(a))
            more = f" and {len(bad) - 8} more" if len(bad) > 8 else ""
            raise ValueError(f"actions contain NaN or infinite values at (drone, component) {bad[:8].tolist()}{more}")
        return a

    def step(self, actions) -> None:
        """Apply one control step of actions (N, 4): thrusts in newtons (clipped to each drone's
        [0, max]), or in the ctbr mode collective thrust and body rates (clipped to their bounds).

        Updates ``obs``, ``reward``, ``terms``, ``terminated``, ``truncated``, ``success`` in place,
        through the stages :meth:`_pipeline` chose when the batch was built.
        """
        commands = self._command(self.validate_actions(actions))
        self.prev_states[:] = self.states
        for stage in self._stages:
            stage(commands)

    # ---------------------------------------------------------------- the step, stage by stage

    def _pipeline(self) -> tuple:
        """The step's stages for this batch's options, chosen once: actuation (the ideal vehicle,
        or the realism model's motors, latency and wind, or the ctbr rate loop), the task's score,
        the dial's per-drone weights, sensor noise, the two histories, and the episode ends."""
        real = self._real
        self._command = self._clip_ctbr if self.ctbr else self._curve_thrusts if self.commanded else self._clip_thrusts
        stages = [self._integrate_actuated if real is not None and self._actuated else self._integrate_ideal]
        if self.observation_history:
            stages.append(self._shift_past_observations)
        stages.append(self._score)
        if self.dial_range is not None:
            stages.append(self._weigh_by_dial)
        if real is not None and self._noisy:
            stages.append(self._observe_sensed)
        if self.action_history:
            stages.append(self._append_commands)
        if self.observation_history:
            stages.append(self._append_past_observations)
        if self.observation_filters:
            stages.append(self._append_filtered)
        stages.append(self._end_episodes)
        return tuple(stages)

    def _clip_thrusts(self, a: np.ndarray) -> np.ndarray:
        return np.clip(a, 0.0, self.max_thrusts[:, None], out=self.thrusts)

    def _curve_thrusts(self, a: np.ndarray) -> np.ndarray:
        """Motor commands (N, 4) in [0, 1] -> thrusts by each drone's thrust curve."""
        u = np.clip(a, 0.0, 1.0, out=self._sent)
        c = self._curves
        thrust = c[:, 0:1] + u * (c[:, 1:2] + c[:, 2:3] * u)
        return np.clip(thrust, 0.0, self.max_thrusts[:, None], out=self.thrusts)

    def _hover_commands(self, idx: np.ndarray) -> np.ndarray:
        """The motor command (n,) at which drones ``idx``'s nominal motors give their hover thrust."""
        return curve_command(self._curves[idx], self.hover_thrusts[idx])

    def _draw_airframes(self, idx: np.ndarray) -> None:
        """Drones ``idx`` draw their airframes (``vehicle="any"``), before the realism's draws."""
        frames = [GENERALIST.airframe(self.rngs[i].random(GENERALIST.N_DRAWS)) for i in idx]
        self.set_vehicles([a.params() for a in frames], idx)
        self._curves[idx] = [a.thrust_curve for a in frames]
        self._real.set_nominal(idx, self._packed_params[idx], np.array([a.motor_lag() for a in frames]))

    def _clip_ctbr(self, a: np.ndarray) -> np.ndarray:
        high = np.broadcast_to(self.action_high, a.shape).copy()
        high[:, 0] = 4.0 * self.max_thrusts
        return np.clip(a, self.action_low, high)

    def _integrate_ideal(self, commands: np.ndarray) -> None:
        integrate_inplace(
            self.states, self.thrusts, self._packed_params, self.dt, self.substeps, self._method,
            self.max_body_rate, self.status,
        )  # fmt: skip
        self.steps += 1

    def _integrate_actuated(self, commands: np.ndarray) -> None:
        real = self._real
        integrate_actuated(
            self.states, real.motors, real.history, self._packed_params, real.actuation, real.accel, self.dt,
            self.substeps, self._method, self.max_body_rate, self.status,
            self._control if self.ctbr else None, self._applied, real.lags, real.rng_state,
            (real.wind, real.gusts, real.gust_sigma, real.gust_tau),
            (real.sigma, real.sensed) if self._noisy else None, commands,
        )  # fmt: skip
        if self.ctbr:
            self.thrusts[:] = self._applied
        self.steps += 1

    def _shift_past_observations(self, commands: np.ndarray) -> None:
        """The observation this step replaces becomes the newest earlier one."""
        self._past[:, 1:] = self._past[:, :-1]
        self._past[:, 0] = self.obs[:, : self.task.obs_dim]

    def _score(self, commands: np.ndarray) -> None:
        self.task.score_step(self._inputs, self._outputs)

    def _weigh_by_dial(self, commands: np.ndarray) -> None:
        """The kernels wrote the features; weigh them per drone, at each drone's dial."""
        np.multiply(self.terms, self._dial_weights, out=self.terms)
        self.terms.sum(axis=1, out=self.reward)

    def _observe_sensed(self, commands: np.ndarray) -> None:
        """The task's observation of the states as the sensors saw them (the actuated integrator
        has sensed them already)."""
        real = self._real
        sensed = real.sensed if self._actuated else self._observed()
        self.task.observe(sensed, self.thrusts, self.task_state, self.episode, self.obs, self._all)

    def _append_commands(self, commands: np.ndarray) -> None:
        self._commands[:, 1:] = self._commands[:, :-1]
        self._commands[:, 0] = self._sent if self.commanded else commands
        self.obs[:, self.task.obs_dim : self._past_start] = self._commands.reshape(self.n, -1)

    def _append_past_observations(self, commands: np.ndarray) -> None:
        self.obs[:, self._past_start : self._past_end] = self._past.reshape(self.n, -1)

    def _append_filtered(self, commands: np.ndarray) -> None:
        """Each moving average moves its share of the way to this step's observation and command."""
        newest = np.concatenate([self.obs[:, : self.task.obs_dim], self._sent if self.commanded else commands], axis=1)
        self._filtered += self._filter_share * (newest[:, None, :] - self._filtered)
        self.obs[:, self._past_end : self._features_start] = self._filtered.reshape(self.n, -1)

    def _end_episodes(self, commands: np.ndarray) -> None:
        if self.status.any():
            self._end_diverged(np.flatnonzero(self.status))
        np.greater_equal(self.steps, self.max_episode_steps, out=self.truncated)
        self.truncated &= ~self.terminated

    def _end_diverged(self, idx: np.ndarray) -> None:
        """Drones ``idx`` spun past the gyro limit or blew up: their episode ends as the task's
        failure (its ``failure_term``), with finite terms and observations; the rest fly on."""
        task = self.task
        terms = self.terms[idx]
        terms[~np.isfinite(terms)] = 0.0
        col = task.term_names.index(task.failure_term)
        terms[:, col] = self._dial_weights[idx, col]
        self.terms[idx] = terms
        self.reward[idx] = terms.sum(axis=1)
        self.terminated[idx] = True
        self.success[idx] = False
        self.divergence[idx] = self.status[idx]
        if task.failure_column is not None:
            self.task_state[idx, task.state_columns.index(task.failure_column)] = 1.0
        obs = np.nan_to_num(self.obs[idx], nan=0.0, posinf=OBS_BOUND, neginf=-OBS_BOUND)
        self.obs[idx] = np.clip(obs, -OBS_BOUND, OBS_BOUND)

    def divergence_reason(self, i: int) -> str | None:
        """Why drone ``i``'s episode diverged, or None."""
        return DIVERGENCE_REASONS.get(int(self.divergence[i]))

    def score_states(self) -> None:
        """Score ``prev_states`` -> ``states`` as they stand (the task's ``score_step``), without
        integrating (for scripted states in tests and analyses)."""
        self.task.score_step(self._inputs, self._outputs)

    def episode_metrics(self, i: int) -> dict[str, float]:
        """Task metrics of drone ``i`` so far (read them before it is reset)."""
        return self.task.named_metrics(self.task_state[i])

    def episode_data(self, i: int) -> dict[str, np.ndarray]:
        """Episode data of drone ``i`` (its course, target, ...)."""
        return {name: values[i].copy() for name, values in self.episode.items()}

    def config(self) -> dict:
        return {
            **self.task.config(),
            "dt": self.dt,
            "integrator": self.integrator,
            "substeps": self.substeps,
            "max_episode_steps": self.max_episode_steps,
            "max_body_rate_radps": self.max_body_rate,
            "realism": self.realism.to_dict() if self.realism.enabled else None,
            "action_history": self.action_history,
            "observation_history": self.observation_history,
            **({"observation_filters": list(self.observation_filters)} if self.observation_filters else {}),
            **({"aggressiveness": _plain_dial(self.aggressiveness)} if self.dial_range is not None else {}),
            "action_mode": self.action_mode,
            "control_rate_hz": 1.0 / self.dt,
            "rate_loop_hz": self.rate_loop_hz,
            "ctbr_max_rates_radps": list(self.ctbr_max_rates),
            "vehicle": self.params.to_dict(),
            **({"airframe": self.options.vehicle} if self.options.vehicle is not None else {}),
        }


def _plain_dial(value):
    return list(value) if isinstance(value, tuple) else value
