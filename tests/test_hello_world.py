"""The plain-SB3 hello world of docs/python.md learns: the page's own block (SB3's PPO and MlpPolicy
on make_vec_env) flies the hover at >= 95 % of 100 fresh episodes, and agilequad's evaluator,
after `agilequad import`, agrees (slow tier: about 5 minutes on 2 cores)."""

import ast
import json
import re
import subprocess
import sys

import pytest

from tests.helpers import ROOT, run_cli
from tests.test_docs import SLOW_MARK


def hello_world() -> str:
    blocks = re.findall(r"```python\n(.*?)```", (ROOT / "docs" / "python.md").read_text(), re.S)
    return next(code for code in blocks if SLOW_MARK in code)


@pytest.mark.slow(sampled=False)  # five minutes of plain SB3
def test_plain_sb3_learns_to_hover_and_agilequad_judges_the_result(tmp_path):
    code = hello_world()
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=1800, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    rate = int(re.search(r"success (\d+)%", proc.stdout).group(1))
    assert rate >= 95, proc.stdout
    env_kwargs = re.search(r"env_kwargs = (\{.*?\n\})", code, re.S).group(1)
    options = {k: v for k, v in ast.literal_eval(env_kwargs).items() if k != "normalize_actions"}
    run_cli("import", tmp_path / "hover-sb3.zip", "--task", "hover", "--vecnormalize", tmp_path / "vecnormalize.pkl",
            "--trust-pickle", "--env-kwargs", json.dumps(options), "--out", tmp_path / "pilot.zip", check=True)  # fmt: skip
    judged = run_cli("eval", "hover", "--model", tmp_path / "pilot.zip", "--episodes", 100, check=True)
    assert float(re.search(r"success rate\s+([\d.]+) %", judged.stdout).group(1)) >= 90, judged.stdout
