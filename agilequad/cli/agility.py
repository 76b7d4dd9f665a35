"""CLI commands that judge pilots against references: ``optimal`` (a task's time-optimal manoeuvre),
``pareto`` (a dial pilot's speed-safety trade-off against it) and ``leaderboard`` (every pilot and
controller of a task, side by side)."""

from __future__ import annotations

import json
from pathlib import Path

from agilequad.cli.common import (
    CLIError,
    add_model_args,
    add_vehicle_arg,
    check_output_folder,
    positive_int,
    resolve_model,
    task_type,
    with_course,
)


def solve_task(task: str, course: str | None, seed: int | None, vehicle: str | None = None, upright: bool = False):
    """The time-optimal solution of ``task`` (hover: from episode ``seed``'s start; dive: from
    that start, or from rest at 20 m; slalom: ``course``, drawn for ``seed`` if random, scaled to
    the airframe) for ``vehicle``'s airframe: its rigid body, thrust limit, gyro limit and motor
    lag (the faster of rising and falling, so that the time stays a bound). The dive is solved
    upright and rolled over, and the faster kept, unless ``upright``."""
    from agilequad.evaluation import optimal
    from agilequad.evaluation.evaluate import EVAL_SEED
    from agilequad.tasks.registry import TASKS

    if task not in optimal.OPTIMAL_TASKS:
        raise CLIError(f"no time-optimal problem for {task}; tasks: {', '.join(optimal.OPTIMAL_TASKS)}")
    if course is not None:
        with_course(task, {}, course)  # refuses --course for tasks without courses, and missing files
    vehicle_kw = optimal.airframe_options(vehicle)
    dive_kw = {"inverted": False} if upright else {}
    if task == "hover" or (task == "dive" and seed is not None):
        from agilequad.envs import make_batch

        sim = make_batch(task, 1, vehicle=vehicle)
        sim.seed([EVAL_SEED if seed is None else seed])
        sim.reset()
        if task == "hover":
            o = TASKS["hover"].Options()
            return optimal.solve_hover(sim.states[0].copy(), sim.episode["setpoint"][0], tolerance_m=o.tolerance_m,
                                       tolerance_speed_mps=o.tolerance_speed_mps,
                                       tolerance_tilt_deg=o.tolerance_tilt_deg, ground_m=o.ground_altitude_m,
                                       **vehicle_kw)  # fmt: skip
        return optimal.solve_dive(float(sim.states[0, 2]), start_xy=tuple(sim.states[0, :2]), **dive_kw, **vehicle_kw)
    if task == "dive":
        return optimal.solve_dive(**dive_kw, **vehicle_kw)
    if task == "flip":
        return optimal.solve_flip(**vehicle_kw)
    resolved = None if course in (None, "report") else (course if course == "random" else str(Path(course).resolve()))
    gates, start = optimal.course_of(resolved, EVAL_SEED if seed is None else seed, vehicle)
    return optimal.solve_course(gates, start, **vehicle_kw)


def cmd_optimal(args) -> int:
    check_output_folder(args.out, "--out")
    out = Path(args.out or f"optimal/{args.task}")
    if args.upright and args.task != "dive":
        raise CLIError("--upright is for the dive: the other tasks have one optimum to find")
    solution = solve_task(args.task, args.course, args.seed, args.vehicle, args.upright)
    d = solution.details
    print(f"{args.task}: time-optimal {solution.time_s:.3f} s ({solution.status}; IPOPT {solution.iterations} "
          f"iterations, {solution.solve_s:.1f} s; {len(solution.thrusts)} intervals)")  # fmt: skip
    if "closed_form_into_set_s" in d:
        print(f"  1-D closed form from {d['start_z_m']:.2f} m: {d['closed_form_into_set_s']:.3f} s into the "
              f"success set, {d['closed_form_rest_s']:.3f} s to rest at the target")  # fmt: skip
    if "inverted_s" in d:
        print(f"  upright (free fall, then braking): {d['upright_s']:.3f} s; rolled over, thrusting downwards: "
              f"{d['inverted_s']:.3f} s")  # fmt: skip
    if "point_mass_s" in d:
        print(f"  point mass through the same openings (less {d['margin_m']:.2f} m): {d['point_mass_s']:.3f} s")
    if "turn_360_s" in d:
        print(f"  360° reached at {d['turn_360_s']:.3f} s")
    for f in solution.save(out):
        print(f"wrote {f}")
    if not solution.success:
        raise CLIError(f"IPOPT did not converge ({solution.status}); the files hold where it stopped")
    return 0


