"""What the ctbr action mode's on-board rate loop costs: env-steps per second of the dive.

    python benchmarks/ctbr_throughput.py [--seconds 2]

Per-motor thrusts at 20 Hz (the default) against ctbr at 50 Hz (the rate loop at 500 Hz: ten
physics substeps per step), on the ideal vehicle and under ``realism="realistic"``; a single
batched simulation of N = 1 and N = 4096 drones with random actions (autoreset on), as
benchmarks/sim_throughput.py measures. Also in seconds of flight simulated per second. Prints a
markdown table.
"""

from __future__ import annotations

import argparse
import platform
import time

import numpy as np

from agilequad.envs import make_batch

CASES = (
    ("thrust, 20 Hz", {}),
    ("ctbr, 50 Hz (rate loop 500 Hz)", {"action_mode": "ctbr", "control_rate_hz": 50}),
    ("thrust, 20 Hz, realistic", {"realism": "realistic"}),
    ("ctbr, 50 Hz, realistic", {"action_mode": "ctbr", "control_rate_hz": 50, "realism": "realistic"}),
)


def steps_per_second(n: int, kwargs: dict, seconds: float) -> float:
    sim = make_batch("dive", n, **kwargs)
    sim.seed(range(n))
    sim.reset()
    rng = np.random.default_rng(0)
    low, high = sim.action_low, sim.action_high
    actions = [rng.uniform(low, high, (n, 4)) for _ in range(16)]
    steps, t0, k = 0, time.perf_counter(), 0
    while time.perf_counter() - t0 < seconds or steps < 3:
        sim.step(actions[k % 16])
        done = np.flatnonzero(sim.terminated | sim.truncated)
        if done.size:
            sim.reset(done)
        steps += 1
        k += 1
    return steps * n / (time.perf_counter() - t0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=2.0)
    args = parser.parse_args()
    print("| mode | N = 1: env-steps/s | flight s/s | N = 4096: env-steps/s | flight s/s |")
    print("| --- | --- | --- | --- | --- |")
    for label, kwargs in CASES:
        dt = 1.0 / kwargs.get("control_rate_hz", 20)
        for n in (1, 4096):
            steps_per_second(n, kwargs, 0.2)  # compile and warm up
        one, many = (steps_per_second(n, kwargs, args.seconds) for n in (1, 4096))
        print(f"| {label} | {one:,.0f} | {one * dt:,.0f} | {many:,.0f} | {many * dt:,.0f} |", flush=True)
    print(f"\nMachine: {platform.machine()}, {platform.python_version()}; measured with nothing else running.")


if __name__ == "__main__":
    main()
