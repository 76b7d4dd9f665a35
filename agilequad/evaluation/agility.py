"""How near the vehicle's limit a pilot flies: its times beside the time-optimal references, and a
dial pilot's speed-safety trade-off (its Pareto table).

A time is quoted as a ratio to the full-dynamics optimum of the same start and course
(:mod:`agilequad.evaluation.optimal`): per episode for the dive (its start altitude varies) and
for random courses (each episode draws its own), once for the flip and a fixed course.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from agilequad.envs.factory import task_options
from agilequad.errors import UserError
from agilequad.evaluation.evaluate import EVAL_SEED, EvalResult, evaluate

DIAL_SETTINGS = (0.0, 0.25, 0.5, 0.75, 1.0)
"""The settings ``agilequad pareto`` flies."""
CONDITIONS = ("nominal", "realistic")
"""The vehicle as designed, and realism's ``realistic`` preset (docs/robustness.md)."""
AGILITY_METRIC = {"dive": "time_to_target_s", "flip": "turn_time_s", "slalom": "course_time_s"}
"""The time each dial task is judged on: the dive's to the success set, the flip's to 360° (when
φ_cum crossed it, within the control step: the optimum's time is continuous), the slalom's
through the last gate."""


def _reference_starts(task: str, env_kwargs: dict[str, Any], episodes: int, seed: int):
    """What each evaluation episode starts from, as the evaluation draws it (drone i: seed + i),
    and the task as the env built it (fitted to its airframe)."""
    from agilequad.envs import make_batch

    sim = make_batch(task, episodes, **{k: v for k, v in env_kwargs.items() if k not in ("realism", "aggressiveness")})
    sim.seed([seed + i for i in range(episodes)])
    sim.reset()
    return [{"state": sim.states[i].copy(), **sim.episode_data(i)} for i in range(episodes)], sim.task


def reference_times(
    task: str, env_kwargs: dict[str, Any], episodes: int, seed: int = EVAL_SEED, upright: bool = True
) -> np.ndarray:
    """The time-optimal time (s) of each evaluation episode's start and course, for the airframe
    of ``env_kwargs`` (its ``vehicle``; the report's without one).

    - dive: upright, as its reward asks (`inverted` costs 150 a step at both ends of the dial):
      the 1-D closed form into the success set from the episode's start altitude (the
      full-dynamics upright solve equals it to 1e-3 s, tests/test_optimal.py); an airframe with
      lagging motors has no closed form, so each start is solved with the full dynamics, upright.
      Rolling over and thrusting downwards is faster (docs/agility.md: 1.93 s from 20 m): with
      ``upright=False`` each start is solved both ways and the faster kept;
    - flip: the full-dynamics roll, ending level within the recovery tolerances (one solve);
    - slalom: the full-dynamics course from the course's start (one solve per distinct course).
    """
    from agilequad.evaluation import optimal
    from agilequad.tasks.registry import task_class

    vehicle = env_kwargs.get("vehicle")
    frame = optimal.airframe_options(vehicle) if vehicle is not None else {}
    if task == "flip":
        options = task_class(task)(**task_options(env_kwargs)).options
        if options.axis != "roll" or options.turns != 1:
            raise UserError("the flip's time-optimal reference is for one roll (axis roll, turns 1)")
        return np.full(episodes, optimal.solve_flip(direction=options.direction, **frame).time_s)
    if task not in ("dive", "slalom"):
        raise UserError(
            f"no time-optimal reference for {task}'s pilots; the dial tasks are {', '.join(AGILITY_METRIC)}"
        )
    starts, built = _reference_starts(task, env_kwargs, episodes, seed)
    options = built.options
    if task == "dive":
        tz = options.target[2]
        if not upright or frame.get("motor_tau_s", 0.0) > 0.0:  # no closed form: a solve per start
            return np.array([
                optimal.solve_dive(s["state"][2], options.target, zone_half_height_m=options.zone_half_height_m,
                                   zone_radius_m=options.zone_radius_m,
                                   max_vertical_speed_mps=options.max_vertical_speed_mps,
                                   start_xy=tuple(s["state"][:2]), inverted=False if upright else None,
                                   **frame).time_s
                for s in starts
            ])  # fmt: skip
        t_w = frame["params"].max_thrust_factor if frame else 3.0
        return np.array([
            optimal.descent_time(s["state"][2] - tz - options.zone_half_height_m, t_w,
                                 end_speed_mps=options.max_vertical_speed_mps)
            for s in starts
        ])  # fmt: skip
    start = np.array(built.start, float)  # the course's start, as flown; episodes hover near it
    solved: dict[bytes, float] = {}
    times = []
    for s in starts:
        gates = s["gates"][: int(s["n_gates"])]
        key = gates.tobytes()
        if key not in solved:
            solution = optimal.solve_course(gates, start, **frame)
            solved[key] = solution.time_s if solution.success else math.nan
        times.append(solved[key])
    return np.array(times)


