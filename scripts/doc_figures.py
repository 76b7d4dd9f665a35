"""Write the measured figures of the README and the task pages from the pilots' cards and the
benchmarks' JSON, so that none is typed by hand and a test can tell when one is stale.

    python scripts/doc_figures.py           # rewrite the generated sections
    python scripts/doc_figures.py --check   # exit 1 if a page is out of date (tests/test_docs.py)

Sections (between ``<!-- NAME:start -->`` and ``<!-- NAME:end -->``):
- docs/vehicles.md ``airframe-pilots``: the pilots of the other airframes; ``generalist``: the
  pilot for any airframe on each judged airframe, from its card;
- README ``pilots``: every bundled pilot, its success, robustness and dial, from agilequad/pilots/*.json;
- README ``throughput``: the simulator's env-steps/s, from docs/sim_throughput.json
  (benchmarks/sim_throughput.py);
- README ``time-to-skill``: seeds at 95 % and how fast, from docs/time_to_success.json
  (benchmarks/time_to_success.py);
- docs/TASK.md ``results``: each pilot of the task, with the command, seed, env-steps and
  wall-clock that made it; docs/track.md ``figure8``: the figure-eight at 1 and 2 m/s, from
  docs/track_figure8.json (benchmarks/track_figure8.py);
- docs/robustness.md ``robustness-table``: every pilot under every condition; docs/deployment.md
  ``ctbr-robustness``: the flight-controller pilots';
- docs/reliability.md ``integrator``: RK4 against DOP853, from docs/integrator_stability.json
  (benchmarks/integrator_stability.py);
- docs/baselines.md ``controller-gains`` (from the controllers' declarations) and
  ``controller-robustness`` (from docs/leaderboard.json, `agilequad leaderboard`).
"""

from __future__ import annotations

import json
import math
import re
import statistics
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _generated import check_or_write_pages, with_sections  # noqa: E402

from agilequad.evaluation.robustness import SHORT  # noqa: E402
from agilequad.pilots.cards import Card, cards  # noqa: E402
from agilequad.tasks import TASKS  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"


def pct(rate: float) -> str:
    return "–" if math.isnan(rate) else f"{100 * rate:.1f}".rstrip("0").rstrip(".") + " %"


def ci(interval) -> str:
    lo, hi = interval
    return f"[{100 * lo:.1f}–{100 * hi:.1f} %]".replace(".0 ", " ").replace(".0–", "–")


def minutes(seconds: float) -> str:
    return f"{seconds / 60:.1f} min"


def env_steps(n: int) -> str:
    return f"{n / 1e6:.1f} M" if n >= 1e6 else f"{n / 1e3:.0f} k"


def dial_summary(card: Card) -> str:
    """`0: 3.13 s (1.33×), 1: 3.01 s (1.28×)`: the dial's ends, nominal, beside the optimum."""
    ends = []
    for a in (0.0, 1.0):
        row = card.dial_row(a)
        if row is not None:
            ends.append(f"at {a:g} {pct(row['success_rate'])} in {row['time_s']:.2f} s ({row['ratio']:.2f}×)")
    return "; ".join(ends)


# ------------------------------------------------------------------------------------- README


