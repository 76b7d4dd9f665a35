"""CLI commands that make pictures: plot, plot-training, video, replay and demo."""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from agilequad.cli.common import (
    CLIError,
    add_flight_args,
    add_model_args,
    check_output_file,
    check_output_folder,
    flight_options,
    load_flier,
    positive_int,
    task_type,
)


def _fly(task: str, model, seed: int, max_steps: int | None = None, flight=None, pilot=None, controller=None,
         gains=None):  # fmt: skip
    """Fly one deterministic episode of the pilot or controller (``flight``: the parsed
    ``--course`` and ``--aggressiveness``, or None); returns (its label, result, Episode, dt)."""
    from agilequad.envs import make_batch
    from agilequad.evaluation import evaluate
    from agilequad.tasks.presentation import Episode

    path, pilot = load_flier(task, model, pilot, controller, gains)
    env_kwargs = (
        dict(pilot.env_kwargs) if flight is None else flight_options(task, dict(pilot.env_kwargs), flight, pilot)
    )
    if max_steps is not None:
        env_kwargs["max_episode_steps"] = max_steps
    result, traj = evaluate(task, pilot, 1, seed, env_kwargs, record=True)
    sim = make_batch(task, 1, **env_kwargs)
    return path, result, Episode(sim.task, traj), sim.dt


def _quiet_pybullet() -> None:
    from agilequad.scene import import_pybullet

    import_pybullet(quiet=True)  # the CLI owns its process: hide pybullet's build banner


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT such as 480x360, got {text!r}") from None
    if w < 16 or h < 16 or w > 4096 or h > 4096:
        raise argparse.ArgumentTypeError(f"frame size must be between 16 and 4096 pixels, got {text!r}")
    return w, h


def cmd_plot(args) -> int:
    from agilequad.figures.plots import plot_episode

    check_output_folder(args.out, "--out")
    optimal = None
    if args.optimal is not None:
        from agilequad.evaluation.optimal import load_solution

        optimal = load_solution(Path(args.optimal))  # before flying: a missing file is named at once
    path, result, ep, _ = _fly(args.task, args.model, args.seed, flight=args, pilot=args.pilot,
                               controller=args.controller, gains=args.gains)  # fmt: skip
    files = plot_episode(ep, Path(args.out))
    if optimal is not None:
        from agilequad.evaluation.agility import AGILITY_METRIC
        from agilequad.figures.plots import plot_versus_optimal

        pilot_time = result.metrics.get(AGILITY_METRIC.get(args.task, ""), None)
        files.append(plot_versus_optimal(ep, optimal, Path(args.out) / f"{args.task}_vs_optimal.png", pilot_time))
    print(f"model: {path}; episode seed {args.seed}: success {result.successes == 1}")
    for f in files:
        print(f"wrote {f}")
    return 0


def cmd_plot_training(args) -> int:
    from agilequad.figures.plots import plot_training

    run_dir = Path(args.run_dir)
    if not run_dir.is_dir():
        raise CLIError(f"run folder not found: {run_dir}")
    check_output_file(args.out, "--out", (".png",))
    try:
        print(f"wrote {plot_training(run_dir, args.out, args.title)}")
    except FileNotFoundError as exc:
        raise CLIError(str(exc)) from None
    return 0


def cmd_video(args) -> int:
    from agilequad.figures.video import VIDEO_SUFFIXES, episode_frames, write_video

    check_output_file(args.out, "--out", VIDEO_SUFFIXES)
    _quiet_pybullet()
    path, result, ep, dt = _fly(args.task, args.model, args.seed, args.max_steps, args, args.pilot, args.controller,
                                args.gains)  # fmt: skip
    w, h = args.size
    out = write_video(episode_frames(ep, dt, w, h, not args.no_overlay), Path(args.out), 1.0 / dt)
    print(f"model: {path}; {len(ep.states)} frames at {1 / dt:.0f} fps; success {result.successes == 1}")
    print(f"wrote {out}")
    return 0


def _replay_record(task: str, label: str, result, ep):
    from agilequad.figures.replay import episode_record

    key, fmt = ep.task.presentation.key_metric
    value = result.metrics.get(key, float("nan"))
    return episode_record(label, ep, bool(result.successes), fmt.format(value) if value == value else "")


