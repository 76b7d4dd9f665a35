"""scripts/ship_pilot.py's bookkeeping: the wall-clock of a resumed run up to a checkpoint, and the
training cost of what a fine-tuned run started from (a pilot's card counts its whole lineage)."""

import importlib.util
import json
from pathlib import Path

import pytest
import yaml

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "ship_pilot.py"


@pytest.fixture()
def ship(monkeypatch):
    spec = importlib.util.spec_from_file_location("ship_pilot", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    # Two sessions of one run: 100 env-steps in 10 s, then (resumed) 50 more in 20 s; TensorBoard's
    # fps logged every 10 env-steps, as (step, wall time, fps).
    events = [(s, 1000.0 + 0.1 * s, 100.0) for s in range(10, 101, 10)]
    events += [(s, 2000.0 + 0.4 * (s - 100), 25.0) for s in range(110, 151, 10)]
    monkeypatch.setattr(module, "read_wall_times", lambda run, tag: events)
    return module


TIMING = [{"env_steps": 100, "wall_seconds": 10.0}, {"env_steps": 50, "wall_seconds": 20.0}]


def test_wall_clock_counts_each_session_once(ship, tmp_path):
    assert ship.wall_clock_at(tmp_path, TIMING, 150) == 30.0
    assert ship.wall_clock_at(tmp_path, TIMING, 100) == 10.0  # a checkpoint at the boundary
    assert ship.wall_clock_at(tmp_path, TIMING, 50) == 4.1  # 4 s of events + the first rollout's 0.1 s
    assert ship.wall_clock_at(tmp_path, TIMING, 130) == 18.4  # the first session + 8 s + 0.4 s


def test_training_before_follows_run_folders_back(ship, tmp_path):
    first, second = tmp_path / "first", tmp_path / "second"
    for run, init_from in (
        (first, None),
        (second, {"path": str(first / "model.zip"), "sha256": "0", "num_timesteps": 150}),
    ):
        (run / "checkpoints").mkdir(parents=True)
        (run / "timing.json").write_text(json.dumps(TIMING))
        (run / "config.yaml").write_text(yaml.safe_dump({"init_from": init_from} if init_from else {}))
        (run / "command.txt").write_text(f"2026-12-24T01:00:00  agilequad 0.2.0  agilequad train hover --out {run}\n")
    before = ship.training_before(
        {"path": str(second / "checkpoints" / "step-130.zip"), "sha256": "1", "num_timesteps": 130}
    )
    commands = [f"agilequad train hover --out {first}", f"agilequad train hover --out {second}"]
    assert before == {
        "run": str(second), "env_steps": 130 + 150, "wall_clock_seconds": 18.4 + 30.0, "commands": commands
    }  # fmt: skip
    with pytest.raises(SystemExit, match="neither a bundled card nor a run folder"):
        ship.training_before({"path": str(tmp_path / "elsewhere.zip"), "sha256": "2", "num_timesteps": 1})


def test_a_cards_commands_name_run_folders_as_a_reader_has_them():
    spec = importlib.util.spec_from_file_location("doc_figures", SCRIPT.parent / "doc_figures.py")
    doc_figures = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(doc_figures)
    text = doc_figures.command_text(
        "agilequad train hover --init-from /work/runs/a/model.zip --out /work/runs/b --no-progress"
    )
    assert text == "agilequad train hover --init-from runs/a/model.zip --out runs/b"
