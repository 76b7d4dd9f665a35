"""What the report's reward tables pay for simple scripted behaviours, term by term.

    python benchmarks/report_reward_analysis.py [--no-write]

Each scenario flies one drone with scripted thrusts (no learning) and sums the named reward
terms from the env, under the report's variant and ours ("roll" for the plain flip). It shows
where the report's table makes a behaviour that is not the manoeuvre worth at least as much as
the manoeuvre. Writes the tables into docs/notebook/results.md.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import git_rev  # noqa: E402

from agilequad.dynamics import euler_to_quaternion  # noqa: E402
from agilequad.envs import make_batch  # noqa: E402
from agilequad.files import write_section  # noqa: E402

RESULTS = Path(__file__).resolve().parents[1] / "docs" / "notebook" / "results.md"
HOVER = 0.5 * 9.81 / 4


def fly(task, variant, setup, thrust_fn, steps=None, **kwargs):
    sim = make_batch(task, 1, reward_variant=variant, **kwargs)
    sim.seed([0])
    sim.reset()
    setup(sim)
    sums = dict.fromkeys(sim.task.active_terms, 0.0)
    n = 0
    while True:
        sim.step(thrust_fn(sim, n)[None])
        n += 1
        for k, v in sim.task.named_terms(sim.terms[0]).items():
            sums[k] += v
        if sim.terminated[0] or sim.truncated[0] or (steps and n >= steps):
            break
    return n, sum(sums.values()), sums, bool(sim.success[0])


def flip_hold_short(sim):
    """Rolled 359° and holding there: level but for the last degree, at 2 m."""
    sim.states[0] = 0.0
    sim.states[0, 2] = 2.0
    sim.states[0, 6:10] = euler_to_quaternion(np.array([math.radians(-1.0), 0.0, 0.0]))
    sim.task_state[0, 0] = math.radians(359.0)  # phi_cum
    sim.task_state[0, 1] = math.radians(-1.0)  # previous roll


def flip_finish(sim):
    """Rolled 359° and turning on at 1 rad/s: passes 360° on the next step."""
    flip_hold_short(sim)
    sim.states[0, 10] = 1.0


def level_hover(sim):
    sim.states[0, 3:6] = 0.0
    sim.states[0, 6:10] = (1.0, 0.0, 0.0, 0.0)
    sim.states[0, 10:13] = 0.0


def hover_thrust(sim, n):
    return np.full(4, HOVER / math.cos(math.radians(1.0)))


SCENARIOS = [
    ("flip", "hold at 359° for the whole episode", flip_hold_short, hover_thrust, {}),
    ("flip", "finish the roll (terminates on success)", flip_finish, hover_thrust, {}),
    ("dive", "cut the motors and fall (crash)", level_hover, lambda s, n: np.zeros(4), {}),
    ("dive", "hover where it starts until the time limit", level_hover, lambda s, n: np.full(4, HOVER), {}),
    ("slalom", "fly into the ground at once (crash)", level_hover, lambda s, n: np.zeros(4), {}),
    ("slalom", "hover at the start until the time limit", level_hover, lambda s, n: np.full(4, HOVER), {}),
]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--no-write", action="store_true")
    args = parser.parse_args()
    lines = [
        "| task | scripted behaviour | variant | steps | return | largest terms |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for task, name, setup, thrust, kw in SCENARIOS:
        ours = "roll" if task == "flip" else "default"  # the plain flip's fix; "default" is the recovering flip's
        for variant in ("report", ours):
            n, total, sums, _ = fly(task, variant, setup, thrust, **kw)
            top = sorted(sums.items(), key=lambda kv: -abs(kv[1]))[:3]
            terms = ", ".join(f"{k} {v:+.0f}" for k, v in top)
            lines.append(f"| {task} | {name} | {variant} | {n} | {total:+.0f} | {terms} |")
            print(lines[-1])
    body = "\n".join(
        [
            *lines,
            "",
            f"Reproduce: `.venv/bin/python benchmarks/report_reward_analysis.py` (commit {git_rev()}).",
        ]
    )
    if args.no_write:
        return
    write_section(RESULTS, "scripted", body)


if __name__ == "__main__":
    main()
