"""Slalom courses as data: read from a YAML/JSON file or plain data, or generated per episode.

File format (docs/conventions.md)::

    gates:                        # flown in this order
      - center: [5.0, 15.0, 2.0]  # m, world frame ("centre" works too)
        yaw_deg: 0.0              # gate normal: world +y rotated about world z; optional, default 0
        size: [2.0, 2.0]          # opening width and height, m; optional, default 2 x 2
    start: [0.0, 0.0, 2.0]        # optional, default (0, 0, 2)
    vehicle: report               # optional: the airframe these lengths are for, default report;
                                  # another airframe flies them scaled by its size (docs/vehicles.md)

A course's flight box follows from it (:func:`course_bounds`), except the report's course, which
keeps the report's box.
"""

from __future__ import annotations

import difflib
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


COURSE_NAMES = ("random", "report")
"""Courses given by name: a new random course per drone and episode, or the report's five gates."""
COURSE_KEYS = ("gates", "start", "vehicle")
GATE_KEYS = ("center", "centre", "yaw_deg", "size", "normal", "width_m", "height_m", "frame_m")
MIN_START_Z_M = 0.5
"""The least start height: the ground ends an episode at z < GROUND_Z, and a start must leave room."""
MAX_SIZE_M = 100.0
"""The largest gate opening (width or height) and frame a course may give, m."""


def nearest(word: str, known) -> str:
    """' (did you mean ...?)' with the known word nearest ``word``, or '' if none is near."""
    close = difflib.get_close_matches(str(word), list(known), n=1, cutoff=0.5)
    return f" (did you mean {close[0]!r}?)" if close else ""


def check_keys(data: dict, known, where: str) -> None:
    """Refuse keys of ``data`` that are not ``known``, naming each with the nearest known key."""
    for key in data:
        if key not in known:
            raise OptionError(f"{where}: unknown key {key!r}{nearest(key, known)}; known keys: {', '.join(known)}")


def check_numbers(value: Any, n: int | None, where: str) -> tuple[float, ...] | float:
    """``value`` as ``n`` finite numbers (a tuple), or as one finite number if ``n`` is None."""
    if n is None:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise OptionError(f"{where} must be a number, got {value!r}")
        if not math.isfinite(value):
            raise OptionError(f"{where} must be finite, got {value!r}")
        return float(value)
    if isinstance(value, (str, bytes)) or not isinstance(value, (list, tuple)) or len(value) != n:
        raise OptionError(f"{where} must be a list of {n} numbers, got {value!r}")
    return tuple(check_numbers(v, None, f"{where}[{k}]") for k, v in enumerate(value))


def check_gate(gate: Any, where: str) -> dict[str, Any]:
    """A gate's plain data checked (keys, types, finite values, sizes in range) and spelt the
    way :meth:`Gate.from_dict <agilequad.tasks.slalom.Gate.from_dict>` takes it."""
    if not isinstance(gate, dict):
        raise OptionError(f"{where} must be a mapping with 'center' (and optional yaw_deg, size), got {gate!r}")
    check_keys(gate, GATE_KEYS, where)
    d = dict(gate)
    if "center" in d and "centre" in d:
        raise OptionError(f"{where}: give 'center' or 'centre', not both")
    if "center" in d:
        d["centre"] = d.pop("center")
    if "centre" not in d:
        raise OptionError(f"{where} needs 'center': [x, y, z] in metres")
    if "yaw_deg" in d and "normal" in d:
        raise OptionError(f"{where}: give 'normal' or 'yaw_deg', not both")
    if "size" in d and ({"width_m", "height_m"} & set(d)):
        raise OptionError(f"{where}: give 'size' or width_m/height_m, not both")
    d["centre"] = check_numbers(d["centre"], 3, f"{where} center")
    if "yaw_deg" in d:
        d["yaw_deg"] = check_numbers(d["yaw_deg"], None, f"{where} yaw_deg")
    if "normal" in d:
        d["normal"] = check_numbers(d["normal"], 2, f"{where} normal")
        if math.hypot(*d["normal"]) == 0:
            raise OptionError(f"{where} normal must not be (0, 0)")
    if "size" in d:
        d["width_m"], d["height_m"] = check_numbers(d.pop("size"), 2, f"{where} size")
    for key in ("width_m", "height_m", "frame_m"):
        if key in d:
            d[key] = check_numbers(d[key], None, f"{where} {key}")
            low = 0.0 if key == "frame_m" else 1e-3
            if not low <= d[key] <= MAX_SIZE_M:
                raise OptionError(f"{where} {key} must be in [{low:g}, {MAX_SIZE_M:g}] m, got {d[key]:g}")
    return d


