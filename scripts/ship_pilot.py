"""Copy a trained run's model into the package as a bundled pilot, with its model card.

    python scripts/ship_pilot.py RUN_DIR [--name NAME] [--episodes 100]
    python scripts/ship_pilot.py NAME --refresh --why "..."   # the robustness table again

The card records what produced the model (the run's command lines, seed, env-steps, wall-clock
time, package version) and a fresh evaluation on EVAL_SEED.. (seeds the training never saw),
plus the zip's SHA-256 so the card and the file cannot drift apart.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import platform
import shutil
from pathlib import Path

import yaml

from agilequad.envs import make_batch
from agilequad.evaluation import EVAL_SEED, Pilot, evaluate
from agilequad.evaluation.robustness import ROBUSTNESS_SEED, meets_bar, robustness
from agilequad.figures.plots import read_wall_times
from agilequad.files import atomic_write_bytes
from agilequad.models import read_meta
from agilequad.pilots import card_path, pilot_path
from agilequad.pilots.cards import cards


def wall_clock_at(run: Path, timing: list[dict], steps: int) -> float:
    """Training seconds up to env-step ``steps``: whole segments (one per `agilequad train` call,
    from timing.json) before it, plus TensorBoard's wall clock within the segment that holds it."""
    done, start_steps = 0.0, 0
    for segment in timing:  # each segment's env_steps are its own, not the run's total
        end = start_steps + segment["env_steps"]
        if steps >= end:
            done += segment["wall_seconds"]
            start_steps = end
            continue
        if steps <= start_steps:  # at a segment's boundary
            break
        events = [e for e in read_wall_times(run, "time/fps") if start_steps < e[0] <= end]
        first_step, first_time, fps = events[0]
        at = max(e for e in events if e[0] <= steps)
        # The first logged rollout ended (first_step - start_steps) / fps seconds into the segment.
        return round(done + at[1] - first_time + (first_step - start_steps) / max(fps, 1.0), 1)
    return round(done, 1)


def robustness_section(task: str, name: str, pilot: Pilot, episodes: int) -> dict:
    """The card's robustness table: every condition of `agilequad robustness`, ``episodes`` each."""
    rows = robustness(task, pilot, pilot.env_kwargs, episodes)
    return {
        "command": f"agilequad robustness {task} --pilot {name} --episodes {episodes}",
        "episodes_per_condition": episodes,
        "seed": ROBUSTNESS_SEED,
        "meets_bar": meets_bar(rows),
        "rows": [
            {
                "condition": r.condition,
                "label": r.label,
                "success_rate": r.result.success_rate,
                "success_ci95": list(r.result.success_ci95),
                "metrics": r.result.to_dict()["metrics"],
            }
            for r in rows
        ],  # fmt: skip
    }


def pareto_section(task: str, name: str, pilot: Pilot, episodes: int) -> dict:
    """A dial pilot's Pareto table: `agilequad pareto`'s rows (docs/agility.md)."""
    from agilequad.evaluation.agility import pareto, pareto_table

    rows = pareto(task, pilot, pilot.env_kwargs, episodes, EVAL_SEED, progress=print)
    return {
        "command": f"agilequad pareto {task} --pilot {name} --episodes {episodes}",
        "seed": EVAL_SEED,
        "rows": [r.to_dict() for r in rows],
        "table": pareto_table(rows),
    }


OPTIMUM_EPISODES = 20
"""Evaluation courses a slalom pilot without the dial is compared on with each one's optimum (a solve per course)."""


def optimum_section(task: str, name: str, pilot: Pilot, result, episodes: int = OPTIMUM_EPISODES) -> dict:
    """A slalom pilot without the dial beside each course's time-optimal reference: its course
    times on the first ``episodes`` evaluation episodes (of ``result``) against their optima."""
    import numpy as np

    from agilequad.evaluation.agility import AGILITY_METRIC, reference_times

    key = AGILITY_METRIC[task]
    optimum = reference_times(task, pilot.env_kwargs, episodes, EVAL_SEED)
    times = np.array([np.nan if e[key] is None else e[key] for e in result.per_episode[:episodes]], dtype=float)
    flown = ~np.isnan(times)
    return {
        "command": f"agilequad eval {task} --pilot {name} --episodes {episodes}, beside "
                   "agilequad.evaluation.agility.reference_times on the same episodes",
        "episodes": episodes, "seed": EVAL_SEED, "succeeded": int(flown.sum()),
        "time_s": float(times[flown].mean()), "optimum_s": float(optimum[flown].mean()),
        "ratio": float(np.median(times[flown] / optimum[flown])),
    }  # fmt: skip


DRAWN_EPISODES = 2000
"""Drawn airframes a pilot of any airframe is flown on for its card, beside each judged one."""


def _flown_on(pilot: Pilot, vehicle: str, realism: str | None) -> dict:
    """The pilot's env options on ``vehicle``, under ``realism`` (None: nominal)."""
    return {**pilot.env_kwargs, "vehicle": vehicle, **({"realism": realism} if realism else {})}


