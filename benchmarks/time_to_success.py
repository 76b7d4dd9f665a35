"""Time to skill: wall-clock time and env-steps until evaluation success first reaches 95 %.

    python benchmarks/time_to_success.py TASK [--seeds 0 1 2] [--budget 20000000] [--threads 1] [--no-write]

Trains from scratch with the default profile (as `agilequad train TASK --stop-at-success 0.95`),
evaluating every `eval_freq` env-steps on 100 episodes (seeds disjoint from training and from
the final evaluation) and stops at the first evaluation with success >= 95 %. Wall time includes
those evaluations. Writes one row per seed into docs/benchmarks.md.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import DOCS, git_rev, machine, write_section  # noqa: E402

from agilequad.tasks import TASKS  # noqa: E402
from agilequad.training.train import train  # noqa: E402


def run(task: str, seed: int, budget: int, threshold: float) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        out = train(task, "default", {"n_timesteps": budget}, seed=seed, out=Path(tmp) / "run", progress=False,
                    stop_at_success=threshold)  # fmt: skip
        history = json.loads((out / "eval_history.json").read_text())
        final = json.loads((out / "eval.json").read_text())
    hit = next((h for h in history if h["success_rate"] >= threshold), None)
    return {
        "task": task,
        "seed": seed,
        "reached": hit is not None,
        "timesteps": hit["timesteps"] if hit else history[-1]["timesteps"],
        "wall_seconds": hit["wall_seconds"] if hit else history[-1]["wall_seconds"],
        "final_success": final["success_rate"],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("task", choices=list(TASKS))
    parser.add_argument("--rewrite", action="store_true", help="only re-render docs from docs/time_to_success.json")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--budget", type=int, default=20_000_000, help="give up after this many env-steps")
    parser.add_argument("--threshold", type=float, default=0.95)
    parser.add_argument("--threads", type=int, help="torch threads (e.g. 1 when two benchmarks share 2 cores)")
    parser.add_argument("--note", default="", help="free text for each row, e.g. what else ran on the machine")
    parser.add_argument("--no-write", action="store_true")
    args = parser.parse_args()
    if args.threads:
        import torch

        torch.set_num_threads(args.threads)
    log = DOCS.parent / "time_to_success.json"
    if not args.rewrite:
        results = []
        for seed in args.seeds:
            r = run(args.task, seed, args.budget, args.threshold)
            if args.note:
                r["note"] = args.note
            results.append(r)
            print(json.dumps(r), flush=True)
    previous = json.loads(log.read_text()) if log.exists() else {}  # read late: other runs may have written
    if not args.rewrite:
        entry = previous.setdefault(args.task, {"results": []})
        done = {r["seed"] for r in results}
        entry["results"] = [r for r in entry["results"] if r["seed"] not in done] + results
        entry.update({"machine": machine(), "commit": git_rev(), "threshold": args.threshold})
        if args.no_write:
            return
        log.write_text(json.dumps(previous, indent=1))
    rows = [
        "| task | seed | reached 95 % | env-steps | wall time | success on fresh seeds | note |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for task, entry in previous.items():
        for r in sorted(entry["results"], key=lambda r: r["seed"]):
            reached = "yes" if r["reached"] else "no"
            rows.append(f"| {task} | {r['seed']} | {reached} | {r['timesteps']:,} | {r['wall_seconds'] / 60:.1f} min | "
                        f"{100 * r['final_success']:.0f} % | {r.get('note', '')} |")  # fmt: skip
    summary = []
    for task, entry in previous.items():
        hits = [r for r in entry["results"] if r["reached"]]
        if hits:
            minutes = sorted(r["wall_seconds"] / 60 for r in hits)
            steps = sorted(r["timesteps"] / 1e6 for r in hits)
            summary.append(f"- **{task}**: {len(hits)} of {len(entry['results'])} seeds reached 95 %, at "
                           f"{steps[0]:.1f}-{steps[-1]:.1f} M env-steps, {minutes[0]:.1f}-{minutes[-1]:.1f} min "
                           f"(median {minutes[len(minutes) // 2]:.1f} min)")  # fmt: skip
        else:
            summary.append(f"- **{task}**: 0 of {len(entry['results'])} seeds reached 95 %")
    body = "\n".join(
        [
            "## Time to skill",
            "",
            "Default profile from scratch until an evaluation on 100 episodes first reaches 95 % success",
            "(evaluations every 250 k env-steps, included in the wall time). Target: <= 10 minutes per task.",
            "The last column is the final evaluation of that model on 100 fresh seeds.",
            "",
            *rows,
            "",
            *summary,
            "",
            "Wall times are of runs that shared the 2 cores with other work (see each note). With one",
            "training per core (`--threads 1`) each ran at 28-34 k env-steps/s, close to a training alone",
            "(PPO throughput below).",
            "",
            f"Machine: {machine()}. Commit {git_rev()}.",
            "Reproduce: `.venv/bin/python benchmarks/time_to_success.py TASK --seeds 0`",
        ]
    )
    write_section("time-to-success", body)


if __name__ == "__main__":
    main()