def check_start(start: Any, where: str = "course start") -> tuple[float, float, float]:
    """A start position: three finite numbers, at least :data:`MIN_START_Z_M` above the ground."""
    start = check_numbers(start, 3, f"{where} (x, y, z)")
    if start[2] < MIN_START_Z_M:
        raise OptionError(f"{where} z = {start[2]:g} m is below {MIN_START_Z_M:g} m: a start must be above the ground")
    return start


def check_layout(rows: np.ndarray, start) -> None:
    """Refuse packed gate rows (G, 8) whose openings reach below the ground or whose frames
    intersect each other or the start."""
    for k, (z, hh) in enumerate(rows[:, [2, 6]], 1):
        if z - hh < 0.0:
            raise OptionError(
                f"gate {k}: its opening reaches z = {z - hh:g} m, below the ground (z = 0): raise its center"
            )
    outer = [_frame_segment(row) for row in rows]
    for i in range(len(rows)):
        for j in range(i + 1, len(rows)):
            (a0, a1, az), (b0, b1, bz) = outer[i], outer[j]
            overlap_z = az[0] <= bz[1] and bz[0] <= az[1]
            if overlap_z and _segment_distance(a0, a1, b0, b1) < 0.5 * (rows[i, 7] + rows[j, 7]) + 1e-9:
                raise OptionError(f"gates {i + 1} and {j + 1} intersect: their frames cross; move them apart")
    if start is not None:
        p = np.asarray(start, float)
        for k, (x, y, z, nx, ny, hw, hh, frame) in enumerate(rows, 1):
            n = np.array([nx, ny]) / math.hypot(nx, ny)
            along, across, up = float(np.dot(p[:2] - (x, y), n)), float(n[0] * (p[1] - y) - n[1] * (p[0] - x)), p[2] - z
            in_frame = abs(across) <= hw + frame and abs(up) <= hh + frame and not (abs(across) < hw and abs(up) < hh)
            if abs(along) <= frame and in_frame:
                raise OptionError(f"the start {tuple(p.tolist())} is inside gate {k}'s frame; move it")


def _frame_segment(row: np.ndarray):
    """A gate's frame as a horizontal segment (its two ends, xy) and its z range."""
    x, y, z, nx, ny, hw, hh, frame = row
    t = np.array([ny, -nx]) / math.hypot(nx, ny)
    c = np.array([x, y])
    return c - (hw + frame) * t, c + (hw + frame) * t, (z - hh - frame, z + hh + frame)


def _segment_distance(a0, a1, b0, b1) -> float:
    """The least distance between the 2-D segments a0-a1 and b0-b1."""

    def point(p, q0, q1):
        d = q1 - q0
        t = 0.0 if not d.any() else float(np.clip(np.dot(p - q0, d) / np.dot(d, d), 0.0, 1.0))
        return float(np.linalg.norm(p - (q0 + t * d)))

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    d1, d2, d3, d4 = cross(b0, b1, a0), cross(b0, b1, a1), cross(a0, a1, b0), cross(a0, a1, b1)
    if d1 * d2 < 0 and d3 * d4 < 0:
        return 0.0
    return min(point(a0, b0, b1), point(a1, b0, b1), point(b0, a0, a1), point(b1, a0, a1))


def read_course(value: Any) -> tuple[list[dict], tuple[float, float, float] | None, str | None]:
    """(gates as checked dicts, start or None, vehicle or None) from a file path, a mapping with
    ``gates``, or a list."""
    data = value
    source = "course"
    if isinstance(value, (str, Path)):
        path = Path(value)
        if not path.is_file():
            hint = nearest(str(value), COURSE_NAMES) if path.suffix == "" and len(path.parts) == 1 else ""
            raise OptionError(
                f"course file not found: {path}{hint}; a course is a YAML/JSON file, 'random' or 'report'"
            )
        try:
            data = yaml.safe_load(path.read_text())
        except yaml.YAMLError as exc:
            raise OptionError(f"cannot read course file {path}: {exc}".splitlines()[0]) from None
        source = f"course file {path}"
    start = vehicle = None
    if isinstance(data, dict):
        check_keys(data, COURSE_KEYS, source)
        if "gates" not in data:
            raise OptionError(f"{source} needs 'gates': a list of gates, each with 'center'")
        start, vehicle = data.get("start"), data.get("vehicle")
        data = data["gates"]
    if not isinstance(data, (list, tuple)) or not data:
        raise OptionError(f"{source} needs a non-empty list of gates, got {data!r}")
    gates = [check_gate(g, f"{source}, gate {k}") for k, g in enumerate(data, 1)]
    if start is not None:
        start = check_start(start, f"{source} start")
    return gates, start, vehicle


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
