"""Faults that real runs meet: diverging states, full disks, kill -9, corrupt checkpoints, two
runs in one folder. Each has a line in docs/reliability.md."""

import os
import random
import subprocess
import sys
import time
import warnings
import zipfile
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from agilequad.dynamics.rigid_body import NON_FINITE, OVER_RATE
from agilequad.envs import make_batch
from agilequad.envs.core import OBS_BOUND
from agilequad.models import read_meta
from agilequad.training.run_folder import checkpoint_files, readable
from tests.helpers import ROOT, cli_command, run_cli

# ---------------------------------------------------------------------------------- divergence


def test_constant_random_thrusts_never_raise_and_diverged_drones_are_flagged():
    rng = np.random.default_rng(0)
    sim = make_batch("slalom", 64, max_body_rate_radps=1e9)  # no gyro limit: let the states blow up
    sim.seed(range(64))
    sim.reset()
    thrusts = rng.uniform(0.0, sim.max_thrust, (64, 4))
    ended = np.zeros(64, bool)
    for _ in range(400):  # no reset: finished drones keep being stepped
        sim.step(thrusts)
        ended |= sim.divergence == NON_FINITE
        assert np.isfinite(sim.obs[sim.divergence > 0]).all()
        assert (np.abs(sim.obs[sim.divergence > 0]) <= OBS_BOUND).all()
    assert ended.any()  # some blew up (|omega| grows without bound under constant torque) ...
    assert sim.terminated[ended].all() and not sim.success[ended].any()


def test_gyro_limit_ends_the_episode_as_the_tasks_failure():
    env = gym.make("agilequad/Flip-v0", recover=True).unwrapped
    env.reset(seed=0)
    env.sim.states[0, 10] = 40.0  # rad/s, beyond the default 35 rad/s limit
    obs, reward, terminated, truncated, info = env.step(np.full(4, 1.22625, np.float32))
    assert terminated and not info["is_success"] and info["diverged"] == "body rate above the gyro limit"
    assert info["reward_terms"]["crash"] == -1000.0 and reward == pytest.approx(sum(info["reward_terms"].values()))
    assert info["episode_metrics"]["crashed"] == 1.0


def test_a_blown_up_drone_does_not_disturb_the_rest_of_the_batch():
    hover = np.full((3, 4), 1.22625)
    a, b = make_batch("dive", 3), make_batch("dive", 3)
    for sim in (a, b):
        sim.seed([1, 2, 3])
        sim.reset()
    a.states[1, 6:10] = 0.0  # a quaternion of norm 0: the old kernel raised ZeroDivisionError here
    a.step(hover)
    b.step(hover)
    assert a.divergence.tolist() == [0, NON_FINITE, 0] and a.terminated[1]
    assert np.array_equal(a.states[[0, 2]], b.states[[0, 2]]) and np.array_equal(a.reward[[0, 2]], b.reward[[0, 2]])
    assert np.isfinite(a.reward).all() and np.isfinite(a.obs).all()


def test_stepping_a_finished_single_env_warns_and_repeats_the_final_observation():
    env = gym.make("agilequad/Dive-v0").unwrapped
    env.reset(seed=0)
    terminated = False
    while not terminated:
        obs, _, terminated, _, _ = env.step(np.zeros(4, np.float32))  # free fall into the ground
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        again, reward, term2, _, _ = env.step(np.zeros(4, np.float32))
    assert any("call reset() first" in str(w.message) for w in caught)
    assert np.array_equal(again, obs) and reward == 0.0 and term2
    assert env.observation_space.contains(again)


def test_over_rate_is_flagged_by_the_integrator():
    from agilequad.dynamics import VehicleParams
    from agilequad.dynamics.rigid_body import hover_state, integrate_inplace

    x = hover_state(2, (0, 0, 5))
    x[1, 12] = 50.0
    p = np.tile(VehicleParams().packed(), (2, 1))
    status = integrate_inplace(x, np.full((2, 4), 1.22625), p, 0.05, 1, 1, 35.0)
    assert status.tolist() == [0, OVER_RATE]


# --------------------------------------------------------------------------- training runs

FAST = ["--n-envs", "8", "--hp", "n_steps=32", "--hp", "batch_size=128", "--hp", "n_epochs=2",
        "--hp", "eval_freq=1000000", "--hp", "checkpoint_freq=512", "--no-progress"]  # fmt: skip
"""Tiny runs with a checkpoint every 512 env-steps (two rollouts) and no evaluations during training."""


def _steps(run: Path) -> int:
    best = 0
    for path in checkpoint_files(run):
        if readable(path) is None:
            best = max(best, int(read_meta(path)["num_timesteps"]))
    return best


def _all_complete(run: Path) -> None:
    for path in checkpoint_files(run):
        assert readable(path) is None, f"half-written file {path}"