def cmd_pareto(args) -> int:
    from agilequad.evaluation import Pilot
    from agilequad.evaluation.agility import pareto, pareto_table, plot_pareto

    check_output_folder(args.out, "--out")
    path = resolve_model(args.task, args.model, args.pilot)
    pilot = Pilot.load(path, expect_task=args.task)
    if not pilot.dial:
        raise CLIError(f"{path} is not a dial pilot (trained without the speed-safety dial); pareto needs one")
    env_kwargs = with_course(args.task, dict(pilot.env_kwargs), args.course)
    print(f"model: {path}; {args.episodes} episodes per row, seeds {args.seed}..{args.seed + args.episodes - 1}")

    def progress(row):
        print(f"  aggressiveness {row.aggressiveness:g}, {row.condition}: success {100 * row.success_rate:.0f} %, "
              f"time {row.time_s:.2f} s, {row.ratio:.2f}× the optimum", flush=True)  # fmt: skip

    rows = pareto(args.task, pilot, env_kwargs, args.episodes, args.seed, progress=progress)
    print()
    print(pareto_table(rows))
    out = Path(args.out or f"pareto/{args.task}")
    out.mkdir(parents=True, exist_ok=True)
    data = {"model": str(path), "task": args.task, "episodes": args.episodes, "seed": args.seed,
            "rows": [r.to_dict() for r in rows]}  # fmt: skip
    (out / "pareto.json").write_text(json.dumps(data, indent=1))
    (out / "pareto.md").write_text(pareto_table(rows) + "\n")
    plot_pareto(rows, out / "pareto.png", f"{args.task}: speed against success")
    for name in ("pareto.json", "pareto.md", "pareto.png"):
        print(f"wrote {out / name}")
    return 0


def cmd_leaderboard(args) -> int:
    import os
    import platform
    import time

    from agilequad.control import CONTROLLERS
    from agilequad.evaluation import leaderboard
    from agilequad.files import atomic_write_bytes, write_section

    tasks = [args.task] if args.task else list(leaderboard.METRICS)
    if args.task is not None and args.task not in leaderboard.METRICS:
        raise CLIError(f"no leaderboard for {args.task}; tasks: {', '.join(leaderboard.METRICS)}")
    out = Path(args.json)
    data = json.loads(out.read_text()) if out.exists() else {"tasks": {}}
    data["machine"] = f"{platform.machine()}, {os.cpu_count()} CPU cores"
    if args.note is not None:
        data["note"] = args.note
    for task in tasks:
        if args.cards_only:
            if task not in data["tasks"]:
                raise CLIError(f"--cards-only: {out} has no measured {task} leaderboard to keep; measure it first")
            print(f"{task}: reading the pilots' cards, keeping the other rows of {out}", flush=True)
            data["tasks"][task] = leaderboard.refresh_pilots(task, data["tasks"][task])
        else:
            print(f"{task}: measuring {', '.join(CONTROLLERS)} and reading the pilots' cards", flush=True)
            data["tasks"][task] = leaderboard.measure(task, tuple(CONTROLLERS), args.episodes, args.robustness_episodes)
        data["tasks"] = {t: data["tasks"][t] for t in leaderboard.METRICS if t in data["tasks"]}
        if not args.cards_only or "date" not in data:  # the last measurement's: reading cards measures nothing
            data["date"] = time.strftime("%Y-%m-%d")
        # after every task, so that an interrupted measurement keeps what it measured
        atomic_write_bytes(out, (json.dumps(leaderboard.plain(data), indent=1) + "\n").encode())
    print(f"wrote {out}")
    if args.markdown:
        write_section(Path(args.markdown), "leaderboard", leaderboard.render(data))
        print(f"wrote {args.markdown}")
    else:
        print(leaderboard.render(data))
    return 0


