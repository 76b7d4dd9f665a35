import datetime
import random

import numpy as np
import pytest

import agilequad  # noqa: F401  (registers the envs)
from agilequad.tasks import TASKS, env_id  # noqa: E402

TASK_NAMES = list(TASKS)
ENV_IDS = [env_id(t) for t in TASK_NAMES]


def pytest_addoption(parser):
    parser.addoption(
        "--fast-tier",
        action="store_true",
        help="the fast tier (what `make test` and CI run): every test not marked slow, plus --slow-sample of the slow ones",
    )
    parser.addoption("--slow-sample", type=int, default=2, help="slow tests the fast tier also runs (default 2)")
    parser.addoption(
        "--slow-seed",
        default=None,
        help="which slow tests the sample takes (default: today's date, so the sample turns over day by day)",
    )


def pytest_collection_modifyitems(config, items):
    """With --fast-tier, leave out the slow tests but a sample of them, named in the report header."""
    if not config.getoption("--fast-tier"):
        return
    slow = [item for item in items if item.get_closest_marker("slow")]
    # Tests of several minutes (marked slow(sampled=False)) are left to `make test-all`.
    candidates = [item for item in slow if item.get_closest_marker("slow").kwargs.get("sampled", True)]
    seed = config.getoption("--slow-seed") or datetime.date.today().isoformat()
    sample = set(random.Random(seed).sample(candidates, min(config.getoption("--slow-sample"), len(candidates))))
    config._slow_sample = (seed, sorted(item.nodeid for item in sample))
    if hasattr(config, "workeroutput"):  # a pytest-xdist worker: its controller prints the summary
        config.workeroutput["slow_sample"] = config._slow_sample
    left_out = [item for item in slow if item not in sample]
    items[:] = [item for item in items if item not in left_out]
    config.hook.pytest_deselected(items=left_out)


def pytest_report_header(config):
    if config.getoption("--fast-tier"):
        return f"fast tier: slow tests left out but a sample of {config.getoption('--slow-sample')} (seed: --slow-seed or today)"


@pytest.hookimpl(optionalhook=True)
def pytest_testnodedown(node, error):
    """Under pytest-xdist (`make test` runs a worker per core) the workers collect: take the sample they drew."""
    if "slow_sample" in getattr(node, "workeroutput", {}):
        node.config._slow_sample = tuple(node.workeroutput["slow_sample"])


def pytest_terminal_summary(terminalreporter, config):
    seed, sample = getattr(config, "_slow_sample", (None, []))
    if sample:
        terminalreporter.write_line(f"slow tests sampled (seed {seed}): {', '.join(sample)}")


@pytest.fixture
def rng():
    return np.random.default_rng(1234)
