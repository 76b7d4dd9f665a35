"""How fast this machine runs the matrix product PPO's update is made of, right now.

    python benchmarks/machine_speed.py [--reps 2000] [--rounds 3]

The update of the default profiles is mostly products of a 2,048-sample minibatch with the
128 x 128 hidden layers (docs/benchmarks.md, "Where PPO training time goes"). This times that
product, ``(2048 x 128) @ (128 x 128)`` in float32, with PyTorch at 1 and 2 threads and with
numpy (its own BLAS) at 2 threads, the three taking turns for ``--rounds`` rounds, and prints
GFLOP/s. The VM this project is measured on changes speed from hour to hour (docs/benchmarks.md);
a time quoted in the docs comes with this reading. Run it with nothing else running (check ``top``).
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine  # noqa: E402

ROWS, WIDTH = 2048, 128


def _child(library: str, threads: int, reps: int) -> None:
    """Time one library at one thread count (in its own process, so the thread pools are fresh)."""
    import numpy as np
    import torch

    torch.set_num_threads(threads)
    rng = np.random.default_rng(0)
    a = rng.standard_normal((ROWS, WIDTH), dtype=np.float32)
    b = rng.standard_normal((WIDTH, WIDTH), dtype=np.float32)
    if library == "torch":
        a, b = torch.from_numpy(a), torch.from_numpy(b)
    for _ in range(50):
        a @ b
    start = time.perf_counter()
    for _ in range(reps):
        a @ b
    seconds = time.perf_counter() - start
    print(2.0 * ROWS * WIDTH * WIDTH * reps / seconds / 1e9)


def _measure(library: str, threads: int, reps: int) -> float:
    env = dict(
        os.environ, OMP_NUM_THREADS=str(threads), OPENBLAS_NUM_THREADS=str(threads), MKL_NUM_THREADS=str(threads)
    )
    out = subprocess.run(
        [sys.executable, __file__, "--child", library, str(threads), str(reps)],
        capture_output=True,
        text=True,
        env=env,
        check=True,
    )
    return float(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reps", type=int, default=2000, help="products per timing")
    parser.add_argument("--rounds", type=int, default=3, help="rounds of the three variants, taking turns")
    parser.add_argument("--child", nargs=3, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        _child(args.child[0], int(args.child[1]), int(args.child[2]))
        return
    if args.reps < 1 or args.rounds < 1:
        parser.error("--reps and --rounds must be at least 1")
    variants = [("torch", 2), ("torch", 1), ("numpy", 2)]
    readings: dict[tuple[str, int], list[float]] = {v: [] for v in variants}
    for _ in range(args.rounds):
        for variant in variants:
            readings[variant].append(_measure(*variant, args.reps))
    print(machine())
    print(f"({ROWS} x {WIDTH}) @ ({WIDTH} x {WIDTH}) float32, {args.reps} products per timing, {args.rounds} rounds")
    for (library, threads), values in readings.items():
        joined = ", ".join(f"{v:.0f}" for v in values)
        print(
            f"{library:6s} {threads} thread{'s' if threads > 1 else ' '}: median {statistics.median(values):5.0f} GFLOP/s ({joined})"
        )


if __name__ == "__main__":
    main()
