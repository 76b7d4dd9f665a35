"""Slalom courses as data: read from a YAML/JSON file or plain data, or generated per episode.

File format (docs/conventions.md)::

    gates:                        # flown in this order
      - center: [5.0, 15.0, 2.0]  # m, world frame ("centre" works too)
        yaw_deg: 0.0              # gate normal: world +y rotated about world z; optional, default 0
        size: [2.0, 2.0]          # opening width and height, m; optional, default 2 x 2
    start: [0.0, 0.0, 2.0]        # optional, default (0, 0, 2)

A course's flight box follows from it (:func:`course_bounds`), except the report's course, which
keeps the report's box.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from agilequad.errors import OptionError

DEFAULT_START = (0.0, 0.0, 2.0)
BOUNDS_MARGIN_M = 10.0
"""How far beyond the course's gates and start the flight box reaches, horizontally, m."""
CEILING_ABOVE_M = 6.0
"""... and above the highest gate top."""
GROUND_Z = 0.2

# Random courses (``course="random"``): drawn per drone at every reset.
RANDOM_MIN_GATES, RANDOM_MAX_GATES = 3, 7
RANDOM_SPACING_M = (8.0, 20.0)
RANDOM_TURN_DEG = 60.0
RANDOM_YAW_DEG = 30.0
RANDOM_HEIGHT_M = (1.0, 4.0)


def read_course(value: Any) -> tuple[list[dict], tuple[float, float, float] | None]:
    """(gates as dicts, start or None) from a file path, a mapping with ``gates``, or a list."""
    data = value
    if isinstance(value, (str, Path)):
        path = Path(value)
        if not path.is_file():
            raise OptionError(f"course file not found: {path}")
        try:
            data = yaml.safe_load(path.read_text())
        except yaml.YAMLError as exc:
            raise OptionError(f"cannot read course file {path}: {exc}".splitlines()[0]) from None
    start = None
    if isinstance(data, dict):
        unknown = set(data) - {"gates", "start"}
        if unknown or "gates" not in data:
            raise OptionError(f"a course needs 'gates' and may have 'start'; got keys {sorted(data)}")
        start = data.get("start")
        data = data["gates"]
    if not isinstance(data, (list, tuple)) or not data:
        raise OptionError(f"a course needs a non-empty list of gates, got {data!r}")
    if start is not None:
        if len(start) != 3 or not all(isinstance(v, (int, float)) and math.isfinite(v) for v in start):
            raise OptionError(f"course start must be three numbers (x, y, z), got {start!r}")
        start = tuple(float(v) for v in start)
    return list(data), start


def course_bounds(gates: np.ndarray, start) -> np.ndarray:
    """Flight box (min_x, max_x, min_y, max_y, max_z, ground_z) around gate rows (G, 8) and start."""
    points = np.vstack([gates[:, :2], np.asarray(start, float)[None, :2]])
    lo, hi = points.min(axis=0) - BOUNDS_MARGIN_M, points.max(axis=0) + BOUNDS_MARGIN_M
    top = float(np.max(gates[:, 2] + gates[:, 6])) + CEILING_ABOVE_M
    return np.array([lo[0], hi[0], lo[1], hi[1], max(top, start[2] + CEILING_ABOVE_M), GROUND_Z])


def random_course(rng: np.random.Generator, start, half_width=1.0, half_height=1.0, frame=0.1):
    """Gate rows (RANDOM_MAX_GATES, 8), zero-padded, and the number of gates, from ``rng``.

    3-7 gates; each 8-20 m after the previous one; the direction to the next gate turns by up to
    ±60° from the previous leg (the first leg is world +y); gate yaw within ±30° of the leg's
    direction; centre heights 1-4 m.
    """
    u = rng.random(1 + 4 * RANDOM_MAX_GATES)
    n = RANDOM_MIN_GATES + min(
        int(u[0] * (RANDOM_MAX_GATES - RANDOM_MIN_GATES + 1)), RANDOM_MAX_GATES - RANDOM_MIN_GATES
    )
    rows = np.zeros((RANDOM_MAX_GATES, 8))
    heading = math.pi / 2  # the first leg along world +y
    x, y = float(start[0]), float(start[1])
    for k in range(n):
        a, b, c, d = u[1 + 4 * k : 5 + 4 * k]
        if k > 0:
            heading += math.radians(RANDOM_TURN_DEG) * (2 * a - 1)
        spacing = RANDOM_SPACING_M[0] + (RANDOM_SPACING_M[1] - RANDOM_SPACING_M[0]) * b
        x, y = x + spacing * math.cos(heading), y + spacing * math.sin(heading)
        yaw = heading - math.pi / 2 + math.radians(RANDOM_YAW_DEG) * (2 * c - 1)  # normal = +y rotated by yaw
        z = RANDOM_HEIGHT_M[0] + (RANDOM_HEIGHT_M[1] - RANDOM_HEIGHT_M[0]) * d
        rows[k] = (x, y, z, -math.sin(yaw), math.cos(yaw), half_width, half_height, frame)
    return rows, n
