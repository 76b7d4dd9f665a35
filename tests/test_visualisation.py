"""Frames, plots, videos and the demo, all headless."""

import imageio.v2 as imageio
import numpy as np
import pytest

from agilequad.envs import make_batch
from agilequad.evaluation import evaluate
from agilequad.figures.plots import plot_episode
from agilequad.figures.video import episode_frames, write_video
from agilequad.pilots import pilot_path
from agilequad.scene import SceneRenderer, quadrotor_urdf
from agilequad.tasks import TASKS, own_task
from agilequad.tasks.presentation import Episode
from tests.helpers import run_cli

OWN = [t for t in TASKS if own_task(t)]
"""The package's own tasks (a plugin's task ships no pilot)."""


def hover_pilot(obs):
    return np.full((len(obs), 4), 1.22625)


@pytest.mark.parametrize("task", list(TASKS))
def test_rgb_frames_show_the_drone(task):
    sim = make_batch(task, 1)
    sim.seed([0])
    sim.reset()
    r = SceneRenderer(sim.task, sim.params, 320, 240)
    try:
        r.start_episode(sim.episode_data(0))
        with_drone = r.draw(sim.states[0])
        assert with_drone.shape == (240, 320, 3) and with_drone.dtype == np.uint8
        assert with_drone.std() > 5  # not blank
        r.hide_drone()
        view, proj = r._view(sim.states[0, :3])
        _, _, rgba, _, _ = r.pb.getCameraImage(320, 240, view, proj, renderer=r.pb.ER_TINY_RENDERER,
                                               physicsClientId=r.client)  # fmt: skip
        empty = np.asarray(rgba, np.uint8).reshape(240, 320, 4)[:, :, :3]
        changed = np.abs(with_drone.astype(int) - empty).sum(axis=2) > 30
        assert changed.sum() >= 150, changed.sum()  # pixels where the drone stands: large enough to see its attitude
        rows, cols = np.nonzero(changed)
        assert 40 <= rows.mean() <= 200 and 60 <= cols.mean() <= 260  # near the middle: the camera follows it
    finally:
        r.close()


