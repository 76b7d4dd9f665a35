"""``agilequad export --format crazyflie``: the out-of-tree controller compiles against the
firmware's interface and, fed the states the simulator flew, commands what the pilot commands."""

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from agilequad.export.crazyflie import FIRMWARE_ORDER
from tests.helpers import run_cli

STUB = Path(__file__).parent / "data" / "crazyflie_stub"
TINY = ["--hp", "n_envs=64", "--hp", "eval_episodes=4", "--hp", "eval_freq=8192", "--hp", "checkpoint_freq=8192",
        "--timesteps", "8192", "--no-progress"]  # fmt: skip
HARNESS = r"""
#include <stdio.h>
#include "controller.h"
/* reads steps of (state 13, setpoint 3, main-loop tick) floats; writes M1..M4 per step, then the held ones */
int main(int argc, char **argv) {
    FILE *in = fopen(argv[1], "rb"), *out = fopen(argv[2], "wb");
    float row[17];
    controllerOutOfTreeInit();
    if (!controllerOutOfTreeTest()) return 1;
    while (fread(row, sizeof(float), 17, in) == 17) {
        state_t state = {0}; sensorData_t sensors = {0}; setpoint_t setpoint = {0}; control_t control = {0};
        state.position.x = row[0]; state.position.y = row[1]; state.position.z = row[2];
        state.velocity.x = row[3]; state.velocity.y = row[4]; state.velocity.z = row[5];
        state.attitudeQuaternion.w = row[6]; state.attitudeQuaternion.x = row[7];
        state.attitudeQuaternion.y = row[8]; state.attitudeQuaternion.z = row[9];
        sensors.gyro.x = row[10] * 57.29577951308232f; sensors.gyro.y = row[11] * 57.29577951308232f;
        sensors.gyro.z = row[12] * 57.29577951308232f;
        setpoint.position.x = row[13]; setpoint.position.y = row[14]; setpoint.position.z = row[15];
        controllerOutOfTree(&control, &setpoint, &sensors, &state, (stabilizerStep_t)row[16]);
        if (control.controlMode != controlModeForce) return 2;
        fwrite(control.normalizedForces, sizeof(float), 4, out);
        controllerOutOfTree(&control, &setpoint, &sensors, &state, (stabilizerStep_t)row[16] + 1);
        fwrite(control.normalizedForces, sizeof(float), 4, out);
    }
    fclose(out);
    return 0;
}
"""


PROFILES = {"command": ["--profile", "generalist"], "thrust": ["--vehicle", "crazyflie"],
            "ctbr": ["--profile", "ctbr", "--vehicle", "crazyflie"]}  # fmt: skip


def _firmware_command(sim, action: np.ndarray) -> np.ndarray:
    """The motor commands (4,) in [0, 1], our order, that drone 0 of ``sim`` is sent for ``action``
    at the start of its step: a ctbr command through the rate loop on its body rates then."""
    if sim.commanded:
        return np.clip(action[0], 0.0, 1.0)
    if not sim.ctbr:
        return sim.airframe.command(np.clip(action[0], 0.0, sim.max_thrusts[0]))
    from agilequad.dynamics.rate_control import mix_ctbr

    thrusts = np.empty(4)
    mix_ctbr(sim._clip_ctbr(action.astype(np.float64))[0], sim.states[0], sim._control[0], thrusts)
    return sim.airframe.command(thrusts)


