"""What the controllers fly, per task: a reference position, velocity and acceleration against
time for each drone, made once at the start of its episode from the task's episode data.

- hover: the setpoint, at rest;
- dive: a straight line from the start to the target, flown as a trapezoid in speed (accelerate
  down at ``descent_accel``, at most ``max_speed``, brake at ``brake_accel``): the minimum-time
  profile of a point mass with those limits, chosen inside what the weakest vehicle of the
  robustness bar can do;
- slalom (any course): a minimum-snap curve through the gate centres, from the start to a point
  ``exit_m`` past the last gate, its legs timed at ``speed`` m/s (Mellinger and Kumar 2011),
  crossing each gate at ``speed`` along its normal, square through the opening; on a course
  scaled down to a smaller airframe (``scale`` below 1, docs/vehicles.md) both are times the
  scale, so that the path keeps its shape in time;
- flip: the start's x, y at the task's target altitude, at rest (the flip itself is the rate-mode
  sequence of agilequad.control.flip);
- track: the task's own reference (the figure-eight, Lissajous curve or polynomial of the episode).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from agilequad.control.base import gain
from agilequad.control.minsnap import MinimumSnap


@dataclass(frozen=True)
class ReferenceGains:
    """What every controller's gains hold for its references."""

    descent_accel: float = gain(6.0, "dive, m/s², downward at first")
    brake_accel: float = gain(9.0, "dive, m/s², braking")
    max_speed: float = gain(12.0, "dive, m/s, at most")
    speed: float = gain(6.0, "slalom, m/s, along the legs and through each gate (times a course's scale below 1)")
    exit_m: float = gain(4.0, "slalom, m, the path's end past the last gate (times a course's scale below 1)")


class Reference:
    """Per-drone references; ``at(t)`` gives (N, 3) position, velocity and acceleration."""

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        raise NotImplementedError


class Hold(Reference):
    """Each drone's point ``points`` (N, 3), at rest."""

    def __init__(self, points: np.ndarray) -> None:
        self.points = np.asarray(points, np.float64).copy()

    def at(self, t: float):
        zero = np.zeros_like(self.points)
        return self.points, zero, zero


def trapezoid(distance: float, accel: float, brake: float, vmax: float):
    """Times (t_accel, t_cruise, t_brake) and peak speed of the minimum-time rest-to-rest profile."""
    peak = math.sqrt(2.0 * distance * accel * brake / (accel + brake))
    if peak > vmax:
        peak = vmax
        cruise = (distance - vmax**2 / (2 * accel) - vmax**2 / (2 * brake)) / vmax
    else:
        cruise = 0.0
    return peak / accel, cruise, peak / brake, peak


class Descent(Reference):
    """Straight lines from ``starts`` to ``targets`` (N, 3), each flown as :func:`trapezoid`."""

    def __init__(self, starts, targets, accel: float, brake: float, vmax: float) -> None:
        self.starts = np.asarray(starts, np.float64).copy()
        self.targets = np.asarray(targets, np.float64).copy()
        delta = self.targets - self.starts
        self.length = np.linalg.norm(delta, axis=1)
        self.direction = delta / np.maximum(self.length, 1e-9)[:, None]
        self.accel, self.brake = accel, brake
        self.phases = np.array([trapezoid(d, accel, brake, vmax) for d in self.length])  # (N, 4)

    def at(self, t: float):
        t1, t2, t3, peak = self.phases.T
        s = np.empty(len(t1))
        v = np.empty(len(t1))
        a = np.empty(len(t1))
        up = t <= t1
        s[up], v[up], a[up] = 0.5 * self.accel * t**2, self.accel * t, self.accel
        cruise = (t > t1) & (t <= t1 + t2)
        s1 = 0.5 * self.accel * t1**2
        s[cruise], v[cruise], a[cruise] = s1[cruise] + peak[cruise] * (t - t1[cruise]), peak[cruise], 0.0
        down = t > t1 + t2
        tb = np.minimum(t - t1 - t2, t3)[down]
        s[down] = s1[down] + peak[down] * t2[down] + peak[down] * tb - 0.5 * self.brake * tb**2
        v[down] = peak[down] - self.brake * tb
        a[down] = np.where(t - t1[down] - t2[down] < t3[down], -self.brake, 0.0)
        s = np.minimum(s, self.length)
        d = self.direction
        return self.starts + s[:, None] * d, v[:, None] * d, a[:, None] * d


class GatePath(Reference):
    """A :class:`MinimumSnap` per drone through its course's gate centres."""

    def __init__(self, starts: np.ndarray, gates: np.ndarray, n_gates: np.ndarray, speed: float, exit_m: float):
        self.paths = []
        for start, course, count in zip(starts, gates, n_gates):
            course = course[: int(count)]
            centres = course[:, 0:3]
            normals = np.zeros((len(course), 3))
            normals[:, 0:2] = course[:, 3:5]
            arrivals = centres - np.vstack([start, centres[:-1]])
            normals *= np.where(np.einsum("ni,ni->n", normals, arrivals) < 0.0, -1.0, 1.0)[:, None]  # the way it goes
            points = np.vstack([start, centres, centres[-1] + exit_m * normals[-1]])
            legs = np.linalg.norm(np.diff(points, axis=0), axis=1)
            velocities = np.zeros_like(points)
            velocities[1:-1] = speed * normals
            velocities[-1] = speed * normals[-1]
            durations = legs / speed
            durations[0] *= 2.0  # the first leg starts at rest
            self.paths.append(MinimumSnap(points, velocities, np.maximum(durations, 0.2)))

    def at(self, t: float):
        samples = [path.sample(t) for path in self.paths]
        return tuple(np.array([s[k] for s in samples]) for k in range(3))


class Tracked(Reference):
    """The track task's own references (episode data ``reference``), with the acceleration by
    central differences of the velocity."""

    def __init__(self, refs: np.ndarray, duration: float) -> None:
        self.refs, self.duration = np.asarray(refs, np.float64).copy(), duration

    def at(self, t: float):
        from agilequad.tasks.track import references_at

        h = 1e-3
        p, v = references_at(self.refs, t, self.duration)
        a = (
            references_at(self.refs, t + h, self.duration)[1]
            - references_at(self.refs, max(t - h, 0.0), self.duration)[1]
        )
        return p, v, a / (t + h - max(t - h, 0.0))


def reference_for(task: str, sim, gains) -> Reference:
    """The reference of every drone of the batch ``sim``, just reset."""
    starts = np.asarray(sim.obs[:, 0:3], np.float64)  # where the sensors put the start
    if task == "hover":
        return Hold(sim.episode["setpoint"])
    if task == "dive":
        return Descent(starts, sim.episode["target"], gains.descent_accel, gains.brake_accel, gains.max_speed)
    if task == "slalom":
        shrink = min(1.0, sim.task.scale)  # a course scaled down to a smaller airframe is flown slower
        return GatePath(
            starts, sim.episode["gates"], sim.episode["n_gates"], gains.speed * shrink, gains.exit_m * shrink
        )
    if task == "track":
        return Tracked(sim.episode["reference"], sim.task.episode_s)
    if task == "flip":
        points = starts.copy()
        points[:, 2] = sim.task.options.target_altitude_m
        return Hold(points)
    raise ValueError(f"no controller reference for task {task!r}")
