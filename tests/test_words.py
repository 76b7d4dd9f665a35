"""Words that do not mislead: verdicts only from enough episodes, figures at their precision, and
nothing on stdout or stderr that the user did not ask for."""

import json
import re
import subprocess
import sys

import pytest

from tests.helpers import run_cli


@pytest.mark.slow  # a robustness table: `make test-all`
def test_robustness_gives_no_verdict_from_a_small_sample():
    proc = run_cli("robustness", "hover", "--episodes", 4, check=True)
    assert "no verdict from 4 episodes per condition, too small a sample" in proc.stdout
    assert "not met" not in proc.stdout and ": met" not in proc.stdout


def test_pilots_shows_the_realistic_figure_beside_robust():
    proc = run_cli("pilots", check=True)
    header = proc.stdout.splitlines()[0]
    assert header.index("realistic") < header.index("robust")
    hover = next(line for line in proc.stdout.splitlines() if line.startswith("hover "))
    card = json.loads((__import__("agilequad.pilots", fromlist=["card_path"]).card_path("hover")).read_text())
    realistic = next(r["success_rate"] for r in card["robustness"]["rows"] if r["condition"] == "realistic")
    assert f"{100 * realistic:.0f}%" in hover


def test_printed_and_saved_metrics_carry_no_float_noise(tmp_path):
    out = tmp_path / "e.json"
    proc = run_cli("eval", "dive", "--episodes", 5, "--json", out, check=True)
    for text in (proc.stdout, out.read_text()):
        assert not re.search(r"\d\.\d{13,}", text), re.search(r"\d\.\d{13,}", text)


def test_rendering_prints_nothing():
    code = (
        "import gymnasium as gym, agilequad\n"
        "env = gym.make('agilequad/Dive-v0', render_mode='rgb_array')\n"
        "env.reset(seed=0)\n"
        "assert env.render().shape == (360, 480, 3)\n"
        "env.close()\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout == "" and "pybullet build time" not in proc.stderr, (proc.stdout, proc.stderr)
