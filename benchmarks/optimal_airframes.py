"""Each airframe's time-optimal hover, flip, dive and slalom: what each preset can physically do.

    python benchmarks/optimal_airframes.py [--no-write]

Solves, per preset of docs/vehicles.md, what ``agilequad optimal TASK --vehicle NAME`` solves: its
rigid body, thrust limit, gyro limit and motor lag, with the task's start and success set (the
hover from evaluation seed 1,000,000's start, the flip level at 360°, the dive from rest at 20 m,
the report's course scaled to the airframe). Writes the table into docs/vehicles.md.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine, write_table  # noqa: E402

from agilequad.cli.agility import solve_task  # noqa: E402
from agilequad.dynamics.vehicles import VEHICLES  # noqa: E402

VEHICLES_PAGE = Path(__file__).resolve().parents[1] / "docs" / "vehicles.md"
TASKS = ("hover", "flip", "dive", "slalom")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--no-write", action="store_true")
    parser.add_argument("--note", default="nothing else running", help="what else ran meanwhile")
    args = parser.parse_args()
    rows = []
    for name, frame in VEHICLES.items():
        cells = []
        for task in TASKS:
            start = time.perf_counter()
            s = solve_task(task, None, None, name)
            wall = time.perf_counter() - start
            ok = "" if s.success else f", {s.status}"
            if task == "dive":  # both local optima: upright, and rolled over (the faster)
                cells.append(f"{s.details['upright_s']:.3f} s upright, {s.details['inverted_s']:.3f} s rolled over "
                             f"({wall:.1f} s{ok})")  # fmt: skip
            else:
                cells.append(f"{s.time_s:.3f} s ({wall:.1f} s{ok})")
            print(f"{name} {task}: {s.time_s:.3f} s, {s.status}, {wall:.1f} s", flush=True)
        lag = f"{1000 * min(frame.motor_lag()):.0f} ms"
        rows.append(f"| `{name}` | {frame.thrust_to_weight:.2f} | {lag} | " + " | ".join(cells) + " |")
    lines = [
        "| airframe | thrust-to-weight | motor lag | hover into the box | flip, level at 360° | dive, 20 m into the "
        "zone | the report's course, scaled |",
        "| --- | --- | --- | --- | --- | --- | --- |",
        *rows,
        "",
        "Each cell: the minimum time (the solve's wall time; the IPOPT status where it did not converge).",
    ]
    if not args.no_write:
        write_table("optimal-airframes", lines, "optimal_airframes.py", f"{machine()}; {args.note}", (VEHICLES_PAGE,))


if __name__ == "__main__":
    main()
