"""Per-drone loops compiled twice: serial for small batches, threaded (numba prange) for large.

**Threads follow the CPUs.** The threaded copies run on as many numba threads as the process may
use: its CPU affinity (``taskset``, a container's CPU set), or fewer when asked
(:func:`set_threads`: ``agilequad train --threads``, a sweep trial's CPUs). With one CPU the
threaded copies are never run.

**A busy machine.** A threaded loop waits for its slowest thread, and a thread whose core another
process holds is descheduled for whole time slices: with one of two cores busy the threaded
simulator ran 4-7 times slower than one thread. So each kernel times itself: a large batch runs
the copy (serial or threaded) whose recent time per drone is lower, and now and then
(:data:`EXPLORE_EVERY`) it times the other copy once, so that a machine that becomes busy, or
quiet again, is followed within a few steps. Both copies compute the same numbers
(tests/test_envs.py), so the choice changes the time only.
"""

from __future__ import annotations

import os
import time
import types

import numba as nb

PARALLEL_MIN_BATCH = 512
"""Below this many drones, starting threads costs more than it saves."""
EXPLORE_EVERY = 128
"""Every this many calls of a large batch, the copy not in use is timed once (up to 8 times
rarer when it was that many times slower: at most about 1 % of the time goes to timing the slower copy)."""
_SMOOTHING = 0.25  # weight of the newest timing in each copy's running time per drone

_threads = 1
_forced: int | None = None  # benchmarks only: 0 always serial, 1 always threaded (large batches)


def available_cpus() -> int:
    """The CPUs this process may run on (its affinity mask), at least 1."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # not Linux
        return max(1, os.cpu_count() or 1)


def set_threads(n: int | None = None) -> int:
    """Run the threaded kernels on ``n`` threads (None: the CPUs this process may use), at most
    numba's pool size and the available CPUs; returns the number set."""
    global _threads
    limit = min(available_cpus(), nb.config.NUMBA_NUM_THREADS)
    _threads = max(1, min(int(n), limit) if n else limit)
    nb.set_num_threads(_threads)
    return _threads


def threads() -> int:
    """The number of threads the threaded kernels run on."""
    return _threads


def force(mode: str | None) -> None:
    """For benchmarks: large batches always run ``"serial"`` or ``"threaded"``, or (None) the
    faster copy as timed (the default)."""
    global _forced
    _forced = {None: None, "serial": 0, "threaded": 1}[mode]


class BatchedKernel:
    """Wraps a function whose drone loop uses ``numba.prange``; call it as ``kernel(n, *args)``."""

    def __init__(self, fn) -> None:
        # numba's on-disk cache is keyed by the function's qualified name, not by its compile
        # options: the threaded copy needs a name of its own or it loads the serial build.
        self.serial = nb.njit(cache=True)(fn)
        self.parallel = nb.njit(cache=True, parallel=True)(_renamed(fn, "_threaded"))
        self.per_drone = [float("nan"), float("nan")]  # running seconds per drone: serial, threaded
        self.calls = 0
        self._explore_at = EXPLORE_EVERY
        self._timed = [False, False]  # a copy's first call (loading or compiling it) is not timed
        self._fresh = [False, False]  # its time rests on one sample (a timing of the other copy)

    def __call__(self, n: int, *args):
        if n < PARALLEL_MIN_BATCH or _threads <= 1:
            return self.serial(*args)
        if _forced is not None:
            return (self.parallel if _forced else self.serial)(*args)
        self.calls += 1
        serial, threaded = self.per_drone
        if threaded != threaded or serial != serial:  # NaN: a copy not timed yet
            use = 1 if threaded != threaded else 0
        else:
            use = int(threaded < serial)
        exploring = self.calls >= self._explore_at and serial == serial and threaded == threaded
        if exploring:  # time the other copy; the slower it was, the rarer
            use = 1 - use
            ratio = max(serial, threaded) / max(min(serial, threaded), 1e-12)
            self._explore_at = self.calls + int(EXPLORE_EVERY * min(ratio, 8.0))
        start = time.perf_counter()
        out = (self.parallel if use else self.serial)(*args)
        seconds = (time.perf_counter() - start) / n
        if self._timed[use]:
            # A copy timed after a pause is judged by its newest time alone, and so is its next call
            # (one lucky sample, when the other process happened to be off its core, is not trusted);
            # after that its time is a running average.
            old = self.per_drone[use]
            direct = exploring or self._fresh[use] or old != old
            self.per_drone[use] = seconds if direct else old + _SMOOTHING * (seconds - old)
            self._fresh[use] = exploring
        self._timed[use] = True
        return out


def _renamed(fn, suffix: str):
    copy = types.FunctionType(fn.__code__, fn.__globals__, fn.__name__ + suffix, fn.__defaults__, fn.__closure__)
    copy.__qualname__ = fn.__qualname__ + suffix
    return copy


set_threads()
