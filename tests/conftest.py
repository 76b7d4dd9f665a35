import numpy as np
import pytest

import agilequad  # noqa: F401  (registers the envs)

ENV_IDS = ["agilequad/Flip-v0", "agilequad/Dive-v0", "agilequad/Slalom-v0"]
TASK_NAMES = ["flip", "dive", "slalom"]


@pytest.fixture
def rng():
    return np.random.default_rng(1234)