@pytest.mark.slow(sampled=False)  # several trainings killed at random moments: `make test-all`
def test_kill_9_at_random_moments_always_resumes(tmp_path):
    run = tmp_path / "run"
    moments = random.Random(15).sample([2.5, 3.0, 3.5, 4.0, 4.5, 5.0, 5.5, 6.0], 4)
    previous = 0
    for k, delay in enumerate(moments):
        args = ["train", "dive", "--timesteps", 400_000, "--out", run, *FAST] if k == 0 else ["train", "--resume", run, "--no-progress"]  # fmt: skip
        proc = subprocess.Popen(cli_command(*args), cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        time.sleep(delay)
        proc.kill()
        proc.wait()
        _all_complete(run)
        steps = _steps(run)
        assert steps >= previous, (k, delay, steps, previous)
        previous = steps
    done = run_cli("train", "--resume", run, "--timesteps", 256, "--no-progress")
    assert done.returncode == 0, done.stderr
    assert read_meta(run / "model.zip")["num_timesteps"] >= previous + 256
    assert not [p for p in (run / "checkpoints").iterdir() if p.name.startswith(".")]  # no temporary leftovers


@pytest.mark.slow  # two trainings: `make test-all`
def test_resume_skips_a_corrupt_newest_checkpoint_with_one_warning_line(tmp_path):
    run = tmp_path / "run"
    run_cli("train", "dive", "--timesteps", 1500, "--out", run, *FAST, check=True)
    steps = sorted((read_meta(p)["num_timesteps"], p) for p in (run / "checkpoints").glob("step-*.zip"))
    (run / "model.zip").unlink()  # as if the run had been killed before it finished
    newest, second = steps[-1][1], steps[-2]
    for path in (newest, run / "checkpoints" / "latest.zip"):
        data = path.read_bytes()
        path.write_bytes(data[: len(data) // 2])  # truncated mid-write
    proc = run_cli("train", "--resume", run, "--timesteps", 256, "--no-progress")
    assert proc.returncode == 0, proc.stderr
    warnings_ = [line for line in proc.stderr.splitlines() if line.startswith("agilequad: warning")]
    assert len(warnings_) == 2 and any(newest.name in w for w in warnings_) and "Traceback" not in proc.stderr
    assert second[0] + 256 <= read_meta(run / "model.zip")["num_timesteps"] < steps[-1][0] + 256


@pytest.mark.slow  # two trainings, one killed: `make test-all`
def test_a_second_training_in_the_same_folder_is_refused_and_a_killed_one_leaves_no_lock(tmp_path):
    run = tmp_path / "run"
    first = subprocess.Popen(
        cli_command("train", "dive", "--timesteps", 400_000, "--out", run, *FAST),
        cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    try:
        deadline = time.time() + 60
        while not (run / "checkpoints" / "latest.zip").exists():
            assert time.time() < deadline and first.poll() is None
            time.sleep(0.2)
        second = run_cli("train", "--resume", run, "--no-progress")
        lines = second.stderr.strip().splitlines()
        assert second.returncode == 2 and len(lines) == 1 and "in use by another training (pid" in lines[0]
        again = run_cli("train", "dive", "--out", run, "--no-progress")
        assert again.returncode == 2 and "in use by another training" in again.stderr
        assert first.poll() is None  # the first one runs on
    finally:
        first.kill()
        first.wait()
    resumed = run_cli("train", "--resume", run, "--timesteps", 256, "--no-progress")
    assert resumed.returncode == 0, resumed.stderr


def test_files_are_readable_as_the_umask_allows_and_old_checkpoints_are_pruned(tmp_path):
    run = tmp_path / "run"
    run_cli("train", "dive", "--timesteps", 3000, "--out", run, *FAST, "--keep-checkpoints", 2, check=True)
    umask = os.umask(0)
    os.umask(umask)
    for path in [run / "model.zip", *(run / "checkpoints").glob("*.zip")]:
        assert path.stat().st_mode & 0o777 == 0o666 & ~umask, path
    assert len(list((run / "checkpoints").glob("step-*.zip"))) == 2


def test_a_run_killed_before_its_first_checkpoint_starts_again(tmp_path):
    run = tmp_path / "run"
    proc = subprocess.Popen(cli_command("train", "dive", "--timesteps", 400_000, "--out", run, *FAST), cwd=ROOT,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
    deadline = time.time() + 60
    while not (run / "config.yaml").exists():
        assert time.time() < deadline
        time.sleep(0.05)
    proc.kill()
    proc.wait()
    for path in (run / "checkpoints").glob("*.zip"):  # if it got that far, make it a run without checkpoints
        path.unlink()
    resumed = run_cli("train", "--resume", run, "--timesteps", 256, "--no-progress")
    assert resumed.returncode == 0, resumed.stderr
    assert read_meta(run / "model.zip")["num_timesteps"] >= 256


# --------------------------------------------------------------------------------- full disk


@pytest.fixture
def small_disk(tmp_path):
    """A 2 MB tmpfs, where mounting is permitted (root in a container that allows it)."""
    mount = tmp_path / "small"
    mount.mkdir()
    proc = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=2m", "tmpfs", str(mount)], capture_output=True)
    if proc.returncode != 0:
        pytest.skip(f"cannot mount a small tmpfs here ({proc.stderr.decode().strip() or 'not permitted'})")
    try:
        yield mount
    finally:
        subprocess.run(["umount", "-l", str(mount)], check=False)


def test_a_full_disk_gives_one_line_and_keeps_the_earlier_checkpoints(small_disk):
    run = small_disk / "run"
    proc = run_cli("train", "dive", "--timesteps", 20_480, "--out", run, *FAST)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode != 0 and len(lines) == 1, proc.stderr
    line = lines[0]
    assert line.startswith("agilequad: error: could not write ") and "No space left on device" in line
    assert f"agilequad train --resume {run}" in line and "last good checkpoint" in line
    good = [p for p in checkpoint_files(run) if readable(p) is None]
    assert good and str(good[0]) in line or any(str(p) in line for p in good)
    _all_complete(run)


def test_a_read_only_run_folder_gives_one_line(tmp_path):
    if os.geteuid() == 0:
        pytest.skip("root writes into read-only folders; the full-disk test covers failed writes")
    run = tmp_path / "ro"
    run.mkdir()
    run.chmod(0o555)
    proc = run_cli("train", "dive", "--timesteps", 600, "--out", run, *FAST)
    assert proc.returncode != 0 and len(proc.stderr.strip().splitlines()) == 1, proc.stderr


def test_write_failure_message_names_the_file_and_the_resume_command(tmp_path):
    import errno

    from agilequad.training.run_folder import write_failure

    err = write_failure(OSError(errno.ENOSPC, "No space left on device", str(tmp_path / "x.zip")), tmp_path)
    assert str(err) == (
        f"could not write {tmp_path / 'x.zip'}: No space left on device; no checkpoint was saved; "
        f"free some space and continue with: agilequad train --resume {tmp_path}"
    )
    assert write_failure(OSError(errno.ENOENT, "No such file"), tmp_path) is None  # not a write failure: a bug


def test_zip_integrity_check_finds_a_flipped_byte(tmp_path):
    src = ROOT / "agilequad" / "pilots" / "hover.zip"
    data = bytearray(src.read_bytes())
    with zipfile.ZipFile(src) as archive:
        info = archive.infolist()[0]
    data[info.header_offset + 30 + len(info.filename) + 5] ^= 0xFF  # inside the first entry's data
    bad = tmp_path / "bad.zip"
    bad.write_bytes(bytes(data))
    assert readable(bad) is not None and readable(src) is None


if __name__ == "__main__":
    sys.exit(pytest.main([__file__, "-q"]))


def test_a_failed_start_leaves_no_folder(tmp_path):
    for args in (["train", "flip", "--hp", "n_epoch=3"], ["train", "dive", "--init-from", tmp_path / "missing.zip"]):
        run = tmp_path / "run"
        proc = run_cli(*args, "--out", run, "--timesteps", 256, "--no-progress")
        assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1, proc.stderr
        assert not run.exists(), sorted(p.name for p in run.iterdir())
    kept = tmp_path / "kept"
    kept.mkdir()
    (kept / "notes.txt").write_text("mine")  # a folder that was not empty keeps what it had
    run_cli("train", "flip", "--hp", "n_epoch=3", "--out", kept, "--no-progress")
    assert (kept / "notes.txt").read_text() == "mine"


def test_sigterm_during_a_pretrain_stage_stops_at_the_last_stage_and_resumes_from_there(tmp_path):
    import json
    import signal

    run, small = tmp_path / "run", "{teacher: airframe-hover, steps: 512, epochs: 1}"
    stages = f"pretrain=[{small}, {{teacher: airframe-hover, steps: 400000, epochs: 1}}]"
    proc = subprocess.Popen(cli_command("train", "hover", "--profile", "generalist-student", "--n-envs", 8,
                                        "--no-progress", "--hp", stages, "--out", run),
                            cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)  # fmt: skip
    deadline = time.time() + 120
    while not (run / "checkpoints" / "step-0.zip").exists():  # the first stage's checkpoint
        assert time.time() < deadline and proc.poll() is None
        time.sleep(0.05)
    time.sleep(1.0)  # into the second stage's demonstrations
    proc.send_signal(signal.SIGTERM)
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 128 + signal.SIGTERM, stderr
    assert "SIGTERM at 0 steps; checkpoint saved to" in stderr and "Traceback" not in stderr
    assert len(json.loads((run / "pretrain.json").read_text())) == 1 and not (run / "model.zip").exists()
    resumed = run_cli("train", "--resume", run, "--hp", f"pretrain=[{small}, {small}]", check=True)
    assert "pretrain (stage 2 of 2): 512 env-steps" in resumed.stderr and (run / "model.zip").exists()
