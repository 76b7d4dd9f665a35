"""The ``agilequad`` command: train, eval, plot, plot-training, video and demo.

Only errors the user caused (:class:`agilequad.errors.UserError`) become one line and exit 2;
anything else is a bug and keeps its traceback.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
from pathlib import Path

from agilequad.cli.common import (
    CLIError,
    add_flight_args,
    add_model_args,
    add_vehicle_arg,
    check_output_file,
    check_output_folder,
    flight_options,
    key_value,
    load_flier,
    positive_int,
    task_names,
    task_type,
)
from agilequad.errors import UserError
from agilequad.models.algorithms import ALGORITHMS
from agilequad.training.config import PROFILES

# ---------------------------------------------------------------------------------------- train


def cmd_train(args: argparse.Namespace) -> int:
    check_output_folder(args.out, "--out")
    from agilequad.training.config import parse_value
    from agilequad.training.train import Interrupted, train

    overrides = {k: parse_value(v) for k, v in args.hp}
    if args.n_envs is not None:
        overrides["n_envs"] = args.n_envs
    if args.reward_variant is not None:
        overrides["reward_variant"] = args.reward_variant
    if args.task is None and args.resume is None:
        raise CLIError(f"name a task ({task_names()}), or pass --resume RUN_DIR_OR_ZIP")
    if args.vehicle is not None:
        if args.resume is not None:
            raise CLIError("--vehicle is for a new run; a resumed run keeps the airframe it was trained on")
        from agilequad.training.config import load_profile

        given = overrides.get("env_kwargs", load_profile(args.task, args.profile, args.algo).get("env_kwargs", {}))
        overrides["env_kwargs"] = {**given, "vehicle": args.vehicle}
    try:
        run_dir = train(
            task=args.task,
            profile=args.profile,
            overrides=overrides,
            seed=args.seed,
            out=args.out,
            resume=args.resume,
            extra_timesteps=args.timesteps,
            progress=not args.no_progress,
            torch_threads=args.threads,
            command=["agilequad", *args.argv],
            stop_at_success=args.stop_at_success,
            keep_checkpoints=args.keep_checkpoints,
            init_from=args.init_from,
            algo=args.algo,
        )
    except Interrupted as stop:
        name = signal.Signals(stop.signum).name
        print(
            f"agilequad: {name} at {stop.timesteps} steps; checkpoint saved to {stop.checkpoint}. "
            f"Continue with: agilequad train --resume {stop.checkpoint.parent.parent}",
            file=sys.stderr,
        )
        return 128 + stop.signum
    result = json.loads((run_dir / "eval.json").read_text())
    lo, hi = result["success_ci95"]
    print(
        f"run folder: {run_dir}\nmodel: {run_dir / 'model.zip'}\n"
        f"final evaluation ({result['episodes']} episodes): success {100 * result['success_rate']:.1f} % "
        f"[95 % CI {100 * lo:.1f}-{100 * hi:.1f} %], mean return {result['mean_return']:.1f}"
    )
    return 0


# ----------------------------------------------------------------------------------------- eval


def cmd_eval(args: argparse.Namespace) -> int:
    from agilequad.evaluation import evaluate, evaluate_single

    check_output_file(args.json, "--json")
    path, pilot = load_flier(args.task, args.model, args.pilot, args.controller, args.gains)
    env_kwargs = flight_options(args.task, dict(pilot.env_kwargs), args, pilot)
    if args.reward_variant is not None:
        env_kwargs["reward_variant"] = args.reward_variant
    fn = evaluate_single if args.single else evaluate
    result = fn(args.task, pilot, args.episodes, args.seed, env_kwargs)
    print(f"model: {path}")
    print(result.table())
    if args.json:
        out = Path(args.json)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps({"model": str(path), **result.to_dict(per_episode=True)}, indent=1))
        print(f"wrote {out}")
    return 0


# ----------------------------------------------------------------------------------- robustness


def cmd_robustness(args: argparse.Namespace) -> int:
    from agilequad.evaluation.robustness import meets_bar, robustness, table

    for target, kind in ((args.json, "--json"), (args.plot, "--plot")):
        check_output_file(target, kind)
    path, pilot = load_flier(args.task, args.model, args.pilot, args.controller, args.gains)
    print(f"model: {path}; {args.episodes} episodes per condition, seeds {args.seed}..{args.seed + args.episodes - 1}")

    def progress(row):
        lo, hi = row.result.success_ci95
        print(f"  {row.label}: {100 * row.result.success_rate:.1f} % [{100 * lo:.1f}-{100 * hi:.1f} %]", flush=True)

    env_kwargs = flight_options(args.task, dict(pilot.env_kwargs), args, pilot)
    rows = robustness(args.task, pilot, env_kwargs, args.episodes, args.seed, progress=progress)
    print()
    print(table(rows))
    bar = "bar (>= 95 % nominal, >= 90 % under each perturbation alone and combined)"
    if args.episodes >= VERDICT_EPISODES:
        print(f"\n{bar}: {'met' if meets_bar(rows) else 'not met'}")
    else:
        print(f"\n{bar}: no verdict from {args.episodes} episodes per condition, too small a sample "
              f"(a 95 % confidence interval spans up to ±{100 * _half_width(args.episodes):.0f} points); "
              f"pass --episodes {VERDICT_EPISODES} or more")  # fmt: skip
    data = [r.to_dict() for r in rows]
    if args.json:
        Path(args.json).write_text(json.dumps({"model": str(path), "task": args.task, "rows": data}, indent=1))
        print(f"wrote {args.json}")
    if args.plot:
        from agilequad.figures.plots import plot_robustness

        print(f"wrote {plot_robustness(data, Path(args.plot), f'{args.task}: success under perturbations')}")
    return 0


VERDICT_EPISODES = 200
"""The fewest episodes per condition from which ``agilequad robustness`` says whether the bar is met
(the bundled pilots' cards use 200; at 20 a 95 % interval around 90 % spans about 28 points)."""


def _half_width(episodes: int) -> float:
    from agilequad.evaluation.stats import wilson_interval

    lo, hi = wilson_interval(round(0.9 * episodes), episodes)
    return (hi - lo) / 2


# --------------------------------------------------------------------------------------- pilots


def cmd_tasks(args: argparse.Namespace) -> int:
    from agilequad.tasks import TASKS, env_id, own_task
    from agilequad.tasks.options import task_section

    if args.markdown is not None:
        print(task_section(TASKS[args.markdown], env_id(args.markdown)))
        return 0
    print(f"{'task':<8}{'env id':<24}{'from':<32}summary")
    for name, cls in TASKS.items():
        origin = "agilequad" if own_task(name) else cls.__module__
        print(f"{name:<8}{env_id(name):<24}{origin:<32}{cls.summary}")
    return 0


def cmd_pilots(args: argparse.Namespace) -> int:
    from agilequad.pilots.cards import cards

    rows = []
    for card in cards():
        vehicle = card.options.get("vehicle") or "report"
        options = ", ".join(f"{k}={v}" for k, v in card.options.items() if k != "vehicle") or "-"
        rows.append((card.name, card.task, vehicle, options, card.evaluation["success_rate"], card.worst_perturbed()[1],
                     card.condition("combined"), card.condition("realistic"), card.meets_bar))  # fmt: skip
    width = max(11, *(len(r[0]) + 1 for r in rows))
    print(f"{'pilot':<{width}} {'task':<7} {'vehicle':<10} {'success':>7} {'worst perturbed':>15} {'combined':>8} "
          f"{'realistic':>9}  robust  options")  # fmt: skip
    for name, task, vehicle, options, nominal, worst, combined, realistic, robust in rows:
        print(f"{name:<{width}} {task:<7} {vehicle:<10} {100 * nominal:>6.0f}% {100 * worst:>14.0f}% "
              f"{100 * combined:>7.0f}% {100 * realistic:>8.0f}%  {'yes' if robust else 'no':<6}  {options}")  # fmt: skip
    print(
        "\nsuccess: 100 fresh episodes of the ideal vehicle; perturbed: 200 episodes per condition "
        "(`agilequad robustness TASK`); robust: >= 95 % nominal and >= 90 % under each perturbation alone and "
        "combined (the bar; the realistic and hard presets are reported, not part of it); cards in "
        "agilequad/pilots/*.json"
    )
    return 0


# --------------------------------------------------------------------------------------- export


def cmd_export(args: argparse.Namespace) -> int:
    from agilequad.export import FORMATS

    if (args.pilot is None) == (args.model is None):
        raise CLIError("name exactly one of --pilot NAME or --model PATH")
    check_output_file(args.out, "--out", (FORMATS[args.format],))
    from agilequad.evaluation.pilot import load_pilot
    from agilequad.export import export_pilot

    pilot = load_pilot(args.pilot if args.pilot is not None else args.model)
    out = export_pilot(pilot, args.format, args.out)
    from agilequad.export.formats import OUTPUTS

    what = "the firmware's motor commands M1-M4" if args.format == "crazyflie" else OUTPUTS[pilot.action_mode][1]
    print(f"wrote {out} ({out.stat().st_size / 1024:.0f} KiB): {pilot.task} pilot, observation ({pilot.obs_dim},) "
          f"raw as the env gives it -> {what}")  # fmt: skip
    return 0


# ---------------------------------------------------------------------------------------- sweep


def cmd_sweep(args: argparse.Namespace) -> int:
    if args.resume is None and args.task is None:
        raise CLIError(f"name a task ({task_names()}), or pass --resume SWEEP_DIR")
    planned = (args.task, args.hp, args.seeds, args.timesteps, args.stop_at_success, args.cpus_per_trial,
               args.algo != "ppo")  # fmt: skip
    if args.resume is not None and any(planned):
        raise CLIError("--resume continues a sweep as it was planned; give no task, --seeds, --hp, --timesteps, "
                       "--stop-at-success, --cpus-per-trial or --algo")  # fmt: skip
    check_output_folder(args.out, "--out")
    try:
        import ray  # noqa: F401
    except ImportError:
        raise CLIError("agilequad sweep needs Ray Tune: pip install 'agilequad[sweep]'") from None
    from agilequad.training.sweep import parse_grid, parse_seeds, run_sweep

    out = run_sweep(
        task=args.task, seeds=parse_seeds(args.seeds or "0"), grid=parse_grid(args.hp), out=args.out,
        timesteps=args.timesteps, profile=args.profile, n_envs=args.n_envs, address=args.address,
        resume=args.resume, stop_at_success=args.stop_at_success, cpus_per_trial=args.cpus_per_trial or 1,
        algo=args.algo,
    )  # fmt: skip
    print((out / "summary.md").read_text(), end="")
    print(f"wrote {out / 'summary.json'}, {out / 'summary.md'}, {out / 'summary.png'}"
          + (f", {out / 'best_model.zip'}" if (out / "best_model.zip").exists() else ""))  # fmt: skip
    print(f"tensorboard --logdir {out / 'trials'}")
    summary = json.loads((out / "summary.json").read_text())
    unfinished = sum(not r["finished"] for r in summary["trials"])
    if unfinished:
        print(f"agilequad: {unfinished} of {summary['of']} trials did not finish (interrupted or failed; their run "
              f"folders keep their checkpoints); continue with: agilequad sweep --resume {out}", file=sys.stderr)  # fmt: skip
        return 1
    return 0


# --------------------------------------------------------------------------------------- import


def cmd_import(args: argparse.Namespace) -> int:
    check_output_file(args.out, "--out", (".zip",))
    from agilequad.training.imported import import_model

    env_kwargs = _json_object(args.env_kwargs, "--env-kwargs") if args.env_kwargs else None
    out, lines = import_model(args.model, args.task, args.out, args.vecnormalize, args.trust_pickle, env_kwargs)
    print(f"wrote {out}: a {args.task} pilot from {args.model}")
    for line in lines:
        print(f"  {line}")
    print(f"fly it: agilequad eval {args.task} --model {out}")
    return 0


def _json_object(text: str, option: str) -> dict:
    try:
        value = json.loads(text)
    except json.JSONDecodeError as exc:
        raise CLIError(f"{option} must be a JSON object, e.g. '{{\"action_history\": 2}}' ({exc})") from None
    if not isinstance(value, dict):
        raise CLIError(f"{option} must be a JSON object, got {text!r}")
    return value


# -------------------------------------------------------------------------------------- compile


def cmd_compile(args: argparse.Namespace) -> int:
    from agilequad.envs import make_batch
    from agilequad.envs.warmup import compile_kernels

    seconds, stamp = compile_kernels(make_batch)
    print(f"agilequad: simulator kernels compiled and cached in {seconds:.0f} s ({stamp.parent})")
    return 0


# ----------------------------------------------------------------------------------- zoo-config


def cmd_zoo_config(args: argparse.Namespace) -> int:
    check_output_file(args.out, "--out", (".yml", ".yaml"))
    from agilequad.tasks import env_id
    from agilequad.training.zoo import zoo_config, zoo_tasks

    tasks = args.tasks or zoo_tasks(args.profile)
    text = zoo_config(tasks, args.profile)
    if args.out is None:
        print(text, end="")
        return 0
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(text)
    print(f"wrote {args.out}: python -m rl_zoo3.train --algo ppo --env {env_id(tasks[0])} --gym-packages agilequad "
          f"-conf {args.out}")  # fmt: skip
    return 0


# ------------------------------------------------------------------------------------------ main


class _Parser(argparse.ArgumentParser):
    """Usage mistakes in one line, with a pointer to --help, and exit code 2."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see `{self.prog} --help`)\n")


def build_parser() -> argparse.ArgumentParser:
    from agilequad.version import __version__

    parser = _Parser(
        prog="agilequad",
        description=f"Train, evaluate and watch RL quadrotor pilots. Tasks: {task_names()}.",
    )
    parser.add_argument("--version", action="version", version=f"agilequad {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True, parser_class=_Parser)

    _add_train_command(sub)
    _add_judging_commands(sub)
    _add_pilot_commands(sub)
    _add_sweep_command(sub)
    _add_model_file_commands(sub)
    _add_zoo_command(sub)
    _add_visual_commands(sub)
    for sp in sub.choices.values():
        sp.set_defaults(subparser=sp)
    return parser


def _add_train_command(sub) -> None:
    p = sub.add_parser(
        "train",
        help="train a pilot with PPO (or SAC, TD3)",
        description="Train a pilot (PPO by default; --algo sac or td3). Writes a run folder with config, command, TensorBoard logs, "
        "checkpoints, model.zip and eval.json. Ctrl-C saves a checkpoint; --resume continues it.",
    )
    p.add_argument("task", nargs="?", type=task_type, help=f"task to learn: {task_names()}")
    p.add_argument(
        "--profile",
        default="default",
        choices=PROFILES,
        help="hyperparameter profile: 'default' (batched, tuned), 'report' (the report's setup), 'ctbr' "
        "(collective thrust + body rates at 50 Hz; the dive) or 'racer' (the slalom on any course)",
    )
    p.add_argument("--algo", default="ppo", choices=tuple(ALGORITHMS),
                   help="the algorithm: ppo (default; every bundled pilot's), sac or td3 (hover, dive, track)")  # fmt: skip
    p.add_argument("--timesteps", type=positive_int, help="env-steps to train (with --resume: how many more to train)")
    p.add_argument("--seed", type=int, default=0, help="random seed of the run (default 0)")
    p.add_argument("--n-envs", type=positive_int, help="number of batched drones (overrides the profile)")
    p.add_argument(
        "--reward-variant",
        help="reward table, one of the task's variants, e.g. default, report (overrides the profile)",
    )
    p.add_argument(
        "--hp",
        type=key_value,
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a hyperparameter, e.g. --hp learning_rate=1e-4 --hp n_epochs=10 (repeatable)",
    )
    p.add_argument("--out", type=Path, help="run folder (default runs/TASK-<timestamp>)")
    p.add_argument(
        "--resume",
        type=Path,
        metavar="RUN_DIR_OR_ZIP",
        help="continue a run folder's latest checkpoint, or a model zip",
    )
    p.add_argument(
        "--stop-at-success",
        type=float,
        metavar="RATE",
        help="stop early once an evaluation during training reaches this success rate (e.g. 0.98)",
    )
    add_vehicle_arg(p, "the airframe to train on (docs/vehicles.md; default: the report's vehicle)")
    p.add_argument(
        "--init-from",
        metavar="PILOT_OR_ZIP",
        help="start from a bundled pilot's (or a model zip's) weights and observation statistics; its exploration "
        "std too, unless --hp 'policy_kwargs={log_std_init: X, ...}' asks for another; a run that adds the dial, "
        "more observation_history, observation_filters or the airframe features gives the new inputs a zero weight, "
        "so it starts flying as the source",
    )
    p.add_argument(
        "--keep-checkpoints",
        type=positive_int,
        default=5,
        metavar="K",
        help="keep the K newest step checkpoints (default 5; latest.zip and model.zip always stay)",
    )
    p.add_argument("--threads", type=positive_int, help="threads for the learner (torch) and the simulator (numba); "
                   "default: torch's choice, and the CPUs this process may use")  # fmt: skip
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_train)


def _add_judging_commands(sub) -> None:
    """eval and robustness."""
    from agilequad.evaluation.evaluate import EVAL_SEED

    p = sub.add_parser(
        "eval",
        help="evaluate a pilot",
        description="Fly N episodes with independent seeds (deterministic policy, batched) and print the "
        "success rate with a 95 % Wilson interval, the mean return and the task metrics.",
    )
    p.add_argument("task", type=task_type, help=f"task: {task_names()}")
    add_model_args(p, controllers=True)
    p.add_argument("--episodes", type=positive_int, default=100, help="number of episodes (default 100)")
    p.add_argument("--seed", type=int, default=EVAL_SEED, help=f"first episode seed (default {EVAL_SEED})")
    p.add_argument("--json", metavar="FILE", help="also write the results (with per-episode rows) to FILE")
    p.add_argument("--reward-variant", help="score returns with this reward table (default: the model's own)")
    p.add_argument("--single", action="store_true", help="use one Gymnasium env per episode instead of the batch")
    add_flight_args(p)
    p.set_defaults(func=cmd_eval)

    from agilequad.evaluation.robustness import ROBUSTNESS_SEED

    p = sub.add_parser(
        "robustness",
        help="success under perturbed vehicles",
        description="Fly N episodes per condition: nominal, each perturbation alone (mass, motor thrust, inertia, "
        "motor lag, latency, sensor noise, wind), the milder levels together, and the randomisation presets. "
        "Prints success with 95 % Wilson intervals per condition.",
    )
    p.add_argument("task", type=task_type, help=f"task: {task_names()}")
    add_model_args(p, controllers=True)
    p.add_argument("--episodes", type=positive_int, default=200, help="episodes per condition (default 200)")
    p.add_argument("--seed", type=int, default=ROBUSTNESS_SEED, help=f"first episode seed (default {ROBUSTNESS_SEED})")
    p.add_argument("--json", metavar="FILE", help="also write every condition's results to FILE")
    p.add_argument("--plot", metavar="FILE", help="also draw a bar chart PNG")
    add_flight_args(p)
    p.set_defaults(func=cmd_robustness)


def _add_pilot_commands(sub) -> None:
    """tasks, pilots and export."""
    p = sub.add_parser(
        "tasks",
        help="list the registered tasks (the package's and plugins')",
        description="List every registered task: its env id, the package it comes from and what it is; "
        "--markdown NAME prints its reference section (features and options) from its declarations.",
    )
    p.add_argument("--markdown", type=task_type, metavar="TASK", help="print this task's reference section")
    p.set_defaults(func=cmd_tasks)

    p = sub.add_parser(
        "pilots",
        help="list the bundled pilots",
        description="List the bundled pilots with their task options and success, nominal and perturbed, from their cards.",
    )
    p.set_defaults(func=cmd_pilots)

    p = sub.add_parser(
        "export",
        help="export a pilot: ONNX, numpy .npz or a C99 header",
        description="Write a pilot with its observation normalisation and the mapping to newtons built in: "
        "input the raw observation, output 4 thrusts in newtons. npz loads with agilequad.deploy (numpy only).",
    )
    p.add_argument("--pilot", help="a bundled pilot's name (see `agilequad pilots`)")
    p.add_argument("--model", help="a model zip from `agilequad train`")
    p.add_argument("--format", required=True, choices=("onnx", "npz", "c", "crazyflie"),
                   help="onnx, npz, c (a .h header) or crazyflie (a firmware out-of-tree controller, .c; hover pilots)")  # fmt: skip
    p.add_argument("--out", required=True, help="output file: .onnx, .npz or .h")
    p.set_defaults(func=cmd_export)


def _add_sweep_command(sub) -> None:
    p = sub.add_parser(
        "sweep",
        help="seeds and hyperparameters on Ray Tune: every trial an agilequad train run",
        description="Train a grid of seeds x hyperparameter values with Ray Tune (locally, or on a cluster with "
        "--address), one CPU per trial. Each trial is a run folder under OUT/trials; at the end a summary table "
        "(time to 95 %, final success), summary.json, summary.png and the best model. Ctrl-C stops the trials, "
        "--resume OUT finishes them.",
    )
    p.add_argument("task", nargs="?", type=task_type, help=f"task: {task_names()}")
    p.add_argument("--seeds", help="seeds, e.g. 0-7 or 0,3,5 (default 0)")
    p.add_argument("--hp", type=key_value, action="append", default=[], metavar="KEY=V1,V2",
                   help="a hyperparameter and its values, e.g. --hp learning_rate=1e-4,3e-4 (repeatable)")  # fmt: skip
    p.add_argument("--timesteps", type=positive_int, help="env-steps per trial (default: the profile's)")
    p.add_argument("--profile", default="default", choices=PROFILES, help="training profile")
    p.add_argument("--algo", default="ppo", choices=tuple(ALGORITHMS), help="the algorithm every trial trains")
    p.add_argument("--n-envs", type=positive_int, help="batched drones per trial (default: the profile's)")
    p.add_argument("--out", type=Path, help="sweep folder (default sweeps/TASK)")
    p.add_argument("--address", help="a running Ray cluster's address (default: Ray on this machine)")
    p.add_argument("--stop-at-success", type=float, metavar="RATE",
                   help="end each trial at its first in-training evaluation at or above RATE (e.g. 0.95)")  # fmt: skip
    p.add_argument("--cpus-per-trial", type=positive_int, metavar="K",
                   help="CPUs (and torch threads) per trial, default 1; e.g. 2 for one training at a time on 2 cores")  # fmt: skip
    p.add_argument("--resume", type=Path, metavar="SWEEP_DIR", help="finish the unfinished trials of a sweep")
    p.set_defaults(func=cmd_sweep)


def _add_zoo_command(sub) -> None:
    p = sub.add_parser(
        "zoo-config",
        help="write our training profiles in rl-baselines3-zoo's format",
        description="Write the tasks' training profiles as an rl-baselines3-zoo hyperparameter file, for "
        "`python -m rl_zoo3.train --algo ppo --env agilequad/Dive-v0 --gym-packages agilequad -conf FILE`. "
        "A curriculum has no zoo equivalent: the last stage is written, with a comment.",
    )
    p.add_argument("tasks", nargs="*", type=task_type, help=f"tasks (default: all): {task_names()}")
    p.add_argument(
        "--profile",
        default="default",
        choices=tuple(name for name in PROFILES if name != "report"),
        help="profile (default 'default')",
    )
    p.add_argument("--out", help="output .yml file (default: print it)")
    p.set_defaults(func=cmd_zoo_config)


def _add_model_file_commands(sub) -> None:
    """``import`` (a plain SB3 model made a pilot) and ``compile`` (the simulator's kernels)."""
    p = sub.add_parser(
        "import",
        help="make an agilequad model file of a plain SB3 or rl-zoo3 model",
        description="Turn a model zip saved by plain Stable-Baselines3 or rl-baselines3-zoo into an agilequad model "
        "file that eval, robustness, plot, video, replay and export take. Nothing in the model is unpickled; its "
        "spaces are checked against the task's env and the action mapping is inferred from its action space. "
        "Metadata schema: docs/model-files.md.",
    )
    p.add_argument("model", type=Path, help="the SB3 model .zip (zoo: logs/ppo/ENV_1/ENV.zip)")
    p.add_argument("--task", required=True, type=task_type, help=f"the task it was trained on: {task_names()}")
    p.add_argument("--vecnormalize", metavar="FILE", help="the VecNormalize statistics it was trained with (zoo: "
                   "logs/ppo/ENV_1/ENV/vecnormalize.pkl; a pickle, read only with --trust-pickle), or 'none'")  # fmt: skip
    p.add_argument(
        "--trust-pickle", action="store_true", help="read the --vecnormalize pickle (only for a file you made)"
    )
    p.add_argument(
        "--env-kwargs", metavar="JSON", help="the env options it was trained with, e.g. '{\"action_history\": 2}'"
    )
    p.add_argument("--out", required=True, help="the agilequad model file to write (.zip)")
    p.set_defaults(func=cmd_import)

    p = sub.add_parser(
        "compile",
        help="compile the simulator's kernels once (make does it at set-up)",
        description="Compile and cache every numba kernel the envs use, so that no later run waits for it "
        "(about two minutes on two cores; a cache that is already warm takes seconds).",
    )
    p.set_defaults(func=cmd_compile)


def _add_visual_commands(sub) -> None:
    from agilequad.cli import agility, visual

    visual.add_commands(sub)
    agility.add_commands(sub)


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args, extras = parser.parse_known_args(argv)
    if extras:  # name the subcommand whose --help lists its options
        args.subparser.error(f"unrecognized arguments: {' '.join(extras)}")
    args.argv = list(sys.argv[1:] if argv is None else argv)
    try:
        return int(args.func(args) or 0)
    except UserError as exc:
        print(f"agilequad: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("agilequad: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
