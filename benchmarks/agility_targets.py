"""The bundled pilots against the agility targets: time at the dial's fast end over the optimum.

    python benchmarks/agility_targets.py [--no-write]

For each of the dive, the slalom (the report's course), the flip and the racer (generated
courses): the bundled pilot at aggressiveness 1 (a pilot without the dial: as it flies), on the
nominal vehicle, 100 evaluation episodes (seeds 1,000,000-1,000,099) for the success rate and
the ratio to the full-dynamics optimum (agilequad.evaluation.agility); for the racer the ratio's
median is over the first 20 of those episodes' courses, each solved. The dive is judged twice:
against the upright optimum its reward asks for, and against the faster rolled-over one, solved
from each of the first 20 episodes' starts. Where a dial pilot succeeds
in fewer than 95 % at 1, the settings below it (0.75, 0.5, ...) follow until one keeps 95 %.
Writes docs/agility.md's table.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import write_table  # noqa: E402

from agilequad.evaluation import EVAL_SEED, evaluate, load_pilot  # noqa: E402
from agilequad.evaluation.agility import agility_row, reference_times  # noqa: E402

AGILITY = Path(__file__).resolve().parents[1] / "docs" / "agility.md"
TARGETS = (  # pilot, task, target ratio, what the ratio is over, episodes for the ratio, upright dive
    ("dive", "dive", 1.3, "time to target, against the upright optimum", 100, True),
    ("dive", "dive", 1.3, "time to target, against the rolled-over optimum (first 20 starts)", 20, False),
    ("slalom", "slalom", 1.3, "course time, the report's course", 100, True),
    ("flip", "flip", 1.1, "time to 360°", 100, True),
    ("racer", "slalom", 1.5, "course time, median over 20 generated courses", 20, True),
)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--no-write", action="store_true")
    args = parser.parse_args()
    lines = [
        "| pilot | measured | dial | success, 100 episodes | time, s | optimum, s | ratio | target | met |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for name, task, target, what, ratio_episodes, upright in TARGETS:
        pilot = load_pilot(name)
        settings = [1.0] if pilot.dial else [None]
        for dial in settings:
            kwargs = dict(pilot.env_kwargs) if dial is None else {**pilot.env_kwargs, "aggressiveness": dial}
            result = evaluate(task, pilot, 100, EVAL_SEED, kwargs)
            head = evaluate(task, pilot, ratio_episodes, EVAL_SEED, kwargs) if ratio_episodes < 100 else result
            row = agility_row(
                task, head, reference_times(task, kwargs, ratio_episodes, EVAL_SEED, upright), dial or 1.0, "nominal"
            )
            lo, hi = result.success_ci95
            met = result.success_rate >= 0.95 and not math.isnan(row.ratio) and row.ratio <= target
            lines.append(
                f"| {name} | {what} | {'none (no dial)' if dial is None else f'{dial:g}'} | "
                f"{100 * result.success_rate:.0f} % [{100 * lo:.0f}-{100 * hi:.0f}] | {row.time_s:.2f} | "
                f"{row.optimum_s:.2f} | {row.ratio:.2f}× | ≤ {target}× | {'yes' if met else 'no'} |"
            )
            print(lines[-1], flush=True)
            if dial is not None and result.success_rate < 0.95 and dial > 0.25:
                settings.append(dial - 0.25)  # below 95 %: the fastest setting that keeps it is the one to quote
    if not args.no_write:
        write_table("targets", lines, "agility_targets.py", "nominal vehicle; the table holds no timings", (AGILITY,))


if __name__ == "__main__":
    main()
