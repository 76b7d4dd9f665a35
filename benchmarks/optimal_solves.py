"""Time-optimal references: each task's minimum time, and how long IPOPT takes to find it.

    python benchmarks/optimal_solves.py [--courses 20] [--no-write]

Solves (agilequad.evaluation.optimal, one process, one after another): the hover from evaluation
seed 1,000,000's start; the flip (level at 360°, and still spinning); the dive from rest at 20 m
(and to rest, against the 1-D closed form); the report's course (point mass and full dynamics);
the first ``--courses`` random courses of the evaluation seeds. Writes the table into
docs/agility.md and docs/benchmarks.md.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import DOCS, machine, write_table  # noqa: E402

from agilequad.envs import make_batch  # noqa: E402
from agilequad.evaluation import optimal  # noqa: E402
from agilequad.evaluation.evaluate import EVAL_SEED  # noqa: E402

AGILITY = Path(__file__).resolve().parents[1] / "docs" / "agility.md"


def timed(fn, *args, **kwargs):
    start = time.perf_counter()
    out = fn(*args, **kwargs)
    return out, time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--courses", type=int, default=20)
    parser.add_argument("--no-write", action="store_true")
    parser.add_argument("--note", default="nothing else running", help="what else ran meanwhile")
    args = parser.parse_args()
    rows = []

    def add(what, solution, wall, note=""):
        rows.append(f"| {what} | {solution.time_s:.3f} s | {note} | {solution.status} | {solution.iterations} "
                    f"| {solution.solve_s:.1f} s | {wall:.1f} s |")  # fmt: skip
        print(rows[-1], flush=True)

    sim = make_batch("hover", 1)
    sim.seed([EVAL_SEED])
    sim.reset()
    s, wall = timed(optimal.solve_hover, sim.states[0].copy(), sim.episode["setpoint"][0])
    add("hover, seed 1,000,000's start, into the tolerance box", s, wall,
        f"start {np.linalg.norm(sim.states[0, :3] - sim.episode['setpoint'][0]):.2f} m away")  # fmt: skip
    s, wall = timed(optimal.solve_flip)
    add("flip: 360°, level within the recovery tolerances", s, wall, f"360° at {s.details['turn_360_s']:.3f} s")
    s, wall = timed(optimal.solve_flip, may_spin=True)
    add("flip: 360°, still spinning", s, wall)
    s, wall = timed(optimal.solve_dive, inverted=False)
    add("dive from rest at 20 m into the success set, upright", s, wall,
        f"1-D closed form {s.details['closed_form_into_set_s']:.3f} s")  # fmt: skip
    s, wall = timed(optimal.solve_dive, inverted=True)
    add("dive from rest at 20 m into the success set, rolled over", s, wall,
        f"max tilt {np.degrees(np.arccos(np.clip(1 - 2 * (s.states[:, 7:9] ** 2).sum(axis=1), -1, 1))).max():.0f}°")  # fmt: skip
    s, wall = timed(optimal.solve_dive, zone_half_height_m=1e-4, max_vertical_speed_mps=1e-4, zone_radius_m=1e-3,
                    inverted=False)  # fmt: skip
    add(
        "dive from rest at 20 m to rest at 1 m, upright", s, wall, f"1-D closed form {optimal.descent_time(19.0):.3f} s"
    )
    gates, start = optimal.course_of(None)
    pm, wall = timed(optimal.solve_point_mass, gates, start, margin_m=optimal.drone_radius_m(optimal.VehicleParams()))
    rows.append(f"| the report's course, point mass (openings less 0.18 m) | {pm['time_s']:.3f} s | | {pm['status']} "
                f"| | | {wall:.1f} s |")  # fmt: skip
    s, wall = timed(optimal.solve_course, gates, start)
    add("the report's course, full dynamics", s, wall, f"point mass {s.details['point_mass_s']:.3f} s")
    times, walls, ratios, ok = [], [], [], 0
    for i in range(args.courses):
        g, st = optimal.course_of("random", EVAL_SEED + i)
        s, wall = timed(optimal.solve_course, g, st)
        ok += s.success
        times.append(s.time_s)
        walls.append(wall)
        ratios.append(s.time_s / s.details["point_mass_s"])
    rows.append(f"| {args.courses} random courses (seeds 1,000,000-{EVAL_SEED + args.courses - 1:,}), full dynamics "
                f"| median {np.median(times):.3f} s ({min(times):.2f}-{max(times):.2f}) "
                f"| {np.median(ratios):.3f}× the point mass (median) | {ok}/{args.courses} Solve_Succeeded | "
                f"| | median {np.median(walls):.1f} s |")  # fmt: skip
    print(rows[-1])
    lines = [
        "| manoeuvre | minimum time | beside | IPOPT status | iterations | IPOPT time | wall time |",
        "| --- | --- | --- | --- | --- | --- | --- |",
        *rows,
        "",
        "Wall time includes building the program; the course's includes its point-mass start.",
    ]
    if not args.no_write:
        write_table("optimal", lines, "optimal_solves.py", f"{machine()}; {args.note}", (AGILITY, DOCS))


if __name__ == "__main__":
    main()
