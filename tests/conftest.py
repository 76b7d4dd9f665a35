import numpy as np
import pytest

import agilequad  # noqa: F401  (registers the envs)
from agilequad.tasks import TASKS, env_id  # noqa: E402

TASK_NAMES = list(TASKS)
ENV_IDS = [env_id(t) for t in TASK_NAMES]


@pytest.fixture
def rng():
    return np.random.default_rng(1234)
