"""Exported pilots fly like the package's: ONNX, numpy (.npz + agilequad.deploy) and C, on
10,000 observations from real episodes."""

import shutil
import subprocess
import sys

import numpy as np
import pytest

import agilequad
from agilequad.envs import make_batch
from agilequad.pilots import bundled_names
from tests.helpers import run_cli


def real_observations(pilot, n=10_000, drones=100):
    """Observations the pilot meets in its own episodes (reset drones fly on)."""
    sim = make_batch(pilot.task, drones, **pilot.env_kwargs)
    sim.seed(range(2_000_000, 2_000_000 + drones))
    sim.reset()
    out = []
    while len(out) * drones < n:
        out.append(sim.obs.astype(np.float32).copy())
        sim.step(pilot(sim.obs))
        done = sim.terminated | sim.truncated
        if done.any():
            sim.reset(np.flatnonzero(done))
    return np.concatenate(out)[:n]


OUTPUT = {"thrust": "thrusts", "ctbr": "ctbr", "command": "commands"}
"""The exported output's name per action mode."""


@pytest.fixture(scope="module", params=bundled_names())
def exported(request, tmp_path_factory):
    from agilequad.export import export_pilot

    name = request.param
    folder = tmp_path_factory.mktemp(name)
    pilot = agilequad.load_pilot(name)
    for fmt, suffix in (("onnx", "onnx"), ("npz", "npz"), ("c", "h")):
        out = folder / f"{name}.{suffix}"
        if name == bundled_names()[0]:  # the first pilot through `agilequad export` (4 s a call), the rest in-process
            run_cli("export", "--pilot", name, "--format", fmt, "--out", out, check=True)
        else:
            export_pilot(pilot, fmt, out)
    obs = real_observations(pilot)
    return name, folder, obs, pilot(obs), OUTPUT[pilot.action_mode]


def test_onnx_matches_the_pilot_within_1e5(exported):
    import onnx
    import onnxruntime as ort

    task, folder, obs, expected, output = exported
    model = onnx.load(folder / f"{task}.onnx")
    onnx.checker.check_model(model)
    assert [i.name for i in model.graph.input] == ["observation"] and [o.name for o in model.graph.output] == [output]
    got = ort.InferenceSession(str(folder / f"{task}.onnx")).run([output], {"observation": obs})[0]
    assert got.dtype == np.float32 and got.shape == (10_000, 4)
    assert np.abs(got - expected).max() < 1e-5


def test_numpy_deploy_matches_and_imports_no_torch(exported):
    task, folder, obs, expected, _ = exported
    code = (
        "import sys, numpy as np; from agilequad.deploy import NumpyPilot;"
        f"p = NumpyPilot.load({str(folder / (task + '.npz'))!r});"
        f"obs = np.load({str(folder / 'obs.npy')!r}); np.save({str(folder / 'np_out.npy')!r}, p(obs));"
        "print(sorted(m for m in ('torch', 'stable_baselines3') if m in sys.modules))"
    )
    np.save(folder / "obs.npy", obs)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
    assert np.abs(np.load(folder / "np_out.npy") - expected).max() < 1e-5


HARNESS = r"""
#include <stdio.h>
#include "policy.h"
int main(int argc, char **argv) {
    FILE *in = fopen(argv[1], "rb"), *out = fopen(argv[2], "wb");
    float obs[AGILEQUAD_OBS_DIM], thrusts[AGILEQUAD_ACT_DIM];
    while (fread(obs, sizeof(float), AGILEQUAD_OBS_DIM, in) == AGILEQUAD_OBS_DIM) {
        agilequad_policy(obs, thrusts);
        fwrite(thrusts, sizeof(float), AGILEQUAD_ACT_DIM, out);
    }
    fclose(in); fclose(out);
    return 0;
}
"""


@pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler (cc) on this machine")
def test_c_header_compiles_and_matches_within_1e4(exported):
    task, folder, obs, expected, output = exported
    shutil.copy(folder / f"{task}.h", folder / "policy.h")
    text = (folder / "policy.h").read_text()
    assert "malloc" not in text and f"agilequad_policy(const float *obs, float *{output})" in text
    (folder / "harness.c").write_text(HARNESS)
    subprocess.run(["cc", "-std=c99", "-O2", "-Wall", "-Werror", "-o", str(folder / "harness"), str(folder / "harness.c"),
                    "-lm"], check=True, cwd=folder)  # fmt: skip
    obs.astype("<f4").tofile(folder / "obs.bin")
    subprocess.run([str(folder / "harness"), str(folder / "obs.bin"), str(folder / "c_out.bin")], check=True)
    got = np.fromfile(folder / "c_out.bin", dtype="<f4").reshape(-1, 4)
    assert got.shape == (10_000, 4) and np.abs(got - expected).max() < 1e-4


def test_export_refuses_bad_input_in_one_line(tmp_path):
    for args, message in (
        (["export", "--format", "onnx", "--out", tmp_path / "x.onnx"], "exactly one of --pilot NAME or --model PATH"),
        (["export", "--pilot", "dive", "--format", "onnx", "--out", tmp_path / "x.h"], "unsupported file type .h"),
        (["export", "--pilot", "doive", "--format", "npz", "--out", tmp_path / "x.npz"], "no bundled pilot 'doive'"),
    ):
        proc = run_cli(*args)
        assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1 and message in proc.stderr
