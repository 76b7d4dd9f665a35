"""Seed and hyperparameter sweeps on Ray Tune: every trial an ordinary ``agilequad train`` run.

``agilequad sweep TASK --seeds 0-7 --hp learning_rate=1e-4,3e-4 --out DIR`` runs the grid
(seeds x values) with Ray Tune, locally or on a cluster (``--address``), one CPU and one torch
thread per trial by default (``--cpus-per-trial K``: K of each, so fewer trials at a time), so
trials never fight over the cores. Each trial writes the usual run folder
under ``DIR/trials/NAME`` (config, TensorBoard, checkpoints, model, eval), so
``tensorboard --logdir DIR/trials`` shows them side by side. Tune prints a live table of every
trial's latest in-training evaluation. At the end: ``DIR/summary.json``, ``DIR/summary.md`` (seed
and hyperparameters -> env-steps and wall-clock to 95 %, final success with its 95 % interval),
``DIR/summary.png`` (success over env-steps per trial) and the best trial's model as
``DIR/best_model.zip``.

Ctrl-C stops every trial; each keeps its run folder and checkpoints (written atomically), and
``agilequad sweep --resume DIR`` finishes the trials that did not finish, resuming each from its
newest checkpoint.
"""

from __future__ import annotations

import itertools
import json
import os
import shutil
from pathlib import Path
from typing import Any

from agilequad.errors import ConfigError
from agilequad.files import atomic_write
from agilequad.kernels import available_cpus
from agilequad.training.config import check_stop_rate, parse_value

PLAN = "sweep.json"
SUCCESS_BAR = 0.95


def parse_seeds(text: str) -> list[int]:
    """``"0-7"``, ``"0,3,5"`` or a mix (``"0-3,8"``) as a list of seeds."""
    seeds: list[int] = []
    try:
        for part in text.split(","):
            lo, sep, hi = part.strip().partition("-")
            seeds += list(range(int(lo), int(hi) + 1)) if sep else [int(lo)]
    except ValueError:
        raise ConfigError(f"--seeds takes a range or a list such as 0-7 or 0,3,5, got {text!r}") from None
    if not seeds or len(set(seeds)) != len(seeds):
        raise ConfigError(f"--seeds must name distinct seeds, got {text!r}")
    return seeds


def parse_grid(items: list[tuple[str, str]]) -> dict[str, list[Any]]:
    """``[("learning_rate", "1e-4,3e-4")]`` -> ``{"learning_rate": [0.0001, 0.0003]}`` (YAML values)."""
    grid: dict[str, list[Any]] = {}
    for key, text in items:
        if key in grid:
            raise ConfigError(f"--hp {key} given twice; list its values once, comma-separated")
        grid[key] = [parse_value(v) for v in text.split(",")]
    return grid


def _slug(value: Any) -> str:
    return str(value).replace("/", "_").replace(" ", "")


def plan_trials(seeds: list[int], grid: dict[str, list[Any]]) -> list[dict[str, Any]]:
    """Every (hyperparameters, seed) combination, each with a folder name."""
    trials = []
    for values in itertools.product(*grid.values()):
        hp = dict(zip(grid, values))
        for seed in seeds:
            name = "-".join([f"seed{seed}", *(f"{k}={_slug(v)}" for k, v in hp.items())])
            trials.append({"name": name, "seed": seed, "hp": hp})
    return trials


def _trial(config: dict[str, Any]) -> None:
    """One Ray Tune trial: an ``agilequad train`` run in its own folder (resumed if it has one)."""
    from ray import tune

    from agilequad.training.train import train

    plan, trial = config["plan"], config["trial"]
    cpus = int(plan.get("cpus_per_trial") or 1)
    folder = Path(plan["out"]) / "trials" / trial["name"]
    overrides = dict(trial["hp"])
    if plan.get("timesteps"):
        overrides["n_timesteps"] = int(plan["timesteps"])
    if plan.get("n_envs"):
        overrides["n_envs"] = int(plan["n_envs"])
    report = lambda row: tune.report({"timesteps": row["timesteps"], "success_rate": row["success_rate"]})  # noqa: E731
    algo = plan.get("algo", "ppo")
    command = ["agilequad", "train", plan["task"], "--algo", algo, "--profile", plan["profile"], "--seed", str(trial["seed"]),
               *[f"--hp={k}={v}" for k, v in overrides.items()], "--out", str(folder), "--threads", str(cpus)]  # fmt: skip
    stop = plan.get("stop_at_success")
    if stop is not None:
        command += ["--stop-at-success", str(stop)]
    if (folder / "config.yaml").exists():  # started before an interruption: carry on from its checkpoint
        train(resume=folder, progress=False, torch_threads=cpus, command=command, on_eval=report, stop_at_success=stop)
    else:
        train(plan["task"], plan["profile"], overrides=overrides, seed=trial["seed"], out=folder, progress=False,
              torch_threads=cpus, command=command, on_eval=report, stop_at_success=stop, algo=algo)  # fmt: skip
    final = json.loads((folder / "eval.json").read_text())
    tune.report({"timesteps": final["num_timesteps"], "success_rate": final["success_rate"], "done": True})


