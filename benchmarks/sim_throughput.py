"""Full env steps per second: dynamics, observation, reward, termination and autoreset.

    python benchmarks/sim_throughput.py [--seconds 2] [--no-write]

Measures the single Gymnasium env (``gym.make``, with Gymnasium's default wrappers) and the
native batched ``VectorEnv`` at N = 1, 64, 1024 and 4096 for each task, with uniformly random
thrusts (so drones crash and autoreset often), and writes the table into docs/benchmarks.md.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import git_rev, machine, write_section  # noqa: E402

import agilequad  # noqa: E402,F401
from agilequad.envs import QuadRotorVectorEnv  # noqa: E402
from agilequad.tasks import TASKS, env_id  # noqa: E402

BATCH_SIZES = (1, 64, 1024, 4096)
LOG = Path(__file__).resolve().parents[1] / "docs" / "sim_throughput.json"


def timed(step, seconds: float) -> float:
    """Call ``step()`` (which returns how many env-steps it did) for about ``seconds``; steps/s."""
    for _ in range(3):
        step()  # warm-up and JIT
    n, t0 = 0, time.perf_counter()
    while (elapsed := time.perf_counter() - t0) < seconds:
        n += step()
    return n / elapsed


def single_env_stepper(env_id: str, realism: str = "none"):
    """A function doing 256 single-env steps (resetting at episode ends); returns 256."""
    env = gym.make(env_id, realism=realism)
    env.reset(seed=0)
    actions = np.random.default_rng(0).uniform(0, env.action_space.high, (4096, 4)).astype(np.float32)
    k = 0

    def step():
        nonlocal k
        for _ in range(256):
            _, _, term, trunc, _ = env.step(actions[k & 4095])
            k += 1
            if term or trunc:
                env.reset()
        return 256

    return step


def batched_stepper(task: str, n: int, realism: str = "none"):
    """A function doing one step of N batched drones (masked autoreset); returns N."""
    venv = QuadRotorVectorEnv(task, n, realism=realism)
    venv.reset(seed=0)
    actions = np.random.default_rng(0).uniform(0, venv.sim.max_thrust, (8, n, 4)).astype(np.float32)
    k = 0

    def step():
        nonlocal k
        venv.step(actions[k & 7])
        k += 1
        return n

    return step


def paired(ideal, real, seconds: float, reps: int) -> tuple[float, float, float, float]:
    """Rates of two steppers measured in turn, ``reps`` times each for ``seconds`` (this VM's speed
    drifts by tens of per cent within a minute): median ideal and realistic rates, and the lowest and
    highest ratio of a pair measured back to back."""
    pairs = [(timed(ideal, seconds), timed(real, seconds)) for _ in range(reps)]
    a, b = (float(np.median(x)) for x in zip(*pairs))
    ratios = [r / i for i, r in pairs]
    return a, b, min(ratios), max(ratios)


def busy_core():
    """Another process that keeps one core busy (a spinning Python loop); kill it when done."""
    import subprocess

    return subprocess.Popen([sys.executable, "-c", "while True: pass"])


THREAD_MODES = (("1 thread", "serial"), ("2 threads", "threaded"), ("as shipped (timed choice)", None))


def thread_rows(seconds: float, reps: int = 5) -> list[str]:
    """N = 4096 per task: always one thread, always two, and the shipped timed choice, on a quiet
    machine and with one core busy; the medians of ``reps`` rounds of the three in turn."""
    from agilequad import kernels

    n = BATCH_SIZES[-1]
    head = [f"{label}, {state}" for state in ("quiet", "one core busy") for label, _ in THREAD_MODES]
    rows = ["| task | " + " | ".join(head) + " |", "|" + " --- |" * (1 + len(head))]
    for task in TASKS:
        cells = []
        for busy in (False, True):
            other = busy_core() if busy else None
            try:
                time.sleep(0.5 if busy else 0.0)
                rates = {label: [] for label, _ in THREAD_MODES}
                for _ in range(reps):  # the modes in turn, as the VM's speed drifts
                    for label, mode in THREAD_MODES:
                        kernels.force(mode)
                        rates[label].append(timed(batched_stepper(task, n), seconds / reps))
                cells += [float(np.median(rates[label])) for label, _ in THREAD_MODES]
            finally:
                kernels.force(None)
                if other is not None:
                    other.kill()
                    other.wait()
        rows.append(f"| {task} | " + " | ".join(f"{c:,.0f}" for c in cells) + " |")
        print(rows[-1], flush=True)
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=2.0, help="measuring time per cell")
    parser.add_argument("--reps", type=int, default=5, help="ideal/realistic pairs per realism cell")
    parser.add_argument("--no-write", action="store_true", help="print only; do not update docs/benchmarks.md")
    args = parser.parse_args()

    header = "| task | single env (gym.make) | " + " | ".join(f"batched N={n}" for n in BATCH_SIZES) + " |"
    rows = [header, "|" + " --- |" * (2 + len(BATCH_SIZES))]
    real_rows = ["| task | single env: ideal / realistic | ratio (pairs) | batched N=4096: ideal / realistic | ratio (pairs) |",
                 "| --- | --- | --- | --- | --- |"]  # fmt: skip
    n = BATCH_SIZES[-1]
    singles, largest = [], []
    for task in TASKS:
        single = timed(single_env_stepper(env_id(task)), args.seconds)
        cells = [timed(batched_stepper(task, n), args.seconds) for n in BATCH_SIZES]
        singles.append(single)
        largest.append(cells[-1])
        rows.append(f"| {task} | {single:,.0f} | " + " | ".join(f"{c:,.0f}" for c in cells) + " |")
        print(rows[-1], flush=True)
    for task in TASKS:
        cells = []
        for make in (lambda r, t=task: single_env_stepper(env_id(t), r), lambda r, t=task: batched_stepper(t, n, r)):
            ideal, real, lo, hi = paired(make("none"), make("realistic"), args.seconds / 4, args.reps)
            cells.append(f"{ideal:,.0f} / {real:,.0f} | {real / ideal:.0%} ({lo:.0%}-{hi:.0%})")
        real_rows.append(f"| {task} | {cells[0]} | {cells[1]} |")
        print(real_rows[-1], flush=True)
    busy_rows = thread_rows(2 * args.seconds)
    body = "\n".join(
        [
            "## Simulator throughput (env-steps/s)",
            "",
            "Full env steps: RK4 dynamics (default, one substep), observation, reward terms, termination,",
            "truncation and masked autoreset, uniformly random thrusts. Targets: single env >= 20,000/s,",
            "batched >= 1,000,000/s at N = 4096.",
            "",
            *rows,
            "",
            'With `realism="realistic"` (vehicle spread, motor lag and latency solved exactly in time in one RK4',
            "step per control step, gusts, sensor noise; target: at least 70 % of the ideal vehicle's rate; nothing else running).",
            f"Ideal and realistic measured in turn, {args.reps} pairs of {args.seconds / 4:g} s per cell: the medians, their ratio,",
            "and in brackets the lowest and highest ratio of one pair (this VM's speed drifts by tens of per cent):",
            "",
            *real_rows,
            "",
            "Threads at N = 4096 (env-steps/s): the threaded kernels forced to one thread, forced to two, and as shipped",
            "(each kernel times both copies and runs the faster, agilequad/kernels.py), on a quiet machine and with one",
            "of the two cores kept busy by another process (a spinning Python loop); the medians of 5 rounds of",
            f"{2 * args.seconds / 5:.2g} s per mode, the three in turn. Target: with one core busy, as shipped never below one thread.",
            "",
            *busy_rows,
            "",
            f"Machine: {machine()}. Commit {git_rev()}.",
            "Reproduce: `.venv/bin/python benchmarks/sim_throughput.py`",
        ]
    )
    print("\n".join(rows))
    if not args.no_write:
        write_section("sim-throughput", body)
        # the README's sentence is written from this file by scripts/doc_figures.py
        record = {"single": dict(zip(TASKS, singles)), f"batched_{n}": dict(zip(TASKS, largest)),
                  "date": time.strftime("%Y-%m-%d"), "machine": machine(), "commit": git_rev()}  # fmt: skip
        LOG.write_text(json.dumps(record, indent=1) + "\n")


if __name__ == "__main__":
    main()
