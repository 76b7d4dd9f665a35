"""Climb: from rest at 1 m, climb to ``target_altitude_m`` above the start and hold it.

Written against agilequad's task interface only (agilequad.tasks); its step is plain numpy.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from agilequad.tasks import Reset, Task, TaskOptions
from agilequad.tasks.options import option, positive
from agilequad.tasks.presentation import Camera, Line, MarkerShape, PathPlot, Presentation, Reference, TimePlot

TERMS = ("distance", "speed", "at_target", "crash")
COLUMNS = ("time_s", "distance_m", "crashed")


@dataclass(frozen=True)
class ClimbOptions(TaskOptions):
    target_altitude_m: float = option(3.0, "altitude to climb to", "m", positive)
    start_altitude_m: float = option(1.0, "altitude of the start, at rest", "m", positive)
    tolerance_m: float = option(0.3, "success: within this distance of the target at the end", "m", positive)
    ground_m: float = option(0.1, "below this altitude the drone has crashed", "m", positive)


class ClimbTask(Task):
    """Climb to a target altitude and hold it."""

    name = "climb"
    env_name = "Climb"
    summary = "climb from rest at 1 m to 3 m and hold it"
    Options = ClimbOptions
    episode_s = 4.0
    term_names = TERMS
    feature_docs = {
        "distance": "distance to (0, 0, target), m",
        "speed": "‖v‖, m/s",
        "at_target": "1 while within `tolerance_m` of the target",
        "crash": "1 below `ground_m` (ends the episode)",
    }
    failure_term = "crash"
    failure_column = "crashed"
    state_columns = COLUMNS
    metric_names = ("distance_m", "time_s", "crashed")
    variants = {"default": {"distance": -1.0, "speed": -0.1, "at_target": 1.0, "crash": -100.0}}
    profiles = "climb.yml"
    obs_dim = 13

    def packed_config(self):
        o = self.options
        return np.array([o.target_altitude_m, o.tolerance_m, o.ground_m])

    def sample(self, rngs):
        m = len(rngs)
        states = np.zeros((m, 13))
        states[:, :2] = np.array([rng.uniform(-0.2, 0.2, 2) for rng in rngs]).reshape(m, 2)
        states[:, 2] = self.options.start_altitude_m
        states[:, 6] = 1.0
        rows = np.zeros((m, len(COLUMNS)))
        rows[:, 1] = np.linalg.norm(self._error(states), axis=1)
        return Reset(states, rows, {})

    def _error(self, states):
        return np.array([0.0, 0.0, self.options.target_altitude_m]) - states[:, :3]

    def score_step(self, step, out):
        s, ts = step.states, step.task_state
        distance = np.linalg.norm(self._error(s), axis=1)
        crashed = s[:, 2] < self.options.ground_m
        at_target = distance < self.options.tolerance_m
        features = np.c_[distance, np.linalg.norm(s[:, 3:6], axis=1), at_target, crashed]
        np.multiply(features, self.kernel_weights, out=out.terms)
        out.reward[:] = out.terms.sum(axis=1)
        out.terminated[:] = crashed
        out.success[:] = at_target & ~crashed
        ts[:, 0] += step.dt
        ts[:, 1] = distance
        ts[:, 2] = crashed
        self.observe(s, step.thrusts, ts, step.episode, out.obs, np.arange(len(s)))

    def observe(self, states, thrusts, task_state, episode, obs, idx):
        s = states[idx]
        obs[idx, :3] = self._error(s)
        obs[idx, 3:13] = s[:, 3:13]

    def scenery(self, data):
        return [MarkerShape((0.0, 0.0, self.options.target_altitude_m), "target")]

    @cached_property
    def presentation(self) -> Presentation:
        target = self.options.target_altitude_m
        return Presentation(
            plots=(
                TimePlot(
                    "climb_altitude",
                    "climb: altitude",
                    "z [m]",
                    (Line("altitude", lambda ep: ep.states[:, 2]),),
                    (Reference(f"target {target:g} m", value=target),),
                ),
                PathPlot("climb_path", "climb: path"),
            ),
            camera=Camera(eye_offset=(0.0, -1.4, 0.5)),
            summary={"distance_m": "final distance to the target [m]"},
            key_metric=("distance_m", "{:.2f} m from the target"),
            overlay=lambda ep, k: f"z {ep.states[k, 2]:4.2f} m",
        )