def cmd_replay(args) -> int:
    from agilequad.figures.replay import write_replay

    check_output_file(args.out, "--out", (".html",))
    sources = [("model", m) for m in args.model or []] + [("pilot", p) for p in args.pilot or []]
    sources += [("controller", c) for c in args.controller or []]
    if not sources:
        sources = [("pilot", None)]
    if args.gains is not None and not args.controller:
        raise CLIError("--gains goes with --controller NAME")
    records = []
    for kind, value in sources:
        model, pilot, controller = (value if kind == k else None for k in ("model", "pilot", "controller"))
        for k in range(args.episodes):
            seed = args.seed + k
            gains = args.gains if controller else None
            path, result, ep, _ = _fly(args.task, model, seed, args.max_steps, args, pilot, controller, gains)
            label = {"model": Path(path).stem, "controller": path}.get(kind, pilot or args.task)
            if len(sources) > 1 and kind == "model" and sum(s[0] == "model" for s in sources) > 1:
                label = str(Path(path).parent.name + "/" + Path(path).stem)
            records.append(
                _replay_record(args.task, label + (f" seed {seed}" if args.episodes > 1 else ""), result, ep)
            )
            print(f"{label}: episode seed {seed}: success {result.successes == 1}", flush=True)
    out = write_replay(Path(args.out), f"agilequad replay: {args.task}", records)
    print(f"wrote {out} ({out.stat().st_size / 1024:.0f} KiB; open it in a browser, no network needed)")
    return 0


def cmd_demo(args) -> int:
    from agilequad.figures.plots import plot_episode
    from agilequad.figures.replay import write_replay
    from agilequad.figures.video import episode_frames, write_video
    from agilequad.pilots import pilot_path

    missing = [t for t in args.tasks if not pilot_path(t).exists()]
    if missing:
        raise CLIError(
            f"bundled pilot missing for {', '.join(missing)} ({pilot_path(missing[0])}); reinstall agilequad"
        )
    check_output_folder(args.out, "--out")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if not args.no_video:
        _quiet_pybullet()
    t0 = time.perf_counter()
    rows = []
    for task in args.tasks:
        path, result, ep, dt = _fly(task, None, args.seed, args.max_steps)
        folder = out / task
        files = plot_episode(ep, folder)
        if not args.no_video:
            w, h = args.size
            files.append(write_video(episode_frames(ep, dt, w, h), folder / f"{task}.mp4", 1.0 / dt))
        files.append(write_replay(folder / f"{task}.html", f"agilequad replay: {task}",
                                  [_replay_record(task, task, result, ep)]))  # fmt: skip
        key, fmt = ep.task.presentation.key_metric
        value = result.metrics.get(key, float("nan"))
        rows.append(
            {
                "task": task,
                "success": bool(result.successes),
                "key": fmt.format(value) if value == value else f"{key}: n/a",
                "steps": int(result.mean_length),
                "files": [str(f) for f in files],
            }
        )
        print(f"{task}: done ({len(files)} files in {folder})", flush=True)
    elapsed = time.perf_counter() - t0
    print()
    print(f"{'task':<8} {'success':<8} {'steps':>5}  {'metric':<26} files")
    for r in rows:
        print(
            f"{r['task']:<8} {'yes' if r['success'] else 'no':<8} {r['steps']:>5}  {r['key']:<26} {Path(r['files'][0]).parent}/"
        )
        for f in r["files"]:
            print(f"{'':<51}{Path(f).name}")
    print(f"\ndemo finished in {elapsed:.1f} s; files in {out}/")
    (out / "summary.json").write_text(json.dumps({"seconds": elapsed, "episodes": rows}, indent=1))
    return 0


