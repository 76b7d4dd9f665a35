"""The track task: its references are what docs/conventions.md says, and its success test
separates following from not following."""

import math

import numpy as np
import pytest

from agilequad.envs import make_batch
from agilequad.evaluation import evaluate
from agilequad.tasks.track import references_at


def _references(n=64, **options):
    sim = make_batch("track", n, **options)
    sim.seed(list(range(n)))
    sim.reset()
    return sim


@pytest.mark.parametrize("trajectory", ["figure8", "lissajous", "polynomial"])
@pytest.mark.parametrize("speed", [1.0, 2.0])
def test_the_reference_moves_at_the_asked_mean_speed(trajectory, speed):
    sim = _references(16, trajectory=trajectory, speed_mps=speed)
    refs, T = sim.episode["reference"], sim.task.episode_s
    if trajectory == "polynomial":  # the whole curve, however long it takes, flown at that mean speed
        T = float((1.0 / refs[:, 19]).max())
    ts = np.linspace(0.0, T, 4001)
    points = np.array([references_at(refs, t, sim.task.episode_s)[0] for t in ts])  # (time, drone, 3)
    mean_speed = np.linalg.norm(np.diff(points, axis=0), axis=2).sum(axis=0)
    mean_speed /= np.minimum(T, 1.0 / refs[:, 19]) if trajectory == "polynomial" else T
    # one period of a Lissajous curve need not fit 10 s exactly: within 10 %
    assert mean_speed == pytest.approx(np.full(16, speed), rel=0.1 if trajectory != "polynomial" else 0.02)


def test_the_velocity_is_the_positions_derivative_and_the_figure_eight_is_one():
    sim = _references(8, trajectory="figure8")
    refs, T = sim.episode["reference"], sim.task.episode_s
    for t in (0.3, 4.0, 9.5):
        p0, v = references_at(refs, t, T)
        p1, _ = references_at(refs, t + 1e-6, T)
        assert np.allclose((p1 - p0) / 1e-6, v, atol=1e-4)
    p, _ = references_at(refs, 1.234, T)
    x, y = p[:, 0], p[:, 1]
    A = sim.task.options.size_m
    assert np.allclose(y, (A / 2) * 2 * (x / A) * np.sqrt(1 - (x / A) ** 2) * np.sign(np.cos(refs[:, 13] * 1.234)))
    assert np.allclose(p[:, 2], sim.task.options.height_m)


def test_random_draws_all_three_kinds_and_starts_on_the_reference():
    sim = _references(300)
    kinds = sim.episode["reference"][:, 0]
    assert set(np.unique(kinds)) == {0.0, 1.0}
    assert 0.25 < (kinds == 1.0).mean() < 0.42  # a third are polynomials
    p, v = references_at(sim.episode["reference"], 0.0, sim.task.episode_s)
    assert np.abs(sim.states[:, 0:3] - p).max() <= sim.task.options.start_error_m + 1e-12
    assert np.allclose(sim.states[:, 3:6], v)
    assert np.allclose(sim.obs[:, 13:16], p - sim.states[:, 0:3])
    assert np.allclose(sim.obs[:, 25:28], v)


def test_following_succeeds_and_hovering_in_place_does_not():
    from agilequad.control import controller_pilot

    follower = controller_pilot("geometric", "track")
    good = evaluate("track", follower, 20, env_kwargs={**follower.env_kwargs, "speed_mps": 1.0})
    assert good.success_rate >= 0.9 and good.metrics["rms_error_m"] < 0.1

    def hover(obs):
        return np.full((len(obs), 4), 0.5 * 9.81 / 4)

    still = evaluate("track", hover, 20, env_kwargs={"speed_mps": 1.0})
    assert still.success_rate == 0.0
    assert math.isfinite(still.metrics["max_error_m"]) and still.metrics["max_error_m"] > 0.5
