"""The one mapping from a policy's normalised actions to motor thrusts in newtons.

Policies (SB3's, exported ones) act in the box [-1, 1]^4; the simulator takes newtons in
[0, max_thrust_n]. Training, evaluation and the bundled pilots all go through these two functions,
and a model file records the ``max_thrust_n`` it was trained with.
"""

from __future__ import annotations

import numpy as np

ACTION_MAPPING = "normalised"
"""Name recorded in model files for this mapping: a = -1 is 0 N, a = +1 is ``max_thrust_n``."""


def normalised_to_newtons(actions, max_thrust_n) -> np.ndarray:
    """Thrusts (N, 4) in newtons from normalised actions (N, 4) in [-1, 1] (clipped first)."""
    a = np.clip(np.asarray(actions, dtype=np.float64), -1.0, 1.0)
    return (a + 1.0) * (0.5 * np.asarray(max_thrust_n, dtype=np.float64))


def newtons_to_normalised(thrusts, max_thrust_n) -> np.ndarray:
    """The inverse: normalised actions from thrusts in newtons."""
    return np.asarray(thrusts, dtype=np.float64) / (0.5 * np.asarray(max_thrust_n, dtype=np.float64)) - 1.0