def _finished(out: Path, trial: dict[str, Any]) -> bool:
    folder = out / "trials" / trial["name"]
    return (folder / "eval.json").exists() and (folder / "model.zip").exists()


def run_sweep(
    task: str | None = None,
    seeds: list[int] | None = None,
    grid: dict[str, list[Any]] | None = None,
    out: Path | None = None,
    timesteps: int | None = None,
    profile: str = "default",
    n_envs: int | None = None,
    address: str | None = None,
    resume: Path | None = None,
    stop_at_success: float | None = None,
    cpus_per_trial: int = 1,
    algo: str = "ppo",
) -> Path:
    """Run (or, with ``resume``, finish) a sweep; returns its folder.

    ``stop_at_success``: each trial ends at its first in-training evaluation at or above this rate
    (``agilequad train --stop-at-success``): a time-to-skill sweep then costs the time to skill, not
    the whole budget; the trial's final evaluation is of the model that stopped. ``cpus_per_trial``:
    CPUs Ray reserves for each trial, and its torch threads. ``algo``: the algorithm every trial trains.
    """
    if resume is not None:
        out = Path(resume).resolve()
        if not (out / PLAN).exists():
            raise ConfigError(f"nothing to resume at {out}: no {PLAN} (not a sweep folder)")
        plan = json.loads((out / PLAN).read_text())
    else:
        if task is None:
            raise ConfigError("name a task or pass --resume DIR")
        out = Path(out or f"sweeps/{task}").resolve()
        if (out / PLAN).exists():
            raise ConfigError(f"{out} already holds a sweep; continue it with --resume {out} or choose another --out")
        from agilequad.training.train import resolve_config

        check_stop_rate(stop_at_success)
        if cpus_per_trial < 1:
            raise ConfigError(f"--cpus-per-trial must be at least 1, got {cpus_per_trial}")
        for trial in plan_trials(seeds or [0], grid or {}):  # bad keys or values fail here, before Ray starts
            overrides = dict(trial["hp"], **({"n_timesteps": timesteps} if timesteps else {}))
            resolve_config(task, profile, overrides=overrides, seed=trial["seed"], algo=algo)
        plan = {"task": task, "algo": algo, "profile": profile, "seeds": seeds or [0], "grid": grid or {}, "timesteps": timesteps,
                "n_envs": n_envs, "stop_at_success": stop_at_success,
                "cpus_per_trial": cpus_per_trial, "out": str(out), "trials": plan_trials(seeds or [0], grid or {})}  # fmt: skip
        out.mkdir(parents=True, exist_ok=True)
        atomic_write(out / PLAN, lambda tmp: Path(tmp).write_text(json.dumps(plan, indent=1)))
    todo = [t for t in plan["trials"] if not _finished(out, t)]
    if todo:
        _tune(plan, todo, out, address)
    return summarise(out)


