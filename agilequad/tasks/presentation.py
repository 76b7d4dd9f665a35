"""How a task is shown, declared as data: plots, scenery, camera, overlay text, summary metrics.

The renderer, plotter, video writer and CLI read these and know no task by name. Quantities are
small functions of an :class:`Episode` (one drone's recorded flight), written with numpy.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np


class Episode:
    """One drone's recorded episode.

    ``time`` (T+1,) s, ``states`` (T+1, 13), ``thrusts`` (T, 4) N, ``task_state`` (T+1, K) with
    column names ``columns``, and ``data``: the drone's episode data (course, target, ...).
    """

    def __init__(self, task, traj: dict, index: int = 0) -> None:
        n = int(traj["lengths"][index])
        self.task = task
        self.time = traj["time"][: n + 1]
        self.states = traj["states"][: n + 1, index]
        self.thrusts = traj["thrusts"][:n, index]
        self.task_state = traj["task_states"][: n + 1, index]
        self.columns = list(traj["task_columns"])
        self.data = {name: values[index] for name, values in traj["episode_data"].items()}
        self.params = traj["vehicles"][index]

    def column(self, name: str) -> np.ndarray:
        return self.task_state[:, self.columns.index(name)]

    @property
    def speed(self) -> np.ndarray:
        return np.linalg.norm(self.states[:, 3:6], axis=1)

    @property
    def tilt_deg(self) -> np.ndarray:
        """Angle between body z and world z, degrees."""
        s = self.states
        return np.degrees(np.arccos(np.clip(1 - 2 * (s[:, 7] ** 2 + s[:, 8] ** 2), -1, 1)))


Quantity = Callable[[Episode], np.ndarray]
"""Values (T+1,) over an episode's time."""


@dataclass(frozen=True)
class Line:
    label: str
    values: Quantity
    step: bool = False
    """Draw as a step function (counts such as gates passed)."""


@dataclass(frozen=True)
class Reference:
    """A horizontal line (``value``) or band (``low``-``high``) with a label saying what it is."""

    label: str
    value: float | None = None
    low: float | None = None
    high: float | None = None


@dataclass(frozen=True)
class TimePlot:
    """Quantities against time; ``right`` lines go on a second y axis."""

    name: str
    """File stem, e.g. ``flip_attitude``."""
    title: str
    ylabel: str
    lines: Sequence[Line]
    references: Sequence[Reference] | Callable[[Episode], Sequence[Reference]] = ()
    right_ylabel: str = ""
    right: Sequence[Line] = ()
    right_references: Sequence[Reference] = ()


@dataclass(frozen=True)
class PathPlot:
    """The flown path with the scenery: ``view`` is ``"3d"`` (equal axes) or ``"top"`` (x-y)."""

    name: str
    title: str
    view: str = "3d"


# ---------------------------------------------------------------------------------- scenery


@dataclass(frozen=True)
class GateShape:
    """A gate opening in a vertical plane with a frame; ``normal`` is the horizontal direction
    of travel (unit x, y)."""

    centre: tuple[float, float, float]
    normal: tuple[float, float]
    half_width: float
    half_height: float
    frame: float
    label: str = ""


@dataclass(frozen=True)
class ZoneShape:
    """A cylindrical target zone of ``radius`` around ``centre``, ``half_height`` above and below."""

    centre: tuple[float, float, float]
    radius: float
    half_height: float
    label: str = ""


@dataclass(frozen=True)
class MarkerShape:
    """A small point of reference (a setpoint, a target altitude)."""

    position: tuple[float, float, float]
    label: str = ""
    radius: float = 0.05


Shape = GateShape | ZoneShape | MarkerShape


@dataclass(frozen=True)
class Camera:
    """Chase camera: eye and look-at point as offsets from the drone, world frame, m."""

    eye_offset: tuple[float, float, float]
    target_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    fov_deg: float = 60.0
    minimap: str | None = None
    """A wide view drawn into the video's corner, for tasks that cover ground: ``"top"`` (x-y) or
    ``"side"`` (horizontal distance from the start against altitude); None for none."""


@dataclass(frozen=True)
class Presentation:
    """Everything the presentation layer needs to show a task."""

    plots: Sequence[TimePlot | PathPlot]
    camera: Camera
    summary: dict[str, str]
    """Metric name -> label with unit, in the order the evaluation table prints them."""
    key_metric: tuple[str, str]
    """(metric, format) for one-line summaries, e.g. ``("flip_time_s", "flip time {:.2f} s")``."""
    overlay: Callable[[Episode, int], str]
    """Progress text of frame k."""
    also_evaluate: dict[str, dict[str, Any]] = field(default_factory=dict)
    """Further evaluations a model card reports: name -> option changes (e.g. the flip judged
    without its recovery)."""
