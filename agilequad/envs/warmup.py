"""Compiling the simulator's kernels once, and saying so.

numba compiles each kernel on its first call and caches the machine code on disk (``cache=True``).
Compiling all of them takes about two minutes on two cores; a first ``gym.make`` that paid for its
share in silence looked hung. So the first batch built on a machine whose cache is not warm says
what is happening in one line on stderr, compiles every kernel the envs use (:func:`warm_up`:
each task, both action modes, with and without the realism's kernels, at a small and a large
batch), and leaves a stamp beside the cache. ``make`` (the set-up) runs ``agilequad compile``
once, so that the first ``gym.make`` after it is fast. The batch builder is passed in
(``make_batch``), so that this module sits below the factory that calls it.
"""

from __future__ import annotations

import hashlib
import os
import sys
import time
from pathlib import Path

import numba as nb
import numpy as np

PACKAGE = Path(__file__).resolve().parents[1]
EXPECTED_SECONDS = 120
"""What :func:`warm_up` takes on a cold cache on the 2-core development machine (112 s), rounded up
(docs/benchmarks.md, "First use")."""

_state = {"checked": False, "running": False}


def kernel_sources() -> list[Path]:
    """The package's source files that define numba kernels (this one only names them)."""
    here = Path(__file__).resolve()
    return sorted(p for p in PACKAGE.rglob("*.py")
                  if p != here and ("nb.njit" in (text := p.read_text()) or "BatchedKernel(" in text))  # fmt: skip


def stamp_path() -> Path:
    """Where the stamp of a warm cache lives: beside numba's cache for the package's kernels."""
    key = hashlib.sha256()
    key.update(f"{nb.__version__} {sys.version} {np.__version__}".encode())
    for path in kernel_sources():
        stat = path.stat()
        key.update(f"{path.relative_to(PACKAGE)} {stat.st_mtime_ns} {stat.st_size}".encode())
    name = f"agilequad-kernels-{key.hexdigest()[:16]}.stamp"
    if os.environ.get("NUMBA_CACHE_DIR"):
        return Path(os.environ["NUMBA_CACHE_DIR"]) / name
    local = PACKAGE / "__pycache__"
    if os.access(PACKAGE, os.W_OK) or os.access(local, os.W_OK):
        return local / name
    return Path.home() / ".cache" / "agilequad" / name


def warm_up(make_batch) -> float:
    """Compile (or load from the cache) every kernel the envs call, building batches with
    ``make_batch``; returns the seconds taken."""
    from agilequad.kernels import PARALLEL_MIN_BATCH
    from agilequad.tasks.registry import TASKS

    start = time.perf_counter()
    _state["running"] = True
    try:
        for task in TASKS:
            for n in (1, PARALLEL_MIN_BATCH):
                for realism in (None, "realistic"):
                    for mode in ("thrust", "ctbr"):
                        sim = make_batch(task, n, realism=realism, action_mode=mode)
                        sim.seed(list(range(n)))
                        sim.reset()
                        action = 0.5 * (sim.action_low + sim.action_high)
                        for _ in range(3):
                            sim.step(np.tile(action, (n, 1)))
                        # both copies of a threaded kernel: a large batch times the other one too
                        for _ in range(6):
                            sim.step(np.tile(action, (n, 1)))
    finally:
        _state["running"] = False
    return time.perf_counter() - start


def ensure_compiled(make_batch) -> None:
    """Before the first batch of a process: if the kernel cache is not known to be warm, say so in
    one line on stderr, compile every kernel and leave the stamp."""
    if _state["checked"] or _state["running"]:
        return
    _state["checked"] = True
    if stamp_path().exists():
        return
    print(f"agilequad: compiling the simulator's kernels for first use on this machine (about {EXPECTED_SECONDS} s, "
          "once; `make` does it at set-up)", file=sys.stderr, flush=True)  # fmt: skip
    try:
        write_stamp(warm_up(make_batch))
    except OSError:
        pass  # a read-only place: the next process compiles nothing (the cache is warm) but says so again


def compile_kernels(make_batch) -> tuple[float, Path]:
    """What ``agilequad compile`` does: every kernel compiled and cached, and the stamp written."""
    _state["checked"] = True
    seconds = warm_up(make_batch)
    return seconds, write_stamp(seconds)


def write_stamp(seconds: float) -> Path:
    stamp = stamp_path()
    stamp.parent.mkdir(parents=True, exist_ok=True)
    stamp.write_text(f"warm-up {seconds:.1f} s\n")
    return stamp
