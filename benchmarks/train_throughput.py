"""PPO training throughput (env-steps/s) of the `report` and `default` profiles on each task.

    python benchmarks/train_throughput.py [--steps 200000] [--report-steps 50000] [--no-write]

Runs `agilequad.training.train.train` (the code behind `agilequad train`) on a fixed budget
with evaluations switched off, and reads the steps/s it logs. The report profile (one env,
batch 64) is slow by design, so it gets a smaller budget by default. Writes a table into
docs/benchmarks.md. Target: default profile >= 30,000 env-steps/s on this 2-core machine.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import git_rev, machine, write_section  # noqa: E402

from agilequad.tasks import TASKS  # noqa: E402
from agilequad.training.train import train  # noqa: E402


def measure(task: str, profile: str, steps: int) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        run = train(
            task, profile, overrides={"n_timesteps": steps, "eval_freq": 10**9, "checkpoint_freq": 10**9},
            seed=0, out=Path(tmp) / "run", progress=False,
        )  # fmt: skip
        return json.loads((run / "timing.json").read_text())[-1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=200_000, help="budget of the default profile")
    parser.add_argument("--report-steps", type=int, default=50_000, help="budget of the report profile")
    parser.add_argument("--tasks", nargs="+", default=list(TASKS))
    parser.add_argument("--no-write", action="store_true")
    args = parser.parse_args()
    rows = ["| task | profile | env-steps | wall time [s] | env-steps/s |", "| --- | --- | --- | --- | --- |"]
    for task in args.tasks:
        for profile, steps in (("default", args.steps), ("report", args.report_steps)):
            t = measure(task, profile, steps)
            rows.append(
                f"| {task} | {profile} | {t['env_steps']:,} | {t['wall_seconds']:.1f} | {t['steps_per_second']:,.0f} |"
            )
            print(rows[-1], flush=True)
    body = "\n".join(
        [
            "## PPO training throughput",
            "",
            "SB3 PPO through `agilequad train`'s code path (rollouts, updates, TensorBoard logging,",
            "checkpoint at the end), evaluations off. `default`: 256 batched drones, n_steps 64, batch 4096,",
            "5 epochs, 128x128 MLP; `report`: one env, n_steps 2048, batch 64, 10 epochs, 64x64 MLP.",
            "Target: default >= 30,000 env-steps/s.",
            "",
            *rows,
            "",
            f"Machine: {machine()}. Commit {git_rev()}.",
            f"Reproduce: `.venv/bin/python benchmarks/train_throughput.py --steps {args.steps} "
            f"--report-steps {args.report_steps}`",
        ]
    )
    if not args.no_write:
        write_section("train-throughput", body)


if __name__ == "__main__":
    main()