def airframes_section(task: str, name: str, pilot: Pilot, episodes: int) -> dict:
    """A pilot that flies any airframe (``vehicle: any``): success on each preset and held-out
    airframe of docs/vehicles.md, nominal and under ``realistic``, and on DRAWN_EPISODES drawn ones."""
    from agilequad.dynamics.vehicles import HELD_OUT, VEHICLES

    rows = []
    for vehicle in (*VEHICLES, *HELD_OUT):
        for realism in (None, "realistic"):
            r = evaluate(task, pilot, episodes, EVAL_SEED, _flown_on(pilot, vehicle, realism))
            rows.append({"vehicle": vehicle, "held_out": vehicle in HELD_OUT, "condition": realism or "nominal",
                         "success_rate": r.success_rate, "success_ci95": list(r.success_ci95),
                         "metrics": r.to_dict()["metrics"]})  # fmt: skip
            print(f"  {vehicle} {realism or 'nominal'}: {100 * r.success_rate:.0f} %", flush=True)
    bar = all(r["success_rate"] >= (0.95 if r["condition"] == "nominal" else 0.90) for r in rows)
    drawn = {"episodes": DRAWN_EPISODES, "seed": EVAL_SEED}
    for realism in (None, "realistic"):  # many drawn airframes: the card's 100 episodes are too few for them
        r = evaluate(task, pilot, DRAWN_EPISODES, EVAL_SEED, _flown_on(pilot, "any", realism))
        drawn[realism or "nominal"] = {"success_rate": r.success_rate, "success_ci95": list(r.success_ci95)}
        print(f"  {DRAWN_EPISODES} drawn airframes {realism or 'nominal'}: {100 * r.success_rate:.1f} %", flush=True)
    return {"command": f"agilequad eval {task} --pilot {name} --vehicle V (nominal); under realistic: "
                       "evaluate(task, pilot, episodes, seed, {**pilot.env_kwargs, 'vehicle': V, 'realism': 'realistic'})",
            "seed": EVAL_SEED,
            "episodes": episodes, "meets_bar": bar, "rows": rows, "drawn": drawn}  # fmt: skip


def training_before(init_from: dict) -> dict:
    """What the model a run was fine-tuned from cost to train, with everything it was fine-tuned
    from in turn: the leaderboard counts the whole lineage. From the bundled card whose zip it was
    (read before that card is replaced), or else from the run folder the zip was saved in."""
    for card in cards():
        if card.data["sha256"] == init_from["sha256"]:
            steps, seconds = card.training_cost
            return {"pilot": card.name, "env_steps": steps, "wall_clock_seconds": seconds}
    path = Path(init_from["path"])
    run = path.parent.parent if path.parent.name == "checkpoints" else path.parent
    if not (run / "timing.json").exists():
        raise SystemExit(f"ship_pilot: the run started from {path}, which neither a bundled card nor a run folder "
                         "describes (its training cost would be lost)")  # fmt: skip
    steps = init_from["num_timesteps"]
    seconds = wall_clock_at(run, json.loads((run / "timing.json").read_text()), steps)
    commands = [line.split("  ", 2)[-1] for line in (run / "command.txt").read_text().splitlines()]
    earlier = yaml.safe_load((run / "config.yaml").read_text()).get("init_from")
    if earlier is not None:
        more = training_before(earlier)
        steps, seconds = steps + more["env_steps"], seconds + more["wall_clock_seconds"]
        commands = more.get("commands", []) + commands
    # the run folder will not travel with the pilot: its commands do, so that the lineage can be rerun
    return {"run": str(run), "env_steps": steps, "wall_clock_seconds": round(seconds, 1), "commands": commands}


def write_card(name: str, card: dict) -> None:
    atomic_write_bytes(card_path(name), (json.dumps(card, indent=1) + "\n").encode())


def add_optimum(name: str) -> None:
    """Compare a bundled slalom pilot without the dial with each course's optimum, into its card."""
    card = json.loads(card_path(name).read_text())
    pilot = Pilot.load(pilot_path(name), expect_task=card["task"])
    result = evaluate(card["task"], pilot, OPTIMUM_EPISODES, EVAL_SEED, pilot.env_kwargs)
    card["optimum"] = optimum_section(card["task"], name, pilot, result)
    write_card(name, card)
    print(f"{name}: {card['optimum']['ratio']:.2f} x each course's optimum (median)")


