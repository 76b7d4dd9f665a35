"""Course times of the bundled slalom pilots against a point mass with the same thrust, into docs/slalom.md.

    python scripts/course_times.py [--episodes 100] [--random 10] [--no-write]

Per course (the report's, the hand-made ones in docs/courses, and the first generated courses of
the evaluation seeds): each pilot's success and mean course time over the episodes, the point
mass's time-optimal flight (thrust-to-weight 3, agilequad.evaluation.lower_bound.time_optimal)
and the proven distance bound.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from agilequad.envs import make_batch
from agilequad.evaluation import EVAL_SEED, Pilot, evaluate
from agilequad.evaluation.lower_bound import distance_bound, path_length, time_optimal
from agilequad.files import write_section
from agilequad.pilots import pilot_path

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "slalom.md"
PILOTS = ("racer", "slalom")
HAND_MADE = ("mirrored", "straight", "zigzag-10m", "turn-90")


def course_of(course, seed: int = EVAL_SEED):
    """(gates (n, 8), start) as the env draws them for episode ``seed``."""
    sim = make_batch("slalom", 1, **({} if course is None else {"course": course}))
    sim.seed([seed])
    sim.reset()
    n = int(sim.episode["n_gates"][0])
    return sim.episode["gates"][0][:n].copy(), sim.states[0, :3].copy()


def fly(name: str, course, episodes: int, seed: int = EVAL_SEED) -> tuple[float, float]:
    pilot = Pilot.load(pilot_path(name), expect_task="slalom")
    result = evaluate("slalom", pilot, episodes, seed, {**pilot.env_kwargs, "course": course})
    times = [e["course_time_s"] for e in result.per_episode if e["success"]]
    return result.success_rate, float(np.mean(times)) if times else float("nan")


def section(episodes: int, n_random: int) -> str:
    rows = [("the report's", None, episodes, EVAL_SEED)]
    rows += [(f"`{c}.yaml`", str(ROOT / "docs" / "courses" / f"{c}.yaml"), episodes, EVAL_SEED) for c in HAND_MADE]
    rows += [(f"generated, seed {EVAL_SEED + k}", "random", 1, EVAL_SEED + k) for k in range(n_random)]
    out = [
        "| course | gates | shortest path [m] | racer | single-course pilot | point mass, time-optimal [s] | distance bound [s] |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for label, course, n_episodes, seed in rows:
        gates, start = course_of(course, seed)
        cells = []
        for name in PILOTS:
            rate, time = fly(name, course, n_episodes, seed)
            cells.append(f"{time:.2f} s ({100 * rate:.0f} %)" if rate > 0 else f"– ({100 * rate:.0f} %)")
        best = time_optimal(gates, start)
        optimal = f"{best['time_s']:.2f}" + ("" if best["feasible"] else " (not feasible)")
        out.append(f"| {label} | {len(gates)} | {path_length(gates, start):.1f} | {cells[0]} | {cells[1]} | "
                   f"{optimal} | {distance_bound(gates, start):.2f} |")  # fmt: skip
    return "\n".join(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--episodes", type=int, default=100, help="episodes per fixed course")
    parser.add_argument("--random", type=int, default=10, help="generated courses (one episode each)")
    parser.add_argument("--no-write", action="store_true", help="print the table only")
    args = parser.parse_args()
    table = section(args.episodes, args.random)
    print(table)
    if not args.no_write:
        write_section(PAGE, "course-times", table, append=False)


if __name__ == "__main__":
    main()
