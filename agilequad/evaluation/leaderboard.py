"""The leaderboard: per task, one row per method (each RL pilot at each setting of its dial, each
classical controller), judged the same way (docs/leaderboard.md).

Columns: success on the nominal vehicle (the evaluation seeds) and under ``realistic``, the task's
time, the worst single perturbation of the robustness bar, training cost (env-steps and
wall-clock) and inference cost (µs per step for one drone, in Python on this machine).

The pilots' figures come from their cards (measured when they shipped, the same commands); the
controllers' are measured here, by the same evaluation and robustness functions.
"""

from __future__ import annotations

import json
import math
import statistics
import time
from pathlib import Path
from typing import Any

import numpy as np

from agilequad.evaluation.evaluate import evaluate
from agilequad.evaluation.robustness import BAR, SHORT, robustness

METRICS = {
    "hover": ("first_in_tolerance_s", "first within tolerance [s]"),
    "dive": ("time_to_target_s", "time to target [s]"),
    "flip": ("turn_time_s", "time to 360° [s]"),
    "slalom": ("course_time_s", "course time, the report's course [s]"),
    "track": ("rms_error_m", "RMS position error, 0.5-1.5 m/s [m]"),
}
"""Each task's figure of merit, lower is better: a time, or the track's error."""

PILOTS = {
    "hover": ("hover",),
    "dive": ("dive", "dive-ctbr"),
    "flip": ("flip", "flip-ctbr"),
    "slalom": ("slalom", "racer"),
    "track": ("track",),
}
"""The bundled pilots that fly each task as its leaderboard poses it (the variants with other
manoeuvres, the pitch and double flips, are not the same task)."""


TASK_OPTIONS = {"track": {"speed_mps": 1.0, "speed_spread_mps": 0.5}}
"""Task options every method of a task's leaderboard flies (the track pilot's speeds)."""

FEWER = {"mpc": 20}
"""Controllers measured on fewer episodes (this many, nominal and per robustness condition): the
MPC solves a program per drone and step, some 7 ms each on this machine."""

GAINS_FILES = {"slalom": (None, "docs/gains/slalom-fast.yaml")}
"""Per task, the controllers' settings: their defaults (None) and gains files (relative to the
repository), as a dial pilot has its settings."""


