"""scripts/recurrent_student.py (the GRU experiment of docs/notebook/vehicles.md): its branch starts
at zero, so its first round flies exactly as the pilot it joins, and its sequence fit zeroes the
hidden state where an episode starts, as its flights do one step at a time."""

import importlib.util
from pathlib import Path

import numpy as np
import pytest
import torch

from agilequad.envs.factory import make_batch
from agilequad.evaluation.pilot import load_pilot

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "recurrent_student.py"


@pytest.fixture(scope="module")
def script():
    spec = importlib.util.spec_from_file_location("recurrent_student", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_branch_starts_as_the_pilot_it_joins(script):
    pilot = load_pilot("any-vehicle")
    env = {k: v for k, v in pilot.env_kwargs.items() if k != "reward_variant"}
    sim = make_batch("hover", 32, realism="realistic", **env)
    sim.seed(list(range(32)))
    sim.reset()
    student = script.BranchStudent(sim.obs_dim)
    student.start_from(pilot)
    obs = sim.obs.astype(np.float32)
    with torch.no_grad():
        mine, _ = student(torch.as_tensor(obs)[None], torch.randn(1, 32, script.HIDDEN))
    np.testing.assert_allclose(mine[0].numpy(), pilot.actions(obs), atol=1e-5)
    # Once the branch's weights move, its hidden state changes the action.
    with torch.no_grad():
        student.ua.weight.fill_(0.1)
        moved, _ = student(torch.as_tensor(obs)[None], torch.randn(1, 32, script.HIDDEN))
    assert np.abs(moved[0].numpy() - mine[0].numpy()).max() > 1e-3


def test_sequence_fit_zeroes_the_hidden_state_at_episode_starts(script):
    torch.manual_seed(0)
    student = script.ScratchStudent(5, width=8)
    x = torch.randn(12, 3, 5)
    starts = torch.zeros(12, 3, dtype=torch.bool)
    starts[0, 0] = starts[0, 2] = True  # drone 1 flies on from the state it was given, to its start at step 4
    starts[4, 1] = starts[9, 2] = True
    h0 = torch.randn(1, 3, script.HIDDEN)
    with torch.no_grad():
        whole, _ = script._run(student, x, h0, starts)
        h, steps = h0, []
        for t in range(12):
            h = h * (~starts[t]).float()[None, :, None]
            y, h = student(x[t : t + 1], h)
            steps.append(y)
    np.testing.assert_allclose(whole.numpy(), torch.cat(steps).numpy(), atol=1e-6)
    # An episode's start forgets what came before: drone 1 from step 4 on is the same from any state.
    with torch.no_grad():
        other, _ = script._run(student, x, torch.randn(1, 3, script.HIDDEN), starts)
    np.testing.assert_allclose(other[4:, 1].numpy(), whole[4:, 1].numpy(), atol=1e-6)
    assert np.abs(other[:4, 1].numpy() - whole[:4, 1].numpy()).max() > 1e-4
