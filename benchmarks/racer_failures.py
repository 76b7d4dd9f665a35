"""Where the bundled racer fails: the gate, the turn into it and the leg before it.

    python benchmarks/racer_failures.py [--no-write]

The bundled racer at aggressiveness 1, 0.5 and 0, on the nominal vehicle, on the 100 evaluation
episodes (seeds 1,000,000-1,000,099), each a generated course. For every failed episode the gate
it failed at (the first gate not passed: missed, or its frame or the ground hit on the way), and
for that gate the turn into it: the angle between the normal of the gate before it (for the first
gate, the direction from the start to it) and its own normal, and the length of the leg from the
gate before (or the start) to it. Beside them the same figures over every gate of the 100
courses. Writes docs/agility.md's table.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import write_table  # noqa: E402

from agilequad.evaluation import EVAL_SEED, evaluate, load_pilot  # noqa: E402
from agilequad.evaluation.optimal import course_of  # noqa: E402

AGILITY = Path(__file__).resolve().parents[1] / "docs" / "agility.md"
SHARP_DEG = 40.0


def turns_and_legs(seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Per gate of episode ``seed``'s course: the turn into it (degrees) and the leg before it (m)."""
    gates, start = course_of("random", seed)
    heading = np.arctan2(gates[:, 4], gates[:, 3])
    first = gates[0, :2] - start[:2]
    before = np.concatenate([[np.arctan2(first[1], first[0])], heading[:-1]])
    turn = np.abs(np.degrees((heading - before + np.pi) % (2 * np.pi) - np.pi))
    points = np.vstack([start[None], gates[:, :3]])
    return turn, np.linalg.norm(np.diff(points, axis=0), axis=1)


def failing_gate(course: tuple[np.ndarray, np.ndarray], passed: int) -> tuple[float, float]:
    """The turn into, and the leg before, the first gate not passed (the last, if all were)."""
    turn, leg = course
    k = min(passed, turn.size - 1)
    return float(turn[k]), float(leg[k])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--no-write", action="store_true")
    args = parser.parse_args()
    pilot = load_pilot("racer")
    courses = {seed: turns_and_legs(seed) for seed in range(EVAL_SEED, EVAL_SEED + 100)}
    every_turn = np.concatenate([t for t, _ in courses.values()])
    every_leg = np.concatenate([leg for _, leg in courses.values()])
    lines = [
        "| aggressiveness | success | failed | a gate missed | a frame or the ground hit | "
        f"turn into the failing gate, median | failing gates turning ≥ {SHARP_DEG:g}° | "
        "leg before the failing gate, median |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for dial in (1.0, 0.5, 0.0):
        result = evaluate("slalom", pilot, 100, EVAL_SEED, {**pilot.env_kwargs, "aggressiveness": dial})
        failed = [e for e in result.per_episode if not e["success"]]
        missed = sum(1 for e in failed if e["gates_missed"] > 0)
        turn, leg = np.array([failing_gate(courses[int(e["seed"])], int(e["gates_passed"])) for e in failed]).T
        lines.append(
            f"| {dial:g} | {100 * result.success_rate:.0f} % | {len(failed)} | {missed} | {len(failed) - missed} | "
            f"{np.median(turn):.0f}° | {100 * np.mean(turn >= SHARP_DEG):.0f} % | {np.median(leg):.1f} m |"
        )
        print(lines[-1], flush=True)
    lines.append(
        f"| every gate of the 100 courses ({every_turn.size}) | | | | | {np.median(every_turn):.0f}° | "
        f"{100 * np.mean(every_turn >= SHARP_DEG):.0f} % | {np.median(every_leg):.1f} m |"
    )
    print(lines[-1])
    if not args.no_write:
        write_table(
            "racer-failures", lines, "racer_failures.py", "nominal vehicle; the table holds no timings", (AGILITY,)
        )


if __name__ == "__main__":
    main()