def refresh(name: str, episodes: int, why: str) -> None:
    """Measure a bundled pilot's robustness table again (after a change to the realism physics)."""
    card = json.loads(card_path(name).read_text())
    pilot = Pilot.load(pilot_path(name), expect_task=card["task"])
    card["robustness"] = robustness_section(card["task"], name, pilot, episodes)
    card["robustness"]["measured"] = why
    if "airframes" in card:  # a pilot of any airframe: its judged and drawn airframes, realistic among them
        card["airframes"] = airframes_section(card["task"], name, pilot, card["airframes"]["episodes"])
        card["airframes"]["measured"] = why
    write_card(name, card)
    print(f"{name}: robustness bar {'met' if card['robustness']['meets_bar'] else 'NOT met'}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run_dir", type=Path)
    parser.add_argument(
        "--model", type=Path, help="model zip inside the run (default RUN_DIR/model.zip, else the latest checkpoint)"
    )
    parser.add_argument("--name", help="pilot name (default: the task's), e.g. dive-ctbr")
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--note", help="free text for the card: how the run went and what else ran on the cores")
    parser.add_argument("--robustness-episodes", type=int, default=200, help="episodes per robustness condition")
    parser.add_argument("--refresh", action="store_true",
                        help="RUN_DIR is a bundled pilot's name: measure its card's robustness (and airframes) tables again")  # fmt: skip
    parser.add_argument("--why", default="", help="with --refresh: what changed, recorded in the card")
    parser.add_argument("--add-optimum", action="store_true",
                        help="RUN_DIR is a bundled slalom pilot's name: add its comparison with each course's optimum")  # fmt: skip
    args = parser.parse_args()
    if args.refresh:
        return refresh(str(args.run_dir), args.robustness_episodes, args.why)
    if args.add_optimum:
        return add_optimum(str(args.run_dir))
    run = args.run_dir
    model = args.model or (run / "model.zip" if (run / "model.zip").exists() else run / "checkpoints" / "latest.zip")
    meta = read_meta(model)
    task = meta["task"]
    pilot = Pilot.load(model)
    result = evaluate(task, pilot, args.episodes, EVAL_SEED, pilot.env_kwargs)
    extra = {}
    task_obj = make_batch(task, 1, **pilot.env_kwargs).task
    for name, changes in task_obj.presentation.also_evaluate.items():  # e.g. the flip judged both ways
        again = evaluate(task, pilot, args.episodes, EVAL_SEED, {**pilot.env_kwargs, **changes})
        extra[name] = again.to_dict()
    name = args.name or task
    extra["robustness"] = robustness_section(task, name, pilot, args.robustness_episodes)
    if pilot.dial:
        extra["pareto"] = pareto_section(task, name, pilot, args.episodes)
    elif task == "slalom":
        extra["optimum"] = optimum_section(task, name, pilot, result)
    if pilot.env_kwargs.get("vehicle") == "any":
        extra["airframes"] = airframes_section(task, name, pilot, args.episodes)
    timing = json.loads((run / "timing.json").read_text())
    pretrain = json.loads((run / "pretrain.json").read_text()) if (run / "pretrain.json").exists() else None
    if pretrain is not None:  # behaviour cloning before PPO: its env-steps and seconds count too
        extra["pretrain"] = pretrain
    stages = pretrain if isinstance(pretrain, list) else [pretrain] if pretrain else []  # a staged pretrain: a list
    pretrain_s = sum(stage["collect_seconds"] + stage["fit_seconds"] for stage in stages)
    dest = pilot_path(name)
    init_from = yaml.safe_load((run / "config.yaml").read_text()).get("init_from")
    if init_from is not None:
        init_from["before"] = training_before(init_from)
    shutil.copyfile(model, dest)
    card = {
        "name": name,
        "task": task,
        "file": dest.name,
        "sha256": hashlib.sha256(dest.read_bytes()).hexdigest(),
        "size_bytes": dest.stat().st_size,
        "agilequad_version": meta["agilequad_version"],
        "commands": [line.split("  ", 2)[-1] for line in (run / "command.txt").read_text().splitlines()],
        "seed": meta["config"]["seed"],
        "profile": meta["config"]["profile"],
        "env_kwargs": pilot.env_kwargs,
        "train_realism": meta.get("train_realism"),
        "env_steps": meta["num_timesteps"],  # PPO's; the teacher's and DAgger's are pretrain_env_steps
        "pretrain_env_steps": sum(stage["env_steps"] for stage in stages),
        "wall_clock_seconds": round(wall_clock_at(run, timing, meta["num_timesteps"]) + pretrain_s, 1),
        "machine": f"{platform.machine()}, {os.cpu_count()} CPU cores",  # what else ran: the note says
        "hyperparameters": yaml.safe_load((run / "config.yaml").read_text())["hyperparams"],
        "init_from": init_from,
        "note": args.note,
        "evaluation": result.to_dict(per_episode=True),
        **extra,
    }
    write_card(name, card)
    lo, hi = result.success_ci95
    print(f"{name}: {dest} ({card['size_bytes'] / 1024:.0f} KiB), success {100 * result.success_rate:.0f} % "
          f"[{100 * lo:.0f}-{100 * hi:.0f} %] over {args.episodes} episodes; robustness bar "
          f"{'met' if extra['robustness']['meets_bar'] else 'NOT met'}")  # fmt: skip
    print("then: python scripts/doc_figures.py (the README's and task pages' figures from the cards)"
          + (" and python scripts/pareto_tables.py" if "pareto" in extra else ""))  # fmt: skip


if __name__ == "__main__":
    main()
