"""Write the old-vs-new robustness tables and the cost of robustness into docs/robustness.md.

    python scripts/robustness_report.py --old OLD_DIR

OLD_DIR holds, per task, the old pilot's card (TASK.card.json, from git: the bundled pilots of
commit ec671ee) and its robustness run (TASK.json, from `agilequad robustness TASK --model
OLD.zip --json TASK.json`). The new pilots' tables come from their model cards.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from agilequad.files import write_section
from agilequad.pilots import card_path
from agilequad.tasks import TASKS

PAGE = Path(__file__).resolve().parents[1] / "docs" / "robustness.md"
COST = {
    "flip": [("flip_time_s", "flip time [s]"), ("max_altitude_error_m", "max altitude error [m]"),
             ("time_s", "episode (roll + recovery) [s]")],
    "dive": [("time_to_target_s", "time to target [s]"), ("max_tilt_deg", "max tilt [deg]"),
             ("landing_speed_mps", "landing speed [m/s]")],
    "slalom": [("course_time_s", "course time [s]"), ("gates_passed", "gates passed")],
    "hover": [("first_in_tolerance_s", "first within tolerance [s]"), ("distance_m", "final distance [m]")],
}  # fmt: skip


def pct(rate: float, ci=None) -> str:
    return f"{100 * rate:.0f} %" if ci is None else f"{100 * rate:.0f} % [{100 * ci[0]:.0f}–{100 * ci[1]:.0f}]"


def section(old_dir: Path) -> str:
    out = [
        "### Old pilots against new, 200 episodes per condition",
        "",
        "Old: the bundled pilots of commit ec671ee, trained for the ideal vehicle (the hover: the pilot bundled",
        "before 2026-12-14, also trained for the ideal vehicle). Both columns measured on the current realism",
        "physics (motor lag and latency exact in time, one RK4 step per control step) and the same seeds.",
        "",
    ]
    for task in TASKS:
        card = json.loads(card_path(task).read_text())
        new = {r["condition"]: r for r in card["robustness"]["rows"]}
        old_file = old_dir / f"{task}.json"
        old = {r["condition"]: r for r in json.loads(old_file.read_text())["rows"]} if old_file.exists() else {}
        old_card = old_dir / f"{task}.card.json"
        same = old_card.exists() and json.loads(old_card.read_text())["sha256"] == card["sha256"]
        what = (
            "the same pilot: not retrained under randomisation"
            if same
            else (f"new: `{card['commands'][0].split(' --out')[0]}`, {card['env_steps'] / 1e6:.1f} M env-steps")
        )
        out += [f"**{task}** ({what})", "",
                "| condition | old pilot | new pilot |", "| --- | --- | --- |"]  # fmt: skip
        for name, row in new.items():
            before = old.get(name)
            cell = pct(before["success_rate"], before["success_ci95"]) if before else "–"
            out.append(f"| {row['label']} | {cell} | {pct(row['success_rate'], row['success_ci95'])} |")
        out.append("")
    out += ["### What robustness cost (nominal flights, 100 evaluation episodes each)", "",
            "| task | quantity | old pilot | new pilot |", "| --- | --- | --- | --- |"]  # fmt: skip
    for task in TASKS:
        new = json.loads(card_path(task).read_text())["evaluation"]["metrics"]
        old_card = old_dir / f"{task}.card.json"
        old = json.loads(old_card.read_text())["evaluation"]["metrics"] if old_card.exists() else {}
        for key, label in COST[task]:
            before = f"{old[key]:.2f}" if old.get(key) is not None else "–"
            out.append(f"| {task} | {label} | {before} | {new[key]:.2f} |")
    return "\n".join(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--old", type=Path, required=True)
    args = parser.parse_args()
    write_section(PAGE, "robustness-results", section(args.old), append=False)


if __name__ == "__main__":
    main()