def readme_pilots() -> str:
    lines = [
        "| pilot | task | success | worst perturbation | `realistic` | robust | speed–safety dial, nominal: success, time (× optimum) |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]  # fmt: skip
    for card in cards():
        condition, worst = card.worst_perturbed()
        dial = dial_summary(card) if card.has_dial else "–"
        lines.append(
            f"| `{card.name}` | {card.task} | {pct(card.evaluation['success_rate'])} | {pct(worst)} ({SHORT.get(condition, condition)}) | "
            f"{pct(card.condition('realistic'))} | {'yes' if card.meets_bar else 'no'} | {dial} |"
        )
    return "\n".join([
        *lines,
        "",
        "Success: 100 fresh episodes of the ideal vehicle (`agilequad eval TASK --pilot NAME`); perturbations:",
        "200 episodes per condition (`agilequad robustness TASK --pilot NAME`); robust: ≥ 95 % nominal and",
        "≥ 90 % under each perturbation alone and all together. The dial's times are over the time-optimal",
        "flight of the same starts (`agilequad pareto TASK --pilot NAME`). Every figure is from the pilot's",
        "card, `agilequad/pilots/NAME.json`, which also holds the command, seed, env-steps and wall-clock",
        "that trained it.",
    ])  # fmt: skip


def readme_throughput() -> str:
    log = json.loads((DOCS / "sim_throughput.json").read_text())
    single = log["single"].values()
    batched = log["batched_4096"].values()
    return (
        f"{min(single):,.0f}–{max(single):,.0f} steps/s for a single env and {min(batched) / 1e6:.1f}–"
        f"{max(batched) / 1e6:.1f} M\n  env-steps/s for 4096 drones on 2 CPU cores, measured with nothing else "
        f"running\n  ({log['date']}, commit {log['commit']}; `benchmarks/sim_throughput.py`)"
    )


def readme_time_to_skill() -> str:
    log = json.loads((DOCS / "time_to_success.json").read_text())
    lines = [
        "| profile | seeds at 95 % | env-steps to 95 %: median / worst | minutes to 95 %: median / worst |",
        "| --- | --- | --- | --- |",
    ]
    for task, entry in log.items():
        hits = [t for t in entry["trials"] if t["reached"]]
        row = f"| {task} | {len(hits)} of {len(entry['trials'])} |"
        if hits:
            steps = [t["steps_to_95"] for t in hits]
            secs = [t["seconds_to_95"] for t in hits]
            row += (f" {statistics.median(steps) / 1e6:.2f} M / {max(steps) / 1e6:.2f} M |"
                    f" {statistics.median(secs) / 60:.1f} / {max(secs) / 60:.1f} |")  # fmt: skip
        else:
            steps = max(t["env_steps"] for t in entry["trials"])
            secs = max(t["wall_seconds"] for t in entry["trials"])
            row += f" none by {steps / 1e6:.2f} M | none in {secs / 60:.0f} |"
        lines.append(row)
    return "\n".join(lines)


# ---------------------------------------------------------------------------------- task pages


def metric_text(task: str, metrics: dict, course=None) -> str:
    """The task's summary metrics in words: `time to target 3.13 s, max tilt 15.2 deg` (a slalom
    pilot's with the course it flies: its gate count)."""
    parts = []
    for key, label in TASKS[task](**({} if course is None else {"course": course})).presentation.summary.items():
        if key not in metrics:
            continue
        m = re.fullmatch(r"(.*) \[(.*)\]", label)
        name, unit = (m.group(1), " " + m.group(2)) if m else (label, "")
        parts.append(f"{name} {metrics[key]:.3g}{unit}")
    return ", ".join(parts)


def robustness_text(card: Card) -> str:
    if not card.robustness:
        return "Not judged under perturbations."
    condition, worst = card.worst_perturbed()
    per = card.data["robustness"]["episodes_per_condition"]
    verdict = "robust (the bar met)" if card.meets_bar else "**not** robust (the bar missed)"
    return (
        f"Under perturbations ({per} episodes each, `agilequad robustness {card.task} --pilot {card.name}`): "
        f"{verdict}; the worst, {SHORT.get(condition, condition)}, {pct(worst)}; all together {pct(card.condition('combined'))}; "
        f"`realistic` {pct(card.condition('realistic'))}, `hard` {pct(card.condition('hard'))}."
    )


def command_text(command: str) -> str:
    """A card's command as a reader runs it: a run folder as `runs/NAME`, without the flags that
    only kept that machine's files (checkpoints kept, progress bar)."""
    command = re.sub(r" --init-from (\S*/)?([^\s/]+)/(model\.zip|checkpoints/\S+)", r" --init-from runs/\2/\3", command)
    command = re.sub(r" --(out|resume) (\S*/)?([^\s/]+)", r" --\1 runs/\3", command)
    return re.sub(r" --keep-checkpoints \d+| --no-progress", "", command)


def training_text(card: Card) -> str:
    d = card.data
    before = (d.get("init_from") or {}).get("before") or {}
    commands = "; then ".join(f"`{command_text(c)}`" for c in before.get("commands", []) + d["commands"])
    start = ""
    if d.get("init_from"):
        src = d["init_from"]
        source = Path(src["path"]).stem
        if "run" in before:  # a run folder of its own lineage, whose commands lead the list above
            which = f"its lineage's last run before it, `runs/{Path(before['run']).name}`"
        elif source == card.name:
            which = f"the `{source}` pilot bundled before it"
        else:
            which = f"the `{source}` pilot"
        if before:  # the lineage: what trained the pilot it started from
            steps, seconds = card.training_cost
            start = (f" Started from the weights of {which} (sha256 {src['sha256'][:12]}), whose own training took "
                     f"{env_steps(before['env_steps'])} env-steps and {minutes(before['wall_clock_seconds'])}: "
                     f"{env_steps(steps)} env-steps and {minutes(seconds)} in all.")  # fmt: skip
        else:
            start = f" Started from the weights of {which} ({env_steps(src['num_timesteps'])} env-steps, sha256 {src['sha256'][:12]})."
    cloned = d.get("pretrain_env_steps", 0)
    ppo = f"{env_steps(d['env_steps'])} of PPO" if d["env_steps"] else "no PPO"
    steps = (
        f"{env_steps(cloned)} env-steps of the teacher's and DAgger's flights, {ppo}"
        if cloned
        else f"{env_steps(d['env_steps'])} env-steps"
    )
    return f"Trained by {commands}: seed {d['seed']}, {steps}, {minutes(d['wall_clock_seconds'])} on {d['machine']}.{start}"


def pilot_bullet(card: Card) -> str:
    ev = card.evaluation
    options = ", ".join(f"`{k}={v!r}`" for k, v in card.options.items())
    lines = [
        f"- **`{card.name}`** ({options}): **{pct(ev['success_rate'])}** {ci(ev['success_ci95'])} of "
        f"{ev['episodes']} fresh episodes of the ideal vehicle (`agilequad eval {card.task} --pilot {card.name}`); "
        f"{metric_text(card.task, ev['metrics'], card.options.get('course'))}.",
        f"  {robustness_text(card)}",
    ]
    if card.has_dial:
        lines.append(
            f"  Speed–safety dial (`agilequad pareto`, nominal, [agility.md](agility.md)): {dial_summary(card)}."
        )
    lines.append(f"  {training_text(card)}")
    return "\n".join(lines)


def task_results(task: str) -> str:
    own = sorted((card for card in cards() if card.task == task), key=lambda card: card.name != task)
    bullets = [pilot_bullet(card) for card in own]
    return "\n".join(bullets) + "\n\nEach figure is from the pilot's card (`agilequad/pilots/NAME.json`)."


def racer_courses() -> str:
    """The racer on generated courses and on the hand-made ones, from its card."""
    card = Card.load("racer")
    ev = card.evaluation
    lines = [
        "| courses (`agilequad eval slalom --pilot racer --course ...`) | episodes | success | course time |",
        "| --- | --- | --- | --- |",
        f"| generated (`--course random`, the evaluation seeds) | {ev['episodes']} | {pct(ev['success_rate'])} "
        f"{ci(ev['success_ci95'])} | {ev['metrics']['course_time_s']:.1f} s |",
    ]
    for name, entry in card.data["courses"].items():
        where = f"[{name}]({entry['course'].removeprefix('docs/')})" if entry["course"] else "the report's"
        lines.append(f"| {where} | {entry['episodes']} | {pct(entry['success_rate'])} {ci(entry['success_ci95'])} | "
                     f"{entry['metrics']['course_time_s']:.1f} s |")  # fmt: skip
    return "\n".join(lines)


# --------------------------------------------------------------------------------- robustness


def robustness_table(names: tuple[str, ...] | None = None) -> str:
    """Success per condition, a column per pilot (every judged pilot, or those named)."""
    judged = [card for card in cards() if card.robustness and (names is None or card.name in names)]
    conditions = {r["condition"]: r["label"] for card in judged for r in card.robustness_rows}
    lines = [
        "| condition | " + " | ".join(f"`{card.name}`" for card in judged) + " |",
        "| --- |" + " --- |" * len(judged),
    ]
    for condition, label in conditions.items():
        lines.append(
            f"| {SHORT.get(condition, label)} | " + " | ".join(pct(card.condition(condition)) for card in judged) + " |"
        )
    lines.append("| **bar met** | " + " | ".join("yes" if card.meets_bar else "**no**" for card in judged) + " |")
    return "\n".join(lines)


# -------------------------------------------------------------------------------- controllers


def controller_gains() -> str:
    """Each controller's gains per task, from their declarations (agilequad.control)."""
    import dataclasses

    from agilequad.control import CONTROLLERS

    tasks = ("hover", "dive", "flip", "slalom", "track")
    out = []
    for name, cls in CONTROLLERS.items():
        per_task = {task: cls.default_gains(task) for task in tasks}
        out += [f"**`{name}`** ({cls.summary}; env options per task: "
                + ", ".join(f"{t} `{cls.env_kwargs(t)}`" for t in tasks) + ")", "",
                "| gain | " + " | ".join(tasks) + " | meaning |", "| --- |" + " --- |" * (len(tasks) + 1)]  # fmt: skip
        for field in dataclasses.fields(per_task["hover"]):
            values = " | ".join(f"{getattr(per_task[t], field.name):g}" for t in tasks)
            out.append(f"| `{field.name}` | {values} | {field.metadata.get('doc', '')} |")
        out.append("")
    return "\n".join(out).rstrip()


def controller_robustness() -> str:
    """Success per robustness condition of each controller on each task, from docs/leaderboard.json."""
    data = json.loads((DOCS / "leaderboard.json").read_text())
    columns = [(task, r) for task, entry in data["tasks"].items() for r in entry["rows"] if r["kind"] == "controller"]
    conditions = list(columns[0][1]["robustness"])
    lines = [
        "| condition | "
        + " | ".join(
            f"{task}: {r['method'].split('`')[1]}" + (f" ({r['setting']})" if r["setting"] != "-" else "")
            for task, r in columns
        )
        + " |",
        "| --- |" + " --- |" * len(columns),
    ]
    for c in conditions:
        lines.append(f"| {SHORT.get(c, c)} | " + " | ".join(pct(r["robustness"][c]) for _, r in columns) + " |")
    return (
        "\n".join(lines)
        + f"\n\nMeasured {data['date']} (`agilequad leaderboard --json docs/leaderboard.json --markdown docs/leaderboard.md`)."
    )


def track_figure8() -> str:
    """The figure-eight at 1 and 2 m/s, from docs/track_figure8.json (benchmarks/track_figure8.py)."""
    data = json.loads((DOCS / "track_figure8.json").read_text())
    lines = [
        "| method | speed | vehicle | success | RMS error [m] | max error [m] |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for r in data["rows"]:
        vehicle = "nominal" if r["realism"] == "none" else f"`{r['realism']}`"
        method = r["method"] + (
            f" ({r['episodes']} episodes)" if r.get("episodes", data["episodes"]) != data["episodes"] else ""
        )
        lines.append(f"| {method} | {r['speed_mps']:g} m/s | {vehicle} | {pct(r['success'])} | "
                     f"{r['rms_error_m']:.3f} | {r['max_error_m']:.3f} |")  # fmt: skip
    return "\n".join(lines) + (f"\n\n{data['episodes']} episodes per row (the evaluation seeds), measured {data['date']} "
                                f"(commit {data['commit']}; `{data['command']}`).")  # fmt: skip


def integrator_table() -> str:
    """RK4's accuracy against the body rate, from docs/integrator_stability.json."""
    data = json.loads((DOCS / "integrator_stability.json").read_text())
    lines = [
        "| body rate [rad/s] | ω h [rad] | max rel. error in ω | max attitude error [deg] | energy drift |",
        "| --- | --- | --- | --- | --- |",
    ]
    for r in data["rows"]:
        if r["rel_error_omega"] is None:
            lines.append(f"| {r['rate_radps']:g} | {r['omega_h']:.2f} | diverged | | |")
            break
        lines.append(f"| {r['rate_radps']:g} | {r['omega_h']:.2f} | {r['rel_error_omega']:.1e} | "
                     f"{r['attitude_error_deg']:.3g} | {r['energy_drift']:.1e} |")  # fmt: skip
    return "\n".join(lines)


def export_table() -> str:
    """File size and time per inference of each export format, from docs/export_inference.json."""
    data = json.loads((DOCS / "export_inference.json").read_text())
    out = []
    for pilot, entry in data.items():
        out += [f"`--pilot {pilot}` ({' → '.join(map(str, entry['layers']))}, {entry['parameters']:,} parameters):", "",
                "| format | file size | time per inference (one observation) |", "| --- | --- | --- |"]  # fmt: skip
        out += [f"| {r['format']} | {r['bytes'] / 1024:.0f} KiB | {r['us']:.1f} µs |" for r in entry["rows"]]
        out += [
            "",
            f"Measured {entry['date']} on {entry['machine']}, commit {entry['commit']}, nothing else running.",
            "",
        ]
    return "\n".join(out).rstrip()


def trained_cost(card: Card) -> str:
    """A card's training cost for a table cell; a fine-tuned pilot's counts its lineage, and says
    how much of it was its own run."""
    steps, seconds = card.training_cost
    mine = card.own_env_steps
    own = "" if steps == mine else f" ({env_steps(mine)} of them its own run)"
    return f"{env_steps(steps)} env-steps, {minutes(seconds)}{own}"


def optimum_ratio(card: Card) -> str:
    """`, 2.85× its optimum`: the median of a pilot's times over each episode's optimum, from its
    card (a dial pilot's at the safe end); empty where the card has none (docs/vehicles.md then
    quotes the airframe's optimum in its own table)."""
    row = card.dial_row(0.0)
    ratio = row["ratio"] if row else card.data.get("optimum", {}).get("ratio")
    return "" if ratio is None else f", {ratio:.2f}× its optimum"


AIRFRAME_TIME = {
    "dive": ("time_to_target_s", "to target"),
    "flip": ("turn_time_s", "to 360°"),
    "hover": ("first_in_tolerance_s", "to within tolerance"),
    "slalom": ("course_time_s", "per random course"),
}
"""Per task, the card metric docs/vehicles.md quotes for an airframe's pilot, and its words."""


def airframe_pilots() -> str:
    """docs/vehicles.md ``airframe-pilots``: every pilot of an airframe other than the report's."""
    lines = [
        "| pilot | airframe | flown as | nominal | worst perturbation | `realistic` | time | trained |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for card in cards():
        kw = card.data["env_kwargs"]
        if kw.get("vehicle", "report") == "report":
            continue
        condition, worst = card.worst_perturbed()
        key, words = AIRFRAME_TIME[card.task]
        flown = f"`{kw.get('action_mode', 'thrust')}`, {kw.get('control_rate_hz', 20):g} Hz"
        lines.append(
            f"| `{card.name}` | `{kw['vehicle']}` | {flown} | {pct(card.evaluation['success_rate'])} | "
            f"{pct(worst)} ({SHORT.get(condition, condition)}) | {pct(card.condition('realistic'))} | "
            f"{card.evaluation['metrics'][key]:.2f} s {words}{optimum_ratio(card)} | "
            f"{trained_cost(card)} |"
        )
    return "\n".join(lines)


def generalist_airframes() -> str:
    """docs/vehicles.md ``generalist``: each pilot that flies any airframe, on every judged airframe,
    nominal and under ``realistic``, beside the bar (from its card's ``airframes``)."""
    lines = []
    for card in cards():
        section = card.data.get("airframes")
        if section is None:
            continue
        rows = {(r["vehicle"], r["condition"]): r for r in section["rows"]}
        vehicles = list(dict.fromkeys(r["vehicle"] for r in section["rows"]))
        lines += [
            f"`{card.name}`, {section['episodes']} episodes per airframe from seed {section['seed']:,}:",
            "",
            "| airframe | nominal (bar ≥ 95 %) | first within 0.1 m, s | `realistic` (bar ≥ 90 %) |",
            "| --- | --- | --- | --- |",
        ]
        for vehicle in vehicles:
            nominal, real = rows[(vehicle, "nominal")], rows[(vehicle, "realistic")]
            first = nominal["metrics"].get("first_in_tolerance_s")
            name = f"`{vehicle}`" + (" (held out)" if nominal["held_out"] else "")
            lines.append(f"| {name} | {pct(nominal['success_rate'])} {ci(nominal['success_ci95'])} | "
                         f"{'–' if first is None else f'{first:.2f}'} | {pct(real['success_rate'])} {ci(real['success_ci95'])} |")  # fmt: skip
        ev = card.evaluation
        lines += [f"| drawn (`vehicle=\"any\"`, the card's evaluation) | {pct(ev['success_rate'])} "
                  f"{ci(ev['success_ci95'])} | {ev['metrics']['first_in_tolerance_s']:.2f} | {pct(card.condition('realistic'))} |"]  # fmt: skip
        drawn = section.get("drawn")
        if drawn is not None:
            nominal, real = drawn["nominal"], drawn["realistic"]
            lines.append(f"| drawn, {drawn['episodes']:,} episodes from seed {drawn['seed']:,} | {pct(nominal['success_rate'])} "
                         f"{ci(nominal['success_ci95'])} | – | {pct(real['success_rate'])} {ci(real['success_ci95'])} |")  # fmt: skip
        lines += ["", f"Bar met: {'yes' if section['meets_bar'] else '**no**'}.", ""]
    return "\n".join(lines).rstrip() or "No pilot for any airframe ships."


def pages() -> dict[Path, dict[str, str]]:
    out = {
        ROOT / "README.md": {
            "pilots": readme_pilots(),
            "throughput": readme_throughput(),
            "time-to-skill": readme_time_to_skill(),
        },
        DOCS / "robustness.md": {"robustness-table": robustness_table()},
        DOCS / "reliability.md": {"integrator": integrator_table()},
        DOCS / "deployment.md": {
            "ctbr-robustness": robustness_table(("dive-ctbr", "flip-ctbr", "double-flip")),
            "export": export_table(),
        },
    }
    for task in sorted({card.task for card in cards()}):  # every task that ships a pilot has a page
        out[DOCS / f"{task}.md"] = {"results": task_results(task)}
    if (DOCS / "track_figure8.json").exists():
        out[DOCS / "track.md"]["figure8"] = track_figure8()
    out[DOCS / "slalom.md"]["racer-courses"] = racer_courses()
    out[DOCS / "vehicles.md"] = {"airframe-pilots": airframe_pilots(), "generalist": generalist_airframes()}
    out[DOCS / "baselines.md"] = {
        "controller-gains": controller_gains(),
        "controller-robustness": controller_robustness(),
    }
    return out


def main() -> None:
    updates = {page: (lambda text, p=page, s=sections: with_sections(text, p, s)) for page, sections in pages().items()}
    check_or_write_pages(updates, __doc__)


if __name__ == "__main__":
    main()
