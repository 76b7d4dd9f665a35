"""Time to skill: how many seeds of a task's default profile reach 95 % success, and how fast.

    python benchmarks/time_to_success.py TASK [--seeds 0-7] [--algo ppo|sac|td3] [--timesteps N] [--out DIR]
        [--note TEXT] [--no-write]
    python benchmarks/time_to_success.py --rewrite

Runs ``agilequad sweep TASK --seeds 0-7 --stop-at-success 0.95`` (Ray Tune, one CPU and one torch
thread per trial, so two trials at a time on 2 cores; a sweep folder run with ``--cpus-per-trial 2``,
one trial at a time, is read the same way): every seed trains from scratch with the
default profile until an evaluation during training (100 episodes of the ideal vehicle, every
``eval_freq`` env-steps, seeds disjoint from training and from the final evaluation) first reaches
95 %, or the profile's budget runs out. Wall-clock counts from the start of the trial, evaluations
included. A sweep folder that already exists is finished (``--resume``) and read, not run again.

Writes per task: seeds that reached 95 %, median and worst env-steps and wall-clock against the
targets, a row per seed, and a plot of success over wall-clock for every seed
(docs/img/time-to-success.png); the numbers are kept in docs/time_to_success.json.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import DOCS, git_rev, machine, write_section  # noqa: E402

from agilequad.tasks import TASKS  # noqa: E402
from agilequad.training.sweep import PLAN, parse_seeds, run_sweep  # noqa: E402

BAR = 0.95
TARGETS_S = {"hover": (30, 300)}  # task -> (median, worst) seconds to 95 %: the hover's median 30 s
DEFAULT_TARGET_S = (120, 300)
LOG = DOCS.parent / "time_to_success.json"
PLOT = DOCS.parent / "img" / "time-to-success.png"


def collect(task: str, seeds: str, out: Path, note: str, algo: str = "ppo", timesteps: int | None = None) -> dict:
    """Run (or finish) the sweep in ``out`` and return its per-seed results."""
    if (out / PLAN).exists():
        run_sweep(resume=out)
    else:
        run_sweep(task, parse_seeds(seeds), out=out, stop_at_success=BAR, algo=algo, timesteps=timesteps)
    plan = json.loads((out / PLAN).read_text())
    summary = json.loads((out / "summary.json").read_text())
    trials = []
    for row in summary["trials"]:
        history = json.loads((out / "trials" / row["trial"] / "eval_history.json").read_text())
        trials.append({
            "seed": row["seed"], "reached": row["steps_to_95"] is not None, "steps_to_95": row["steps_to_95"],
            "seconds_to_95": row["seconds_to_95"], "env_steps": row["env_steps"], "wall_seconds": row["wall_seconds"],
            "final_success": row["final_success"], "final_success_ci95": row["final_success_ci95"],
            "history": [[h["timesteps"], round(h["wall_seconds"], 1), h["success_rate"]] for h in history],
        })  # fmt: skip
    stop, cpus = plan.get("stop_at_success"), plan.get("cpus_per_trial") or 1
    command = (f"agilequad sweep {task} --seeds {seeds}" + (f" --algo {algo}" if algo != "ppo" else "")
               + (f" --stop-at-success {stop}" if stop else "")
               + (f" --timesteps {plan['timesteps']}" if plan.get("timesteps") else "")
               + (f" --cpus-per-trial {cpus}" if cpus != 1 else ""))  # fmt: skip
    return {"profile": plan["profile"], "cpus_per_trial": cpus, "command": command, "note": note, "commit": git_rev(), "machine": machine(),
            "trials": trials}  # fmt: skip


def _minutes(seconds: float) -> str:
    return f"{seconds / 60:.1f} min"


def render(log: dict) -> str:
    summary = [
        "| task | seeds at 95 % | env-steps: median / worst | wall-clock: median / worst | target (median / worst) | met |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    rows = [
        "| task | seed | env-steps to 95 % | wall-clock to 95 % | final success (100 fresh seeds) | 95 % CI |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    notes = []
    for task, entry in log.items():
        trials = sorted(entry["trials"], key=lambda t: t["seed"])
        hits = [t for t in trials if t["reached"]]
        med_target, worst_target = TARGETS_S.get(task, DEFAULT_TARGET_S)
        name = f"{task} ({entry['label']})" if entry.get("label") else task  # e.g. a profile since replaced
        if hits:
            steps = [t["steps_to_95"] for t in hits]
            secs = [t["seconds_to_95"] for t in hits]
            met = len(hits) == len(trials) and statistics.median(secs) <= med_target and max(secs) <= worst_target
            summary.append(
                f"| {name} | {len(hits)} of {len(trials)} | {statistics.median(steps) / 1e6:.2f} M / {max(steps) / 1e6:.2f} M | "
                f"{_minutes(statistics.median(secs))} / {_minutes(max(secs))} | {_minutes(med_target)} / "
                f"{_minutes(worst_target)} | {'yes' if met else 'no'} |"
            )  # fmt: skip
        else:
            summary.append(
                f"| {name} | 0 of {len(trials)} | - | - | {_minutes(med_target)} / {_minutes(worst_target)} | no |"
            )
        for t in trials:
            lo, hi = t["final_success_ci95"]
            to95 = f"{t['steps_to_95']:,}" if t["reached"] else f"not reached in {t['env_steps']:,}"
            secs = _minutes(t["seconds_to_95"]) if t["reached"] else f"({_minutes(t['wall_seconds'])})"
            rows.append(f"| {task} | {t['seed']} | {to95} | {secs} | {100 * t['final_success']:.0f} % | "
                        f"{100 * lo:.0f}-{100 * hi:.0f} % |")  # fmt: skip
        notes.append(f"- **{task}** (`{entry['profile']}` profile, commit {entry['commit']}): `{entry['command']}`"
                     + (f"; {entry['note']}" if entry["note"] else ""))  # fmt: skip
    machines = sorted({entry["machine"] for entry in log.values()})
    return "\n".join([
        "## Time to skill",
        "",
        "Every seed of each task's default profile (the profile that trains the bundled pilot) from scratch,",
        "with `agilequad sweep` on Ray Tune: one CPU and one torch thread per trial, two trials at a time on",
        "the 2 cores, or with `--cpus-per-trial 2` one trial at a time with both (as the targets are meant;",
        "each task's command below says which). A trial stops at its first evaluation during training (100 episodes of the ideal",
        "vehicle) at or above 95 %, or at the end of the profile's budget; wall-clock counts from the start",
        "of the trial, evaluations included. The final success is that model's on 100 fresh seeds.",
        "",
        *summary,
        "",
        *rows,
        "",
        "![success over wall-clock, every seed](img/time-to-success.png)",
        "",
        *notes,
        "",
        f"Machine: {'; '.join(machines)}.",
        "Reproduce: `.venv/bin/python benchmarks/time_to_success.py TASK --seeds 0-7` (runs the sweep into",
        "`sweeps/TASK`; an existing sweep folder is finished and read).",
    ])  # fmt: skip


def plot(log: dict, path: Path) -> None:
    from matplotlib.figure import Figure

    log = {task: entry for task, entry in log.items() if any(t["history"] for t in entry["trials"])}
    fig = Figure(figsize=(4.2 * len(log), 3.6))
    axes = fig.subplots(1, len(log), squeeze=False)[0]
    for ax, (task, entry) in zip(axes, log.items()):
        for t in sorted(entry["trials"], key=lambda t: t["seed"]):
            if t["history"]:
                _, secs, rate = zip(*t["history"])
                ax.plot([s / 60 for s in secs], [100 * r for r in rate], marker=".", lw=1.1, label=f"seed {t['seed']}")
        ax.axhline(100 * BAR, color="k", ls="--", lw=0.8)
        ax.set(title=task, xlabel="wall-clock [min]", ylim=(-2, 102))
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("success in training evaluations [%]")
    axes[-1].legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("task", nargs="?", choices=list(TASKS))
    parser.add_argument("--seeds", default="0-7", help="seeds, e.g. 0-7 (default)")
    parser.add_argument("--algo", default="ppo", help="the algorithm (ppo, sac, td3); its rows are TASK-ALGO")
    parser.add_argument("--out", type=Path, help="sweep folder (default sweeps/TASK)")
    parser.add_argument("--timesteps", type=int, help="each trial's budget in env-steps (default: the profile's)")
    parser.add_argument("--note", default="", help="free text, e.g. what else ran on the machine")
    parser.add_argument("--rewrite", action="store_true", help="only re-render the docs from docs/time_to_success.json")
    parser.add_argument("--no-write", action="store_true", help="print the results; do not touch the docs")
    args = parser.parse_args()
    if args.rewrite == (args.task is not None):
        parser.error("name a task, or pass --rewrite")
    if args.task:
        key = args.task if args.algo == "ppo" else f"{args.task}-{args.algo}"
        entry = collect(args.task, args.seeds, args.out or Path("sweeps") / key, args.note, args.algo, args.timesteps)
        if args.no_write:
            print(json.dumps({key: entry}, indent=1))
            return
    log = json.loads(LOG.read_text()) if LOG.exists() else {}  # read after the sweep: another may have written
    if args.task:
        log[key] = entry
        log = dict(sorted(log.items()))
        LOG.write_text(json.dumps(log, indent=1) + "\n")
    write_section("time-to-success", render(log))
    plot(log, PLOT)


if __name__ == "__main__":
    main()