def test_env_render_rgb_array():
    import gymnasium as gym

    env = gym.make("agilequad/Slalom-v0", render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.ndim == 3 and frame.shape[2] == 3 and frame.dtype == np.uint8
    env.close()


def test_human_render_without_display_says_so(monkeypatch):
    import gymnasium as gym

    from agilequad.scene import NoDisplayError

    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    env = gym.make("agilequad/Flip-v0", render_mode="human").unwrapped
    env.reset(seed=0)
    with pytest.raises(NoDisplayError, match="needs a display"):
        env.render()


def test_urdf_is_to_scale_with_coloured_front():
    text = quadrotor_urdf()
    assert text.count("<cylinder") == 4 and text.count('xyz="0.0750 0.0750 0.015"') == 1
    assert "0.85 0.15 0.1 1" in text  # front colour


@pytest.fixture(scope="module")
def episodes():
    out = {}
    for task in TASKS:
        _, traj = evaluate(task, hover_pilot, 1, record=True, env_kwargs={"max_episode_steps": 30})
        out[task] = Episode(make_batch(task, 1).task, traj)
    return out


@pytest.mark.parametrize("task,count", [("flip", 3), ("dive", 4), ("slalom", 4), ("hover", 4)])
def test_plots_write_png_files(task, count, episodes, tmp_path):
    files = plot_episode(episodes[task], tmp_path)
    assert len(files) == count
    for f in files:
        assert f.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and f.stat().st_size > 5000


@pytest.mark.parametrize("suffix", [".mp4", ".gif"])
def test_video_decodes_with_one_frame_per_step(suffix, episodes, tmp_path):
    ep = episodes["dive"]
    path = write_video(episode_frames(ep, 0.05, 96, 64), tmp_path / f"dive{suffix}", 20)
    frames = [f for f in imageio.get_reader(path)]  # list() trips over the reader's infinite length hint
    assert len(frames) == len(ep.states) == 31
    assert frames[0].shape[:2] == (64, 96)


def test_plot_training_from_a_run(tmp_path):
    from tests.helpers import TINY

    run_cli("train", "dive", "--timesteps", 600, "--out", tmp_path / "run", *TINY, check=True)
    proc = run_cli("plot-training", tmp_path / "run", check=True)
    assert (tmp_path / "run" / "learning_curves.png").stat().st_size > 5000, proc.stdout


def test_plot_training_on_a_folder_without_logs(tmp_path):
    proc = run_cli("plot-training", tmp_path)
    assert proc.returncode == 2 and "no TensorBoard logs" in proc.stderr


@pytest.mark.skipif(not all(pilot_path(t).exists() for t in OWN), reason="a bundled pilot is missing")
@pytest.mark.slow  # every bundled pilot filmed: `make test-all`
def test_demo_runs_end_to_end_on_the_bundled_pilots(tmp_path):
    proc = run_cli("demo", "--out", tmp_path / "demo", "--max-steps", 25, "--size", "96x64", check=True)
    for task in OWN:
        assert (tmp_path / "demo" / task / f"{task}.mp4").stat().st_size > 0
        assert (tmp_path / "demo" / task / f"{task}_thrusts.png").exists()
        assert "<canvas" in (tmp_path / "demo" / task / f"{task}.html").read_text()
    assert "demo finished" in proc.stdout and "success" in proc.stdout


def test_plot_training_marks_the_curriculum_stage_ends(tmp_path):
    import yaml

    from agilequad.figures.plots import _curriculum_ends
    from agilequad.training.config import load_profile

    hp = load_profile("flip")
    (tmp_path / "config.yaml").write_text(yaml.safe_dump({"hyperparams": hp}))
    assert _curriculum_ends(tmp_path) == [stage["until"] for stage in hp["curriculum"]] == [1_000_000, 8_000_000]
    (tmp_path / "config.yaml").write_text(yaml.safe_dump({"hyperparams": {**hp, "n_timesteps": 1000}}))
    assert _curriculum_ends(tmp_path) == []  # a run shorter than its curriculum never left stage 1


def test_plot_training_without_evaluations_notes_it_and_shows_the_final_one(tmp_path):
    from tests.helpers import TINY

    run_cli("train", "hover", "--timesteps", 256, "--out", tmp_path / "run", *TINY, "--hp", "eval_freq=100000",
            check=True)  # fmt: skip
    from agilequad.figures.plots import read_scalars

    assert "eval/success_rate" not in read_scalars(tmp_path / "run")
    run_cli("plot-training", tmp_path / "run", "--out", tmp_path / "curves.png", check=True)
    assert (tmp_path / "curves.png").stat().st_size > 5000


@pytest.mark.parametrize("task", ["dive", "slalom"])
def test_a_minimap_keeps_the_overview_of_tasks_that_cover_ground(task):
    from agilequad.figures.video import minimap

    assert make_batch(task, 1).task.presentation.camera.minimap in ("top", "side")
    _, traj = evaluate(task, hover_pilot, 1, record=True, env_kwargs={"max_episode_steps": 40})
    ep = Episode(make_batch(task, 1).task, traj)
    base = np.full((360, 480, 3), 90, np.uint8)
    first, last = minimap(base, ep, 0, "side" if task == "dive" else "top"), minimap(base, ep, 40, "top")
    corner = (slice(22, 22 + int(360 * 0.42)), slice(480 - int(480 * 0.3) - 4, 476))
    assert first[corner].mean() > 180 and (first[:20] == 90).all()  # a light box in the top-right corner only
    red = (last[corner][..., 0] > 200) & (last[corner][..., 1] < 60)
    assert red.sum() >= 9  # the drone's dot
