"""Per-drone loops compiled twice: serial for small batches, threaded (numba prange) for large."""

from __future__ import annotations

import types

import numba as nb

PARALLEL_MIN_BATCH = 512
"""Below this many drones, starting threads costs more than it saves."""


class BatchedKernel:
    """Wraps a function whose drone loop uses ``numba.prange``; call it as ``kernel(n, *args)``."""

    def __init__(self, fn) -> None:
        # numba's on-disk cache is keyed by the function's qualified name, not by its compile
        # options: the threaded copy needs a name of its own or it loads the serial build.
        self.serial = nb.njit(cache=True)(fn)
        self.parallel = nb.njit(cache=True, parallel=True)(_renamed(fn, "_threaded"))

    def __call__(self, n: int, *args):
        return (self.parallel if n >= PARALLEL_MIN_BATCH else self.serial)(*args)


def _renamed(fn, suffix: str):
    copy = types.FunctionType(fn.__code__, fn.__globals__, fn.__name__ + suffix, fn.__defaults__, fn.__closure__)
    copy.__qualname__ = fn.__qualname__ + suffix
    return copy