def add_commands(sub) -> None:
    from agilequad.cli.common import COURSE_HELP
    from agilequad.evaluation.evaluate import EVAL_SEED

    p = sub.add_parser(
        "optimal", help="the time-optimal manoeuvre of a task (full dynamics, CasADi + IPOPT)",
        description="Solve the task's minimum-time manoeuvre of the vehicle as a nonlinear program (rigid body, "
        "quaternion, motor thrusts in [0, F_max], the gyro limit, the task's start and success set) and write "
        "its time, states and thrusts (optimal.npz, optimal.csv, optimal.json). Needs `pip install "
        "'agilequad[optimal]'`.",
    )  # fmt: skip
    p.add_argument("task", type=task_type, help="hover, flip, dive or slalom")
    p.add_argument("--course", metavar="FILE", help=COURSE_HELP)
    p.add_argument("--seed", type=int, help="hover, dive and random courses: the start (and course) of this "
                   f"episode seed (default {EVAL_SEED}; the dive without it: from rest at 20 m)")  # fmt: skip
    p.add_argument("--out", help="output folder (default ./optimal/TASK)")
    add_vehicle_arg(p, "the airframe whose time-optimal manoeuvre is solved (default: report)")
    p.add_argument("--upright", action="store_true",
                   help="the dive: only the upright descent (free fall, then braking), as its reward asks, not "
                   "rolled over and thrusting downwards")  # fmt: skip
    p.set_defaults(func=cmd_optimal)

    p = sub.add_parser(
        "pareto", help="a dial pilot's speed against its success, beside the time-optimal reference",
        description="Fly a dial pilot at aggressiveness 0, 0.25, 0.5, 0.75 and 1, on the nominal vehicle and under "
        "`realistic`, and write a table and a plot of time against success with the optimum's time as a line.",
    )  # fmt: skip
    p.add_argument("task", type=task_type, help="flip, dive or slalom")
    add_model_args(p)
    p.add_argument("--episodes", type=positive_int, default=100, help="episodes per row (default 100)")
    p.add_argument("--seed", type=int, default=EVAL_SEED, help=f"first episode seed (default {EVAL_SEED})")
    p.add_argument("--course", metavar="FILE", help=COURSE_HELP)
    p.add_argument("--out", help="output folder (default ./pareto/TASK)")
    p.set_defaults(func=cmd_pareto)

    p = sub.add_parser(
        "leaderboard", help="every pilot and controller of a task, side by side",
        description="Per task, one row per method: each bundled RL pilot (at each setting of its dial), each "
        "classical controller (measured now: 100 evaluation episodes, 200 per robustness condition; the MPC 20 "
        "and 20), each SAC or TD3 run of docs/time_to_success.json. Columns: "
        "success nominal and under `realistic`, the task's time, the worst single perturbation, training and "
        "inference cost. Writes the JSON and, with --markdown, the page's marked section.",
    )  # fmt: skip
    p.add_argument("task", nargs="?", help="one task (default: every task of the leaderboard); others keep their rows")
    p.add_argument("--json", default="leaderboard.json", help="the data, read and updated (default ./leaderboard.json)")
    p.add_argument("--markdown", metavar="FILE", help="write the tables into FILE's <!-- leaderboard --> section")
    p.add_argument("--episodes", type=positive_int, default=100, help="controllers' evaluation episodes (default 100)")
    p.add_argument("--robustness-episodes", type=positive_int, default=200, help="per condition (default 200)")
    p.add_argument("--note", help="what else ran on the machine meanwhile, printed under the tables")
    p.add_argument("--cards-only", action="store_true",
                   help="measure nothing: read the pilots' rows from their cards again (after a pilot ships) and "
                   "the SAC and TD3 runs' from docs/time_to_success.json, and keep the controllers' rows as they "
                   "were measured")  # fmt: skip
    p.set_defaults(func=cmd_leaderboard)
