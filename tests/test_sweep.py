"""agilequad sweep on Ray Tune: a real small sweep on this machine, its summary, Ctrl-C and --resume."""

import json
import os
import signal
import subprocess
import time

import pytest

from agilequad.errors import ConfigError
from agilequad.training.sweep import parse_grid, parse_seeds, plan_trials
from tests.helpers import cli_command, run_cli

pytest.importorskip("ray", reason="Ray Tune is not installed (pip install 'agilequad[sweep]')")

SMALL = ["--n-envs", "8", "--hp", "n_steps=32", "--hp", "batch_size=128", "--hp", "n_epochs=1", "--hp",
         "eval_freq=1024", "--hp", "eval_episodes=4", "--hp", "checkpoint_freq=512"]  # fmt: skip


def test_seeds_and_grids_parse_and_plan_every_combination():
    assert parse_seeds("0-3,8") == [0, 1, 2, 3, 8]
    grid = parse_grid([("learning_rate", "1e-4,3e-4"), ("n_epochs", "5")])
    assert grid == {"learning_rate": [1e-4, 3e-4], "n_epochs": [5]}
    trials = plan_trials([0, 1], grid)
    assert [t["name"] for t in trials] == ["seed0-learning_rate=0.0001-n_epochs=5", "seed1-learning_rate=0.0001-n_epochs=5",
                                           "seed0-learning_rate=0.0003-n_epochs=5", "seed1-learning_rate=0.0003-n_epochs=5"]  # fmt: skip
    for bad in ("x-3", "1,1", ""):
        with pytest.raises(ConfigError):
            parse_seeds(bad)


@pytest.mark.slow  # Ray imported for each case: `make test-all`
def test_bad_sweeps_are_refused_in_one_line_before_ray_starts(tmp_path):
    for args, message in (
        (["sweep", "hover", "--hp", "n_epoch=1,2", "--out", tmp_path / "a"], "n_epoch"),
        (["sweep", "--resume", tmp_path], "no sweep.json"),
        (["sweep"], "name a task"),
        (["sweep", "hover", "--stop-at-success", "1.5", "--out", tmp_path / "b"], "stop-at-success"),
        (["sweep", "hover", "--cpus-per-trial", "0", "--out", tmp_path / "c"], "cpus-per-trial"),
    ):
        proc = run_cli(*args)
        assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1 and message in proc.stderr, (
            proc.stderr
        )


@pytest.mark.slow  # a Ray cluster and three trainings: `make test-all`
def test_a_sweep_writes_run_folders_a_summary_and_the_best_model(tmp_path):
    out = tmp_path / "sweep"
    cpus = min(2, os.cpu_count() or 1)  # one trial at a time on 2 cores
    proc = run_cli("sweep", "hover", "--seeds", "0-1", "--timesteps", 2048, *SMALL, "--stop-at-success", "1.0",
                   "--cpus-per-trial", cpus, "--out", out, check=True)  # fmt: skip
    assert "trial" in proc.stdout and "env-steps" in proc.stdout  # Tune's live table, then ours
    summary = json.loads((out / "summary.json").read_text())
    assert summary["of"] == 2 and all(r["finished"] for r in summary["trials"])
    for row in summary["trials"]:
        run = out / "trials" / row["trial"]
        for name in ("config.yaml", "command.txt", "model.zip", "eval.json", "tb"):
            assert (run / name).exists(), name
        assert row["env_steps"] == 2048 and 0 <= row["final_success"] <= 1 and row["history"]
        command = (run / "command.txt").read_text().split("  ", 2)[-1]
        assert command.startswith("agilequad train hover") and "--stop-at-success 1.0" in command
        assert f"--threads {cpus}" in command
    assert (out / "best_model.zip").exists() and (out / "summary.png").stat().st_size > 0
    assert "| seed0" in (out / "summary.md").read_text() and "| seed1" in (out / "summary.md").read_text()


@pytest.mark.slow(sampled=False)  # a minute-long Ray sweep stopped and resumed: `make test-all`
def test_ctrl_c_stops_every_trial_and_resume_finishes_them(tmp_path):
    out = tmp_path / "sweep"
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen(cli_command("sweep", "hover", "--seeds", "0-1", "--timesteps", 40_960, *SMALL,
                                        "--out", out), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)  # fmt: skip
    deadline = time.time() + 300
    while time.time() < deadline and len(list(out.glob("trials/*/checkpoints/step-*.zip"))) < 2:
        time.sleep(1)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=180)
    assert proc.returncode == 1 and "continue with: agilequad sweep --resume" in err, err[-1500:]
    assert not list(out.glob("trials/*/eval.json"))  # stopped before any trial finished
    assert list(out.glob("trials/*/checkpoints/latest.zip"))
    run_cli("sweep", "--resume", out, check=True)
    summary = json.loads((out / "summary.json").read_text())
    assert all(r["finished"] and r["env_steps"] == 40_960 for r in summary["trials"])


@pytest.mark.slow(sampled=False)  # two Ray nodes
def test_a_sweep_runs_on_a_two_node_ray_cluster(tmp_path):
    """`ray start --head`, a second node joining it, then `agilequad sweep --address` on them (all on
    the loopback address), as docs/python.md describes for a cluster of machines."""
    import secrets
    import shutil
    import sys
    from pathlib import Path

    ray = shutil.which("ray", path=str(Path(sys.executable).parent))
    token = tmp_path / "auth_token"
    token.write_text(secrets.token_hex(32))  # Ray's token authentication: every node and client holds it
    env = {**os.environ, "RAY_AUTH_TOKEN_PATH": str(token), "RAY_USAGE_STATS_ENABLED": "0"}
    port = 20000 + secrets.randbelow(20000)
    head = ["--node-ip-address", "127.0.0.1", "--num-cpus", "1", "--disable-usage-stats"]
    try:
        for args in (["--head", "--port", str(port), "--include-dashboard=false", *head],
                     ["--address", f"127.0.0.1:{port}", *head]):  # fmt: skip
            started = subprocess.run([ray, "start", *args], capture_output=True, text=True, timeout=120, env=env)
            assert started.returncode == 0, started.stderr[-2000:]
        for _ in range(30):  # the second node shows in the status within a few seconds
            status = subprocess.run([ray, "status", "--address", f"127.0.0.1:{port}"], capture_output=True, text=True,
                                    timeout=60, env=env)  # fmt: skip
            if status.stdout.count(" node_") == 2:
                break
            time.sleep(2)
        assert status.stdout.count(" node_") == 2, status.stdout
        out = tmp_path / "sweep"
        proc = subprocess.run(cli_command("sweep", "hover", "--seeds", "0-1", "--timesteps", 1024, *SMALL, "--address",
                                          f"127.0.0.1:{port}", "--out", out), capture_output=True, text=True,
                              timeout=600, env=env)  # fmt: skip
        assert proc.returncode == 0, proc.stderr[-2000:]
        summary = json.loads((out / "summary.json").read_text())
        assert summary["of"] == 2 and all(r["finished"] and r["env_steps"] == 1024 for r in summary["trials"])
    finally:
        subprocess.run([ray, "stop", "--force"], capture_output=True, timeout=120, env=env)
