"""The bundled pilots: files match their model cards, and they fly as the cards claim."""

import hashlib
import json

import pytest

from agilequad.evaluation import EVAL_SEED, Pilot, evaluate, wilson_interval
from agilequad.pilots import bundled_names, card_path, pilot_path
from agilequad.tasks import TASKS, own_task

EPISODES = 20
PILOTS = bundled_names()
"""Every bundled pilot: one per task (named after it) and variants such as ``dive-ctbr``."""


def _card(name):
    if not pilot_path(name).exists():
        pytest.fail(f"bundled pilot {pilot_path(name)} is missing")
    return json.loads(card_path(name).read_text())


def test_every_task_of_the_package_ships_a_pilot():
    assert {t for t in TASKS if own_task(t)} <= set(PILOTS)  # a plugin's task needs none


@pytest.mark.parametrize("name", PILOTS)
def test_model_card_matches_the_file(name):
    card = _card(name)
    for key in ("task", "sha256", "agilequad_version", "commands", "seed", "env_steps", "wall_clock_seconds",
                "evaluation", "env_kwargs", "hyperparameters"):  # fmt: skip
        assert key in card, key
    data = pilot_path(name).read_bytes()
    assert hashlib.sha256(data).hexdigest() == card["sha256"]
    assert card.get("name", card["task"]) == name and card["task"] in TASKS and len(data) < 1_000_000
    assert all(c.startswith("agilequad train") for c in card["commands"])
    assert card["evaluation"]["episodes"] >= 100 and card["evaluation"]["seed"] == EVAL_SEED
    if card.get("init_from"):  # a fine-tuned pilot counts what the pilot it started from cost
        before = card["init_from"]["before"]
        assert before["env_steps"] >= card["init_from"]["num_timesteps"] and before["wall_clock_seconds"] > 0


@pytest.mark.parametrize("name", PILOTS)
def test_pilot_flies_as_its_card_claims(name):
    card = _card(name)
    task = card["task"]
    pilot = Pilot.load(pilot_path(name), expect_task=task)
    # 20 episodes on the first evaluation seeds (a subset of the card's 100).
    result = evaluate(task, pilot, EPISODES, EVAL_SEED, card["env_kwargs"])
    claimed = card["evaluation"]["successes"] / card["evaluation"]["episodes"]
    # The card's 95 % interval says the true rate is at least its lower end; 20 episodes then
    # succeed at least at the lower end of their own 95 % interval around it.
    floor = card["evaluation"]["success_ci95"][0]
    lo20, _ = wilson_interval(round(floor * EPISODES), EPISODES)
    assert result.success_rate >= min(claimed, lo20), (result.success_rate, claimed)
    # And the same 20 seeds reproduce the card's own per-episode outcomes where it has them.
    if "per_episode" in card["evaluation"]:
        expected = [e["success"] for e in card["evaluation"]["per_episode"][:EPISODES]]
        assert [e["success"] for e in result.per_episode] == expected


ROBUST = (
    "flip",
    "dive",
    "slalom",
    "hover",
    "dive-ctbr",
    "flip-ctbr",
    "double-flip",
    "racer",
    "track",
    "dive-racer5",
    "flip-racer5",
    "flip-crazyflie",
    "dive-crazyflie",
    "hover-crazyflie",
    "racer-racer5",
    "racer-crazyflie",
    "hover-racer5",
)
"""Pilots trained to survive a real vehicle (the pitch flip: nominal and combined only, docs/flip.md)."""


def test_racer_flies_the_report_course_and_the_hand_made_ones():
    from pathlib import Path

    card = _card("racer")
    pilot = Pilot.load(pilot_path("racer"), expect_task="slalom")
    root = Path(__file__).resolve().parents[1]
    for name, claim in card["courses"].items():
        course = None if claim["course"] is None else str(root / claim["course"])
        result = evaluate("slalom", pilot, EPISODES, EVAL_SEED, {**pilot.env_kwargs, "course": course})
        lo20, _ = wilson_interval(round(claim["success_ci95"][0] * EPISODES), EPISODES)
        assert result.success_rate >= min(claim["success_rate"], lo20), (name, result.success_rate)