def inference_us(fly, obs: np.ndarray, calls: int = 2000) -> float:
    """Median µs of one call of ``fly`` on one observation (1, obs_dim), over rounds of ``calls``/10."""
    obs = np.asarray(obs, np.float32)
    rounds = []
    for _ in range(10):
        start = time.perf_counter()
        for _ in range(calls // 10):
            fly(obs)
        rounds.append((time.perf_counter() - start) / (calls // 10) * 1e6)
    return statistics.median(rounds)


def _worst(rows: list[dict[str, Any]]) -> tuple[str, float]:
    bar = [r for r in rows if r["condition"] in BAR and r["condition"] != "nominal"]
    worst = min(bar, key=lambda r: r["success_rate"])
    return SHORT.get(worst["condition"], worst["condition"]), worst["success_rate"]


def controller_row(name: str, task: str, episodes: int = 100, robustness_episodes: int = 200,
                   gains: str | None = None) -> dict[str, Any]:  # fmt: skip
    """Measure a controller: the evaluation (nominal), every robustness condition, inference cost."""
    from agilequad.control import controller_pilot
    from agilequad.envs import make_batch

    pilot = controller_pilot(name, task, gains)
    flags = f" --gains {gains}" if gains else ""
    key, _ = METRICS[task]
    env_kwargs = {**TASK_OPTIONS.get(task, {}), **pilot.env_kwargs}
    if name in FEWER:
        episodes = robustness_episodes = min(episodes, FEWER[name])
        flags += f" --episodes {episodes}"
    result = evaluate(task, pilot, episodes, env_kwargs=env_kwargs)
    rows = [r.to_dict() for r in robustness(task, pilot, env_kwargs, robustness_episodes)]
    by_name = {r["condition"]: r for r in rows}
    sim = make_batch(task, 1, **env_kwargs)
    sim.seed([0])
    sim.reset()
    worst = _worst(rows)
    return {
        "method": f"controller `{name}`", "kind": "controller", "setting": Path(gains).stem if gains else "-",
        "command": f"agilequad eval {task} --controller {name}{flags}; "
                   f"agilequad robustness {task} --controller {name}{flags}",
        "success": result.success_rate, "realistic": by_name["realistic"]["success_rate"],  # the bar's preset
        "value": result.metrics.get(key, math.nan), "worst": worst[0], "worst_success": worst[1],
        "env_steps": None, "wall_clock_s": None,
        "inference_us": inference_us(pilot.bind(sim), sim.obs[:1]),
        "robustness": {r["condition"]: r["success_rate"] for r in rows}, "episodes": episodes,
    }  # fmt: skip


def pilot_rows(name: str, task: str) -> list[dict[str, Any]]:
    """A bundled pilot's rows from its card: one per dial setting where it has the dial."""
    from agilequad.evaluation.pilot import load_pilot
    from agilequad.pilots.cards import Card

    card = Card.load(name)
    key, _ = METRICS[task]
    pilot = load_pilot(name)
    cost = inference_us(pilot, np.zeros((1, pilot.obs_dim)))
    worst = _worst(card.robustness_rows)
    steps, seconds = card.training_cost
    common = {
        "kind": "rl", "env_steps": steps, "wall_clock_s": seconds,
        "inference_us": cost, "sha256": card.data["sha256"], "command": f"agilequad pareto {task} --pilot {name}" if card.has_dial
        else f"agilequad eval {task} --pilot {name}; agilequad robustness {task} --pilot {name}",
    }  # fmt: skip
    if name == "racer":  # trained for any course: the report's course is one it never saw
        report = card.data["courses"]["report"]
        return [{**common, "method": "pilot `racer` (any course)", "setting": "0", "success": report["success_rate"],
                 "realistic": math.nan, "value": report["metrics"]["course_time_s"], "worst": "-",
                 "worst_success": math.nan, "command": report["command"]}]  # fmt: skip
    if not card.has_dial:
        ev = card.evaluation
        return [{**common, "method": f"pilot `{name}`", "setting": "-", "success": ev["success_rate"],
                 "realistic": card.condition("realistic"), "value": ev["metrics"].get(key, math.nan),
                 "worst": worst[0], "worst_success": worst[1]}]  # fmt: skip
    rows = []
    for a in sorted({r["aggressiveness"] for r in card.data["pareto"]["rows"]}):
        nominal, real = card.dial_row(a), card.dial_row(a, "realistic")
        at_zero = a == 0.0  # the robustness bar is judged at the safe end only
        rows.append({**common, "method": f"pilot `{name}`", "setting": f"{a:g}", "success": nominal["success_rate"],
                     "realistic": real["success_rate"], "value": nominal["time_s"],
                     "worst": worst[0] if at_zero else "-", "worst_success": worst[1] if at_zero else math.nan})  # fmt: skip
    return rows


ROOT = Path(__file__).resolve().parents[2]
"""The checkout: docs/ and the gains files."""
OTHER_ALGORITHMS = ("SAC", "TD3")
"""How the other algorithms' rows are named (``ALGO, seed N``)."""


def algorithm_rows(task: str, root: Path) -> list[dict[str, Any]]:
    """The other algorithms' runs of ``task`` (SAC, TD3: docs/time_to_success.json's TASK-ALGO
    entries): their final success on 100 fresh seeds and what they cost to train; an entry of
    several seeds is one row of their medians."""
    path = root / "docs" / "time_to_success.json"
    log = json.loads(path.read_text()) if path.exists() else {}
    rows = []
    for key, entry in log.items():
        if not key.startswith(f"{task}-"):
            continue
        algo, trials = key.split("-", 1)[1].upper(), entry["trials"]
        method = f"{algo}, seed {trials[0]['seed']}" if len(trials) == 1 else f"{algo}, {len(trials)} seeds, median"
        rows.append({
            "method": method, "kind": "rl", "setting": "-", "command": entry["command"],
            "success": statistics.median(t["final_success"] for t in trials), "realistic": math.nan,
            "value": math.nan, "worst": "-", "worst_success": math.nan,
            "env_steps": statistics.median(t["env_steps"] for t in trials),
            "wall_clock_s": statistics.median(t["wall_seconds"] for t in trials), "inference_us": None,
        })  # fmt: skip
    return rows


def optimum_s(task: str, episodes: int = 100) -> float | None:
    """The mean time-optimal time of the evaluation episodes' starts (agilequad.evaluation.agility;
    the full dynamics), for the tasks that have one, else None."""
    from agilequad.evaluation.agility import AGILITY_METRIC, reference_times

    if task not in AGILITY_METRIC:
        return None
    return float(np.nanmean(reference_times(task, {}, episodes)))


def measure(task: str, controllers: tuple[str, ...], episodes: int = 100, robustness_episodes: int = 200) -> dict:
    """Every row of ``task``'s leaderboard."""
    rows = [row for name in PILOTS[task] for row in pilot_rows(name, task)] + algorithm_rows(task, ROOT)
    for name in controllers:
        for gains in GAINS_FILES.get(task, (None,)):
            path = None if gains is None else str(ROOT / gains)
            row = controller_row(name, task, episodes, robustness_episodes, path)
            if gains is not None:
                row["command"] = row["command"].replace(path, gains)
            rows.append(row)
    return {"metric": METRICS[task][1], "rows": rows, "episodes": episodes, "robustness_episodes": robustness_episodes,
            "optimum_s": optimum_s(task, episodes)}  # fmt: skip


def refresh_pilots(task: str, entry: dict) -> dict:
    """``task``'s measured leaderboard ``entry`` with its pilots' rows read again from their cards
    (after a pilot ships) and the other algorithms' from docs/time_to_success.json (after a run
    of theirs is logged); the controllers' rows are kept as measured."""
    pilots = [row for name in PILOTS[task] for row in pilot_rows(name, task)]
    before = {(row["method"], row["setting"]): row for row in entry["rows"]}
    for row in pilots:  # an unchanged zip keeps its inference figure (measured with nothing else running)
        was = before.get((row["method"], row["setting"]), {})
        if was.get("sha256") == row["sha256"]:
            row["inference_us"] = was["inference_us"]
    names = {row["method"] for row in pilots}
    kept = [
        row for row in entry["rows"] if row["method"] not in names and not row["method"].startswith(OTHER_ALGORITHMS)
    ]
    return {**entry, "rows": pilots + algorithm_rows(task, ROOT) + kept}


def plain(value):
    """``value`` with every NaN as None (strict JSON)."""
    if isinstance(value, dict):
        return {k: plain(v) for k, v in value.items()}
    if isinstance(value, list):
        return [plain(v) for v in value]
    return None if isinstance(value, float) and math.isnan(value) else value


def _missing(x) -> bool:
    return x is None or (isinstance(x, float) and math.isnan(x))


def _pct(x) -> str:
    return "–" if _missing(x) else f"{100 * x:.1f}".rstrip("0").rstrip(".") + " %"


def _num(x, fmt=None) -> str:
    """A value as the tables show it: times to the hundredth, errors under 1 m to the millimetre."""
    if _missing(x):
        return "–"
    return (fmt or ("{:.3f}" if abs(x) < 1.0 else "{:.2f}")).format(x)


def verdict(task: str, entry: dict) -> str:
    """Where RL wins and where a controller does, in words, from the rows."""
    rows = entry["rows"]
    if {r["kind"] for r in rows} != {"rl", "controller"}:
        return "not every kind of method was measured for this task."
    good = [r for r in rows if r["success"] >= 0.95]
    rl = [r for r in good if r["kind"] == "rl"]
    ctl = [r for r in good if r["kind"] == "controller"]
    if not rl or not ctl:
        side = "no method" if not (rl or ctl) else "no controller" if not ctl else "no RL pilot"
        best = {
            kind: max((r for r in rows if r["kind"] == kind), key=lambda r: r["success"])
            for kind in ("rl", "controller")
        }
        return (f"{side} keeps 95 % nominal here; the most successful RL pilot, {best['rl']['method']}, "
                f"{_pct(best['rl']['success'])} at {_num(best['rl']['value'])}, the most successful controller, "
                f"{best['controller']['method']}, {_pct(best['controller']['success'])} at "
                f"{_num(best['controller']['value'])}; under `realistic` {_pct(best['rl']['realistic'])} against "
                f"{_pct(best['controller']['realistic'])}.")  # fmt: skip
    fast_rl, fast_ctl = min(rl, key=lambda r: r["value"]), min(ctl, key=lambda r: r["value"])
    faster = fast_rl if fast_rl["value"] <= fast_ctl["value"] else fast_ctl
    slower = fast_ctl if faster is fast_rl else fast_rl
    real_rl = max(r["realistic"] for r in rows if r["kind"] == "rl" and not _missing(r["realistic"]))
    real_ctl = max(r["realistic"] for r in rows if r["kind"] == "controller")
    robust = "RL" if real_rl > real_ctl else "a controller" if real_ctl > real_rl else "neither"
    return (
        f"best {entry['metric'].split(' [')[0]} at ≥ 95 % nominal: {faster['method']}"
        + (f" (setting {faster['setting']})" if faster["setting"] != "-" else "")
        + f", {_num(faster['value'])} against {_num(slower['value'])} for the best of the other side"
        f" ({slower['method']}); under `realistic` {robust} holds more: best RL {_pct(real_rl)}, best controller"
        f" {_pct(real_ctl)}."
    )


def render(data: dict) -> str:
    """The page's tables (docs/leaderboard.md), from what :func:`measure` returned per task."""
    out = []
    for task, entry in data["tasks"].items():
        best = entry.get("optimum_s")
        out += [
            f"### {task}",
            "",
            *(
                [
                    f"The vehicle's time-optimal reference: {best:.3f} s (full dynamics, the mean over the evaluation "
                    f"episodes' starts; `agilequad optimal {task}`, [agility.md](agility.md)).",
                    "",
                ]
                if best
                else []
            ),
            f"| method | dial or gains | success | `realistic` | {entry['metric']} |"
            + (" × optimum |" if best else "")
            + " worst perturbation | env-steps | training | µs per step |",
            "| --- | --- | --- | --- | --- |" + (" --- |" if best else "") + " --- | --- | --- | --- |",
        ]
        for r in entry["rows"]:
            steps = "–" if r["env_steps"] is None else f"{r['env_steps'] / 1e6:.1f} M"
            wall = "–" if r["wall_clock_s"] is None else f"{r['wall_clock_s'] / 60:.1f} min"
            worst = "–" if r["worst"] == "-" else f"{_pct(r['worst_success'])} ({r['worst']})"
            if r["worst"] != "-" and r["worst_success"] == 1.0:
                worst = "100 % (every one)"
            ratio = f" {_num(r['value'] / best if not _missing(r['value']) else None, '{:.2f}×')} |" if best else ""
            method = r["method"] + (
                f" ({r['episodes']} episodes)" if r.get("episodes", entry["episodes"]) != entry["episodes"] else ""
            )
            out.append(f"| {method} | {r['setting']} | {_pct(r['success'])} | {_pct(r['realistic'])} | "
                       f"{_num(r['value'])} |{ratio} {worst} | {steps} | {wall} | {_num(r['inference_us'], '{:.0f}')} |")  # fmt: skip
        others = [r for r in entry["rows"] if r["method"].startswith(OTHER_ALGORITHMS)]
        trained = "".join(f" {r['method']}: {_pct(r['success'])} after {r['env_steps'] / 1e6:.2f} M env-steps "
                          f"({r['wall_clock_s'] / 60:.0f} min)." for r in others)  # fmt: skip
        out += [
            "",
            f"In words: {verdict(task, entry)}" + (f" Other algorithms, same drones:{trained}" if others else ""),
            "",
        ]
        out += [
            "Commands: " + "; ".join(sorted({f"`{c}`" for r in entry["rows"] for c in r["command"].split("; ")})),
            "",
        ]
    note = f" {data['note']}" if data.get("note") else ""
    out.append(f"Measured {data['date']} on {data['machine']}; the pilots' rows are their cards'.{note}")
    return "\n".join(out)
