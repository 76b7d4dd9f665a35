"""Running the real CLI in a subprocess."""

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

TINY = ["--n-envs", "8", "--hp", "n_steps=32", "--hp", "batch_size=128", "--hp", "n_epochs=2",
        "--hp", "eval_freq=512", "--hp", "eval_episodes=4", "--hp", "checkpoint_freq=512", "--no-progress"]  # fmt: skip


def cli_command(*args) -> list[str]:
    return [sys.executable, "-m", "agilequad.cli", *map(str, args)]


def run_cli(*args, timeout=600, check=False) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.run(cli_command(*args), capture_output=True, text=True, timeout=timeout, cwd=ROOT, env=env)
    if check and proc.returncode != 0:
        raise AssertionError(f"exit {proc.returncode}\nstdout:\n{proc.stdout}\nstderr:\n{proc.stderr}")
    return proc