@dataclass
class ParetoRow:
    aggressiveness: float
    condition: str
    episodes: int
    success_rate: float
    success_ci95: tuple[float, float]
    time_s: float
    """Mean of the task's time over the successful episodes."""
    optimum_s: float
    """Mean of the time-optimal reference over the same episodes."""
    ratio: float
    """Median over the successful episodes of time / that episode's optimum."""

    def to_dict(self) -> dict[str, Any]:
        return {k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in asdict(self).items()}


def agility_row(task: str, result: EvalResult, references: np.ndarray, dial: float, condition: str) -> ParetoRow:
    """One row of the table from an evaluation (with per-episode rows) and each episode's optimum."""
    metric = AGILITY_METRIC[task]
    times = np.array([r.get(metric, math.nan) for r in result.per_episode], float)
    ok = np.array([bool(r.get("success")) for r in result.per_episode]) & np.isfinite(times)
    ratio = float(np.median(times[ok] / references[ok])) if ok.any() else math.nan
    return ParetoRow(
        aggressiveness=dial, condition=condition, episodes=result.episodes, success_rate=result.success_rate,
        success_ci95=tuple(result.success_ci95), time_s=float(times[ok].mean()) if ok.any() else math.nan,
        optimum_s=float(references[ok].mean()) if ok.any() else float(np.nanmean(references)), ratio=ratio,
    )  # fmt: skip


def pareto(task: str, pilot, env_kwargs: dict[str, Any] | None = None, episodes: int = 100, seed: int = EVAL_SEED,
           settings=DIAL_SETTINGS, conditions=CONDITIONS, progress=None) -> list[ParetoRow]:  # fmt: skip
    """Fly a dial pilot at each setting, nominal and under ``realistic``: success and time against
    the optimum. ``progress(row)`` is called after each row."""
    env_kwargs = dict(pilot.env_kwargs if env_kwargs is None else env_kwargs)
    if "aggressiveness" not in env_kwargs:
        raise UserError("pareto flies a dial pilot (trained with the speed-safety dial); this pilot has none")
    references = reference_times(task, env_kwargs, episodes, seed)
    rows = []
    for dial in settings:
        for condition in conditions:
            kwargs = {
                **env_kwargs,
                "aggressiveness": float(dial),
                "realism": None if condition == "nominal" else condition,
            }
            row = agility_row(task, evaluate(task, pilot, episodes, seed, kwargs), references, float(dial), condition)
            rows.append(row)
            if progress is not None:
                progress(row)
    return rows


def pareto_table(rows: list[ParetoRow]) -> str:
    """The rows as a Markdown table."""
    lines = [
        "| aggressiveness | vehicle | success | time, s | optimum, s | ratio (median) |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for r in rows:
        lo, hi = r.success_ci95
        time = "n/a" if math.isnan(r.time_s) else f"{r.time_s:.2f}"
        ratio = "n/a" if math.isnan(r.ratio) else f"{r.ratio:.2f}×"
        lines.append(
            f"| {r.aggressiveness:g} | {r.condition} | {100 * r.success_rate:.0f} % [{100 * lo:.0f}-{100 * hi:.0f}] "
            f"| {time} | {r.optimum_s:.2f} | {ratio} |"
        )
    return "\n".join(lines)


def plot_pareto(rows: list[ParetoRow], path, title: str):
    """Time against success, one line per vehicle condition, labelled by setting; the optimum as a line."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7, 4.5))
    ax = fig.subplots()
    for condition, colour in zip(CONDITIONS, ("tab:blue", "tab:orange")):
        mine = [r for r in rows if r.condition == condition]
        if not mine:
            continue
        ax.plot([r.time_s for r in mine], [100 * r.success_rate for r in mine], "o-", color=colour, label=condition)
        for k, r in enumerate(mine):  # settings labelled above and below in turn, so that close points stay legible
            if not math.isnan(r.time_s):
                ax.annotate(f"{r.aggressiveness:g}", (r.time_s, 100 * r.success_rate), xytext=(-4, 6 if k % 2 else -12),
                            textcoords="offset points", fontsize=8, color=colour)  # fmt: skip
    optimum = float(np.nanmean([r.optimum_s for r in rows]))
    ax.axvline(optimum, color="k", ls="--", lw=1, label=f"time-optimal {optimum:.2f} s")
    lowest = min((100 * r.success_rate for r in rows), default=0.0)
    ax.set(xlabel="time, s (mean over successful episodes)", ylabel="success, %", title=title,
           ylim=(max(-3.0, lowest - 10.0), 103))  # fmt: skip
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return path


__all__ = ["AGILITY_METRIC", "DIAL_SETTINGS", "ParetoRow", "agility_row", "pareto", "pareto_table", "plot_pareto",
           "reference_times"]  # fmt: skip
