"""The RAPTOR foundation policy flown in our simulator: the observation and rotor-order mapping
(agilequad/evaluation/raptor.py, docs/vehicles.md) is right when it hovers our Crazyflie."""

import numpy as np
import pytest

from agilequad.evaluation.raptor import FROM_RAPTOR, TO_RAPTOR, raptor_observation

pytest.importorskip("foundation_policy", reason="the RAPTOR policy needs foundation-policy (pip install '.[raptor]')")


def test_rotor_orders_are_inverse_and_by_position():
    from agilequad.dynamics.vehicles import airframe

    # RAPTOR's rotors: front-right, rear-right, rear-left, front-left (x forward, y left).
    signs = np.array([[1, -1], [-1, -1], [-1, 1], [1, 1]])
    ours = airframe("crazyflie").params().rotor_positions_m[TO_RAPTOR, :2]
    assert (np.sign(ours) == signs).all()
    assert (TO_RAPTOR[FROM_RAPTOR] == np.arange(4)).all()


def test_observation_in_the_target_heading_frame():
    """At heading ψ, a drone displaced along its own body x sees itself ahead of the target along
    RAPTOR's x, with an identity attitude."""
    psi = 1.1
    obs = np.zeros((1, 16))
    obs[0, 6:10] = [np.cos(psi / 2), 0, 0, np.sin(psi / 2)]
    obs[0, 13:16] = -0.5 * np.array([np.cos(psi), np.sin(psi), 0.0])  # setpoint - position
    out = raptor_observation(obs, np.zeros((1, 4)), np.array([psi]))
    assert out[0, :3] == pytest.approx([0.5, 0.0, 0.0], abs=1e-12)
    assert out[0, 3:12] == pytest.approx(np.eye(3).ravel(), abs=1e-12)


def test_raptor_hovers_our_crazyflie():
    from agilequad.evaluation.evaluate import evaluate
    from agilequad.evaluation.raptor import RaptorPilot

    pilot = RaptorPilot()
    result = evaluate("hover", pilot, 20, env_kwargs={**pilot.env_kwargs, "vehicle": "crazyflie"})
    assert result.success_rate == 1.0
    assert result.metrics["distance_m"] < 0.05