def add_commands(sub) -> None:
    from agilequad.evaluation.evaluate import EVAL_SEED
    from agilequad.pilots import pilot_path
    from agilequad.tasks.registry import TASKS

    names = ", ".join(TASKS)
    p = sub.add_parser("plot", help="plot one episode of a pilot",
                       description="Fly one evaluation episode and save the report's figures as PNGs.")  # fmt: skip
    p.add_argument("task", type=task_type, help=names)
    add_model_args(p, controllers=True)
    p.add_argument("--out", default="plots", help="output folder (default ./plots)")
    p.add_argument("--seed", type=int, default=EVAL_SEED, help="episode seed")
    add_flight_args(p)
    p.add_argument("--optimal", metavar="DIR", help="also plot the flight beside a time-optimal one (a folder or "
                   "optimal.npz written by `agilequad optimal`)")  # fmt: skip
    p.set_defaults(func=cmd_plot)

    p = sub.add_parser("plot-training", help="learning curves of a run",
                       description="Plot return and success rate over env-steps from a run's TensorBoard logs.")  # fmt: skip
    p.add_argument("run_dir", help="run folder written by `agilequad train`")
    p.add_argument("--out", help="PNG path (default RUN_DIR/learning_curves.png)")
    p.add_argument("--title", help="figure title (default: the run folder's name)")
    p.set_defaults(func=cmd_plot_training)

    p = sub.add_parser("video", help="render an episode to MP4 or GIF",
                       description="Render one episode with pybullet (headless) at real-time frame rate.")  # fmt: skip
    p.add_argument("task", type=task_type, help=names)
    add_model_args(p, controllers=True)
    p.add_argument("--out", required=True, help="output file, .mp4 or .gif")
    p.add_argument("--seed", type=int, default=EVAL_SEED, help="episode seed")
    p.add_argument("--size", type=_size, default=(480, 360), help="frame size WIDTHxHEIGHT (default 480x360)")
    p.add_argument("--max-steps", type=positive_int, help="cut the episode after this many steps")
    p.add_argument("--no-overlay", action="store_true", help="no time/progress/thrust overlay")
    add_flight_args(p)
    p.set_defaults(func=cmd_video)

    p = sub.add_parser(
        "replay", help="an interactive 3D replay: one self-contained HTML file",
        description="Fly episodes and write one HTML page (opens offline) with a 3D scene of the drones, their "
        "trails and the scenery, a time slider, play/pause and speed, and thrusts and the task's quantities "
        "against time. Several --model/--pilot (and --episodes) are compared in one page.",
    )  # fmt: skip
    p.add_argument("task", type=task_type, help=names)
    p.add_argument("--model", action="append", help="a model zip (repeatable)")
    p.add_argument("--pilot", action="append", help="a bundled pilot by name (repeatable; default: TASK's)")
    p.add_argument(
        "--controller",
        action="append",
        metavar="NAME",
        help="a classical controller (repeatable): cascade or geometric (docs/baselines.md)",
    )
    p.add_argument("--gains", metavar="FILE", help="with --controller: a YAML/JSON file of gains")
    p.add_argument("--out", required=True, help="output file, .html")
    p.add_argument("--seed", type=int, default=EVAL_SEED, help="first episode seed")
    p.add_argument("--episodes", type=positive_int, default=1, help="episodes per pilot (seeds SEED, SEED+1, ...)")
    p.add_argument("--max-steps", type=positive_int, help="cut episodes after this many steps")
    add_flight_args(p)
    p.set_defaults(func=cmd_replay)

    p = sub.add_parser("demo", help="fly the bundled pilots: plots, videos, replays and a summary",
                       description="Fly one episode of each bundled pilot and write plots, a video and an "
                       "interactive HTML replay per task.")  # fmt: skip
    p.add_argument("--out", default="agilequad-demo", help="output folder (default ./agilequad-demo)")
    shipped = [t for t in TASKS if pilot_path(t).exists()]  # a plugin's task may ship no pilot
    p.add_argument("--tasks", nargs="+", type=task_type, default=shipped,
                   help=f"tasks to fly (default: those with a bundled pilot, {', '.join(shipped)})")  # fmt: skip
    p.add_argument("--seed", type=int, default=EVAL_SEED, help="episode seed")
    p.add_argument("--size", type=_size, default=(480, 360), help="video frame size (default 480x360)")
    p.add_argument("--max-steps", type=positive_int, help="cut episodes short (for quick checks)")
    p.add_argument("--no-video", action="store_true", help="plots only")
    p.set_defaults(func=cmd_demo)