@pytest.mark.parametrize("name", PILOTS)
def test_card_robustness_table_meets_the_bar(name):
    from agilequad.evaluation.robustness import BAR

    rob = _card(name)["robustness"]
    rows = {r["condition"]: r["success_rate"] for r in rob["rows"]}
    assert rob["episodes_per_condition"] >= 200 and set(BAR) <= set(rows)
    passes = rows["nominal"] >= 0.95 and all(rows[c] >= 0.90 for c in BAR - {"nominal"})
    assert passes == rob["meets_bar"] == (name in ROBUST), rows


# The racers' (random courses, a solve per episode) are the long ones: the slow tier flies them.
RANDOM_COURSES = ("racer", "racer-racer5", "racer-crazyflie")


@pytest.mark.parametrize(
    "name", [pytest.param(p, marks=pytest.mark.slow) if p in RANDOM_COURSES else p for p in PILOTS]
)
def test_robustness_reproduces_the_card(name):
    from agilequad.evaluation.robustness import CONDITIONS, robustness

    card = _card(name)
    rob, task = card["robustness"], card["task"]
    wanted = [c for c in CONDITIONS if c.name in ("combined", "wind_1")]
    pilot = Pilot.load(pilot_path(name), expect_task=task)
    rows = robustness(task, pilot, pilot.env_kwargs, rob["episodes_per_condition"], rob["seed"], tuple(wanted))
    card_rows = {r["condition"]: r["success_rate"] for r in rob["rows"]}
    assert {r.condition: r.result.success_rate for r in rows} == {c.name: card_rows[c.name] for c in wanted}


def test_pilots_command_lists_every_bundled_pilot_and_pilot_flag_flies_one(tmp_path):
    from tests.helpers import run_cli

    proc = run_cli("pilots", check=True)
    lines = proc.stdout.splitlines()
    for name in PILOTS:
        row = next(line for line in lines if line.startswith(name + " "))
        card = _card(name)
        assert f"{100 * card['evaluation']['success_rate']:.0f}%" in row
        assert ("yes" if card["robustness"]["meets_bar"] else "no") in row.split()
    out = run_cli("eval", "hover", "--pilot", "hover", "--episodes", 5, check=True)
    assert "hover.zip" in out.stdout
    bad = run_cli("eval", "hover", "--pilot", "hovr")
    assert bad.returncode == 2 and "no bundled pilot 'hovr'" in bad.stderr


def test_the_any_airframe_pilot_is_judged_on_every_preset_and_held_out_airframe():
    from agilequad.dynamics.vehicles import HELD_OUT, VEHICLES

    card = _card("any-vehicle")
    section = card["airframes"]
    judged = {(r["vehicle"], r["condition"]) for r in section["rows"]}
    assert judged == {(v, c) for v in (*VEHICLES, *HELD_OUT) for c in ("nominal", "realistic")}
    assert card["env_kwargs"]["vehicle"] == "any" and not set(HELD_OUT) & set(VEHICLES)
    bar = all(r["success_rate"] >= (0.95 if r["condition"] == "nominal" else 0.90) for r in section["rows"])
    assert section["meets_bar"] == bar
    drawn = section["drawn"]  # many drawn airframes beside the judged ones, nominal and realistic
    assert drawn["episodes"] >= 1000 and drawn["seed"] == EVAL_SEED
    for condition in ("nominal", "realistic"):
        lo, hi = drawn[condition]["success_ci95"]
        assert lo <= drawn[condition]["success_rate"] <= hi and hi - lo < 0.05
    # A row flown again: the same episodes, the same outcome.
    row = next(r for r in section["rows"] if (r["vehicle"], r["condition"]) == ("crazyflie", "nominal"))
    pilot = Pilot.load(pilot_path("any-vehicle"), expect_task="hover")
    again = evaluate("hover", pilot, section["episodes"], EVAL_SEED, {**pilot.env_kwargs, "vehicle": "crazyflie"})
    assert again.success_rate == row["success_rate"]
