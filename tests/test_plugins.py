"""Tasks from other packages: a "climb" task in its own package (tests/data/climb_plugin), installed
with pip, is found through the ``agilequad.tasks`` entry points and trained, evaluated, plotted and
replayed by agilequad's own CLI, without a line of agilequad changed.

The package is installed into a folder of its own, which only this test's processes see (on
their PYTHONPATH): installed into the shared environment, it would show up in the other tests'
task lists while they run beside this one (`make test` runs a worker per core)."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from agilequad.tasks import TASKS, own_task
from tests.helpers import TINY, run_cli

PLUGIN = Path(__file__).parent / "data" / "climb_plugin"


def _pip(*args) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "pip", "--disable-pip-version-check", *args],
                          capture_output=True, text=True, timeout=300)  # fmt: skip


@pytest.fixture(scope="module")
def climb_site(tmp_path_factory):
    """A folder holding the installed climb package and its entry points."""
    pytest.importorskip("setuptools", reason="pip builds the plugin with setuptools from the environment")
    root = tmp_path_factory.mktemp("plugin")
    package, site = root / "climb", root / "site"
    shutil.copytree(PLUGIN, package)
    installed = _pip("install", "--no-deps", "--no-build-isolation", "--target", str(site), str(package))
    assert installed.returncode == 0, installed.stderr
    return site


@pytest.fixture
def climb_installed(climb_site, monkeypatch):
    monkeypatch.setenv("PYTHONPATH", str(climb_site))  # the subprocesses see it; this process does not
    return climb_site


def test_the_package_registers_its_own_tasks_through_the_entry_points():
    from importlib.metadata import entry_points

    found = {ep.name: ep.value for ep in entry_points(group="agilequad.tasks")}
    for name, cls in TASKS.items():
        if own_task(name):
            assert found[name] == f"{cls.__module__}:{cls.__name__}"


def test_a_task_from_another_package_trains_evaluates_plots_and_replays(climb_installed, tmp_path):
    listed = subprocess.run([sys.executable, "-c", "import agilequad, gymnasium as gym; print(list(agilequad.TASKS));"
                             "gym.make('agilequad/Climb-v0').reset(seed=0)"], capture_output=True, text=True)  # fmt: skip
    assert listed.returncode == 0 and "'climb'" in listed.stdout, listed.stderr
    listed = run_cli("tasks", check=True)
    assert "climb" in listed.stdout and "agilequad_climb.climb" in listed.stdout
    section = run_cli("tasks", "--markdown", "climb", check=True).stdout
    assert (
        "| `at_target` | 1 while within `tolerance_m` of the target |" in section and "`target_altitude_m`" in section
    )
    run = tmp_path / "run"
    trained = run_cli("train", "climb", "--timesteps", 1024, "--out", run, *TINY, check=True)
    assert "final evaluation" in trained.stdout
    config = (run / "config.yaml").read_text()
    assert "n_envs: 8" in config and "net_arch:\n    - 64" in config  # its own profile, from its package
    evaluated = run_cli("eval", "climb", "--model", run / "model.zip", "--episodes", 3, check=True)
    assert "final distance to the target [m]" in evaluated.stdout  # the task's own summary metric
    run_cli("plot", "climb", "--model", run / "model.zip", "--out", tmp_path / "plots", check=True)
    assert (tmp_path / "plots" / "climb_altitude.png").stat().st_size > 0
    run_cli("replay", "climb", "--model", run / "model.zip", "--out", tmp_path / "climb.html", check=True)
    assert "climb" in (tmp_path / "climb.html").read_text()


def test_a_broken_plugin_is_skipped_with_a_warning(monkeypatch):
    from importlib import metadata

    from agilequad.tasks import registry

    class Broken:
        name, value = "broken", "no_such_module_anywhere:Task"

    monkeypatch.setattr(metadata, "entry_points", lambda group: [Broken()])
    with pytest.warns(UserWarning, match="task plugin 'broken'.*not loaded"):
        registry.load_tasks()
    assert "broken" not in TASKS