def _tune(plan: dict[str, Any], todo: list[dict[str, Any]], out: Path, address: str | None) -> None:
    os.environ.setdefault("RAY_AIR_NEW_OUTPUT", "0")  # Tune's classic live table of trials
    os.environ.setdefault("RAY_DEDUP_LOGS", "0")
    import ray
    from ray import tune

    run_config = getattr(tune, "RunConfig", None)
    if run_config is None:  # Ray before 2.41
        from ray.train import RunConfig as run_config
    if address is None:  # a cluster of this machine alone, on the loopback address
        ray.init(num_cpus=available_cpus(), include_dashboard=False, log_to_driver=False, ignore_reinit_error=True,
                 configure_logging=False, _node_ip_address="127.0.0.1")  # fmt: skip
    else:
        local = address.split("://")[-1].startswith(("127.", "localhost"))  # a cluster on this machine's loopback
        ray.init(address=address, log_to_driver=False, ignore_reinit_error=True, configure_logging=False,
                 **({"_node_ip_address": "127.0.0.1"} if local else {}))  # fmt: skip
    try:
        cpus, total = int(plan.get("cpus_per_trial") or 1), int(ray.cluster_resources().get("CPU", 1))
        if cpus > total:
            raise ConfigError(f"--cpus-per-trial {cpus} is more than the {total} CPUs Ray has: no trial could start")
        slots = max(1, total // cpus)
        reporter = tune.CLIReporter(
            metric_columns={"timesteps": "env-steps", "success_rate": "success"},
            parameter_columns={"trial/name": "trial"},
            max_report_frequency=15,
        )
        tuner = tune.Tuner(
            tune.with_resources(_trial, {"cpu": cpus}),
            param_space={"plan": {k: v for k, v in plan.items() if k != "trials"}, "trial": tune.grid_search(todo)},
            tune_config=tune.TuneConfig(max_concurrent_trials=min(slots, len(todo))),
            run_config=run_config(
                name="tune", storage_path=str(out / "ray"), progress_reporter=reporter, verbose=1, failure_config=None
            ),  # fmt: skip
        )
        tuner.fit()
    finally:
        ray.shutdown()


# --------------------------------------------------------------------------------------- summary


def _first_at_bar(history: list[dict[str, Any]]) -> dict[str, Any] | None:
    return next((row for row in history if row["success_rate"] >= SUCCESS_BAR), None)


def summarise(out: Path) -> Path:
    """Write summary.json, summary.md and summary.png of the sweep in ``out``; copy the best model."""
    plan = json.loads((out / PLAN).read_text())
    rows = []
    for trial in plan["trials"]:
        folder = out / "trials" / trial["name"]
        history = (
            json.loads((folder / "eval_history.json").read_text()) if (folder / "eval_history.json").exists() else []
        )
        final = json.loads((folder / "eval.json").read_text()) if (folder / "eval.json").exists() else None
        hit = _first_at_bar(history)
        timing = json.loads((folder / "timing.json").read_text()) if (folder / "timing.json").exists() else []
        rows.append({
            "trial": trial["name"], "seed": trial["seed"], "hp": trial["hp"], "finished": final is not None,
            "steps_to_95": hit["timesteps"] if hit else None, "seconds_to_95": hit["wall_seconds"] if hit else None,
            "final_success": final["success_rate"] if final else None,
            "final_success_ci95": final["success_ci95"] if final else None,
            "env_steps": final["num_timesteps"] if final else None,
            "wall_seconds": round(sum(t["wall_seconds"] for t in timing), 1),
            "history": [[h["timesteps"], h["success_rate"]] for h in history],
        })  # fmt: skip
    finished = [r for r in rows if r["finished"]]
    best = max(finished, key=lambda r: (r["final_success"], -(r["steps_to_95"] or float("inf"))), default=None)
    if best is not None:
        shutil.copyfile(out / "trials" / best["trial"] / "model.zip", out / "best_model.zip")
    summary = {"task": plan["task"], "algo": plan.get("algo", "ppo"), "profile": plan["profile"], "trials": rows, "best": best and best["trial"],
               "reached_95": sum(r["steps_to_95"] is not None for r in rows), "of": len(rows)}  # fmt: skip
    atomic_write(out / "summary.json", lambda tmp: Path(tmp).write_text(json.dumps(summary, indent=1)))
    atomic_write(out / "summary.md", lambda tmp: Path(tmp).write_text(summary_table(summary)))
    _plot(summary, out / "summary.png")
    return out


def summary_table(summary: dict[str, Any]) -> str:
    lines = [
        f"{summary['task']} ({summary['profile']} profile): {summary['reached_95']} of {summary['of']} trials reached "
        f"95 % in training",
        "",
        "| trial | env-steps to 95 % | wall-clock to 95 % | final success | 95 % CI | env-steps | wall-clock |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in summary["trials"]:
        if not r["finished"]:
            lines.append(f"| {r['trial']} | not finished | | | | | {r['wall_seconds']:.0f} s |")
            continue
        lo, hi = r["final_success_ci95"]
        to95 = f"{r['steps_to_95']:,}" if r["steps_to_95"] is not None else "not reached"
        secs = f"{r['seconds_to_95']:.0f} s" if r["seconds_to_95"] is not None else "-"
        lines.append(f"| {r['trial']} | {to95} | {secs} | {100 * r['final_success']:.0f} % | "
                     f"{100 * lo:.0f}-{100 * hi:.0f} % | {r['env_steps']:,} | {r['wall_seconds']:.0f} s |")  # fmt: skip
    if summary["best"]:
        lines += ["", f"best: {summary['best']} (copied to best_model.zip)"]
    return "\n".join(lines) + "\n"


def _plot(summary: dict[str, Any], path: Path) -> None:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8, 4.5))
    ax = fig.subplots()
    for r in summary["trials"]:
        if r["history"]:
            steps, rate = zip(*r["history"])
            ax.plot(steps, [100 * v for v in rate], marker=".", lw=1.2, label=r["trial"])
    ax.axhline(100 * SUCCESS_BAR, color="k", ls="--", lw=0.8, label="95 %")
    ax.set(xlabel="env-steps", ylabel="success in training evaluations [%]", ylim=(-2, 102),
           title=f"{summary['task']} sweep: {summary['reached_95']} of {summary['of']} trials reached 95 %")  # fmt: skip
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


__all__ = ["parse_grid", "parse_seeds", "plan_trials", "run_sweep", "summarise", "summary_table"]
