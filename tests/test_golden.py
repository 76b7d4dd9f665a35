"""The simulator's fingerprint: rewards, reward terms and states of scripted flights, for every task
and the option paths that change the step (realism, ctbr, histories, the dial, random courses),
compared with what main recorded in tests/data/golden.json.

A redesign of the envs, the tasks or their kernels must leave every pilot's returns as they were;
these flights are how that is checked without a trained network. After a change that is meant to
move a reward, record again and say why in the commit:

    .venv/bin/python -m tests.test_golden --record
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from agilequad.envs import make_batch

GOLDEN = Path(__file__).parent / "data" / "golden.json"
DRONES, STEPS = 4, 150

CASES: dict[str, tuple[str, dict]] = {
    "hover": ("hover", {}),
    "hover-robust": ("hover", {"action_history": 2, "error_integral": True, "realism": "realistic"}),
    "dive": ("dive", {}),
    "dive-realistic-history": ("dive", {"realism": "realistic", "observation_history": 2}),
    "dive-ctbr": ("dive", {"action_mode": "ctbr", "control_rate_hz": 50, "realism": "realistic"}),
    "dive-dial": ("dive", {"aggressiveness": "random", "fast_weights": {"time": -0.1}}),
    "flip": ("flip", {"recover": True}),
    "flip-dial-realistic": ("flip", {"recover": True, "aggressiveness": "random", "realism": "realistic"}),
    "slalom": ("slalom", {"end_on_miss": True, "aggressiveness": 0.5}),
    "slalom-racer": ("slalom", {"course": "random", "lookahead": 1, "gate_normals": True, "end_on_miss": True}),
}


def fingerprint(task: str, options: dict) -> dict[str, list[float]]:
    """Fly ``DRONES`` drones ``STEPS`` steps on seeded actions around hover, resetting those whose
    episode ends; the summed rewards and terms per drone and the final states."""
    sim = make_batch(task, DRONES, **options)
    sim.seed(list(range(DRONES)))
    sim.reset()
    rng = np.random.default_rng(12345)
    low, high = sim.action_low, sim.action_high
    returns = np.zeros(DRONES)
    terms = np.zeros((DRONES, sim.terms.shape[1]))
    ends = np.zeros(DRONES)
    for _ in range(STEPS):
        u = np.clip(0.5 + 0.15 * rng.standard_normal((DRONES, 4)), 0.0, 1.0)
        sim.step(low + (high - low) * u)
        returns += sim.reward
        terms += sim.terms
        done = np.flatnonzero(sim.terminated | sim.truncated)
        ends[done] += 1
        sim.reset(done)
    return {
        "returns": returns.tolist(),
        "terms": terms.sum(axis=0).tolist(),
        "ends": ends.tolist(),
        "states": sim.states.ravel().tolist(),
        "obs": sim.obs.ravel().tolist(),
    }


@pytest.mark.parametrize("name", list(CASES))
def test_flights_are_as_recorded(name):
    recorded = json.loads(GOLDEN.read_text())[name]
    task, options = CASES[name]
    now = fingerprint(task, options)
    for key, values in recorded.items():
        assert now[key] == pytest.approx(values, rel=1e-10, abs=1e-10), (name, key)


if __name__ == "__main__" and sys.argv[1:] == ["--record"]:
    GOLDEN.parent.mkdir(exist_ok=True)
    GOLDEN.write_text(json.dumps({name: fingerprint(*case) for name, case in CASES.items()}, indent=1) + "\n")
    print(f"recorded {len(CASES)} flights in {GOLDEN}")
