"""A task's array layouts, declared by name: its reward features, its task-state columns and the
packed config its kernels read. Index constants come from the names (:func:`slots`) and the
packed config is filled from its declaration (:class:`PackedConfig`), so no slot is numbered by
hand; the numba kernels still read plain float arrays and integer constants.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np


def slots(names: Sequence[str], *wanted: str) -> tuple[int, ...]:
    """The positions of ``wanted`` in ``names``, looked up by name."""
    if len(set(names)) != len(names):
        raise ValueError(f"names repeat in {tuple(names)}")
    missing = [w for w in wanted if w not in names]
    if missing:
        raise ValueError(f"{missing} not among {tuple(names)}")
    return tuple(list(names).index(w) for w in wanted)


class PackedConfig:
    """The task's options as one float array: ``PackedConfig(target_z="target_altitude_m",
    tilt=lambda task: math.radians(task.options.max_tilt_deg))``. Each slot, in the order given,
    is an option's value (named by a string) or a function of the task; booleans become 0 or 1."""

    def __init__(self, **fill: str | Callable[[Any], float]) -> None:
        self.names = tuple(fill)
        self._fill = tuple(fill.values())

    def __len__(self) -> int:
        return len(self.names)

    def slots(self, *wanted: str) -> tuple[int, ...]:
        return slots(self.names, *wanted)

    def pack(self, task) -> np.ndarray:
        values = [float(getattr(task.options, f)) if isinstance(f, str) else float(f(task)) for f in self._fill]
        return np.array(values, dtype=np.float64)