@pytest.fixture(scope="module", params=["command", "ctbr", pytest.param("thrust", marks=pytest.mark.slow)])
def exported(request, tmp_path_factory):
    """A tiny hover pilot (the generalist's profile in command mode, a ctbr pilot or a thrust pilot
    trained on the Crazyflie), its flight in the simulator on the Crazyflie, and its export."""
    import agilequad
    from agilequad.evaluation import evaluate

    folder = tmp_path_factory.mktemp(f"cf-{request.param}")
    args = PROFILES[request.param]
    run_cli("train", "hover", *args, "--out", str(folder / "run"), *TINY, check=True)
    model = folder / "run" / "model.zip"
    pilot = agilequad.load_pilot(str(model))
    kwargs = {**pilot.env_kwargs, "vehicle": "crazyflie"}
    _, traj = evaluate("hover", pilot, 1, env_kwargs=kwargs, record=True)
    steps = min(40, int(traj["lengths"][0]))  # a tiny pilot may crash early: what it flew
    states, setpoint = traj["states"][:steps, 0], traj["episode_data"]["setpoint"][0]
    # What the pilot commanded, replayed on the same states (motor commands in [0, 1]).
    from agilequad.envs import make_batch

    sim = make_batch("hover", 1, **kwargs)
    sim.seed([1_000_000])
    sim.reset()
    expected = []
    for k in range(steps):
        action = pilot(sim.obs.astype(np.float32))
        expected.append(_firmware_command(sim, action))
        sim.step(action.astype(np.float32))
        assert np.allclose(sim.states[0], traj["states"][k + 1, 0])
    out = folder / "controller.c"
    run_cli("export", "--model", str(model), "--format", "crazyflie", "--out", str(out), check=True)
    rate = float(kwargs.get("control_rate_hz") or 20.0)
    ticks = np.arange(steps) * (1000.0 / rate)
    rows = np.concatenate([states, np.tile(setpoint, (steps, 1)), ticks[:, None]], axis=1)
    return folder, out, rows, np.array(expected)


@pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler (cc) on this machine")
def test_controller_compiles_and_commands_what_the_pilot_does(exported):
    folder, source, rows, expected = exported
    (folder / "harness.c").write_text(HARNESS)
    binary = folder / "harness"
    subprocess.run(["cc", "-std=c99", "-O2", "-Wall", "-Werror", "-I", str(STUB), "-o", str(binary),
                    str(folder / "harness.c"), str(source), "-lm"], check=True)  # fmt: skip
    rows.astype("<f4").tofile(folder / "rows.bin")
    subprocess.run([str(binary), str(folder / "rows.bin"), str(folder / "out.bin")], check=True)
    got = np.fromfile(folder / "out.bin", dtype="<f4").reshape(-1, 2, 4)
    firmware = expected[:, list(FIRMWARE_ORDER)]  # M1..M4
    assert np.abs(got[:, 0] - firmware).max() < 2e-4
    assert np.array_equal(got[:, 1], got[:, 0])  # held until the pilot's next step
    assert len(firmware) >= 10 and 0.05 < firmware.mean() < 1.0  # a flight, not a degenerate one


@pytest.mark.skipif(shutil.which("arm-none-eabi-gcc") is None,
                    reason="no arm-none-eabi-gcc (apt-get install gcc-arm-none-eabi) to build for the Crazyflie's STM32F405")  # fmt: skip
def test_controller_builds_for_the_crazyflies_cortex_m4(exported):
    folder, source, _, _ = exported
    subprocess.run(["arm-none-eabi-gcc", "-std=c99", "-O2", "-Wall", "-Werror", "-mcpu=cortex-m4", "-mthumb",
                    "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16", "-I", str(STUB), "-c", str(source), "-o",
                    str(folder / "controller.o")], check=True)  # fmt: skip
    assert (folder / "controller.o").stat().st_size > 1000


def test_export_crazyflie_refuses_what_it_cannot_fly(tmp_path):
    proc = run_cli("export", "--pilot", "flip", "--format", "crazyflie", "--out", str(tmp_path / "flip.c"))
    assert proc.returncode != 0 and "exports hover pilots" in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    proc = run_cli("export", "--pilot", "hover", "--format", "crazyflie", "--out", str(tmp_path / "hover.c"))
    assert proc.returncode != 0 and "vehicle: crazyflie" in proc.stderr


def test_export_crazyflie_refuses_moving_averages():
    from types import SimpleNamespace

    from agilequad.errors import UserError
    from agilequad.export.crazyflie import _layout

    kw = {"vehicle": "any", "action_mode": "command", "observation_filters": [0.1]}
    with pytest.raises(UserError, match="without observation_filters"):
        _layout(SimpleNamespace(env_kwargs=kw, task="hover", action_mode="command", obs_dim=0))
