"""The RAPTOR foundation policy (Eschmann et al. 2025; PyPI ``foundation-policy``) as a pilot of
our hover task, with its observation and action conventions mapped exactly (docs/vehicles.md).

RAPTOR reads, at 100 Hz, 22 numbers: its position relative to the target (3, world frame, z up),
its orientation as the body-to-world rotation matrix flattened row by row (9), its linear
velocity (3, world) and body rates (3, body frame, x forward, y left, z up) and its previous
action (4). It writes four motor commands in [-1, 1], in its rotor order front-right,
rear-right, rear-left, front-left, which the airframe's firmware turns into rotor speeds:
u = (a + 1) / 2 of the full range, thrust T(u) by the airframe's thrust curve (our action mode
``command``, which applies each drone's curve). Our frames are its
frames; only the rotor order and the command's scale differ. Our hover task's observation holds
the state and setpoint - position, so the pilot needs nothing but the observation.
"""

from __future__ import annotations

import numpy as np

from agilequad.errors import UserError

RAPTOR_HZ = 100.0
"""RAPTOR's control rate; it fails at our default 20 Hz."""
TO_RAPTOR = np.array([0, 3, 1, 2])
"""Our motor order (FR, RL, FL, RR) -> RAPTOR's (FR, RR, RL, FL): RAPTOR's rotor k is ours TO_RAPTOR[k]."""
FROM_RAPTOR = np.argsort(TO_RAPTOR)
"""RAPTOR's outputs in our order: ours j is RAPTOR's FROM_RAPTOR[j]."""


def load_policy():
    """RAPTOR's network (the ``foundation-policy`` package), or a one-line error without it."""
    try:
        from foundation_policy import QuadrotorPolicy
    except ImportError:
        raise UserError(
            "the RAPTOR policy needs the foundation-policy package: pip install 'agilequad[raptor]'"
        ) from None
    return QuadrotorPolicy()


def policy_version() -> str:
    from importlib.metadata import version

    return f"foundation-policy {version('foundation-policy')}"


def raptor_observation(obs: np.ndarray, previous: np.ndarray, heading: np.ndarray | None = None) -> np.ndarray:
    """RAPTOR's input (N, 22) from our hover observations (N, 16+) and its previous actions (N, 4).

    RAPTOR holds its target's heading, yaw 0 of its world frame. ``heading`` (N,) rad is the yaw
    to hold in ours: RAPTOR's world frame is ours turned by it about z (positions, velocities and
    the attitude are expressed in it; body rates are body-frame in both)."""
    from agilequad.control.base import rotations

    obs = np.asarray(obs, dtype=np.float64)
    n = obs.shape[0]
    position = -obs[:, 13:16]  # the hover's [13:16] is setpoint - position
    R = rotations(obs[:, 6:10])  # body to world
    velocity = obs[:, 3:6]
    if heading is not None:
        c, s = np.cos(heading), np.sin(heading)
        zero, one = np.zeros(n), np.ones(n)
        to_target = np.stack(
            [np.stack([c, s, zero], -1), np.stack([-s, c, zero], -1), np.stack([zero, zero, one], -1)], -2
        )
        position = np.einsum("nij,nj->ni", to_target, position)
        velocity = np.einsum("nij,nj->ni", to_target, velocity)
        R = to_target @ R
    return np.concatenate([position, R.reshape(n, 9), velocity, obs[:, 10:13], previous], axis=1)


class RaptorFlier:
    """RAPTOR flying one batch (its recurrent state and previous actions are per drone)."""

    def __init__(self, sim, policy) -> None:
        if sim.task.name != "hover":
            raise UserError(f"RAPTOR flies the hover task (position hold), not {sim.task.name}")
        if abs(sim.dt * RAPTOR_HZ - 1.0) > 1e-9:
            raise UserError(f"RAPTOR runs at {RAPTOR_HZ:g} Hz; fly it with control_rate_hz={RAPTOR_HZ:g}")
        if not sim.commanded:
            raise UserError("RAPTOR sends motor commands: fly it with action_mode='command'")
        from agilequad.control.base import heading, rotations

        self.policy = policy
        self.policy.reset()
        self.previous = np.zeros((sim.n, 4))
        self.heading = heading(
            rotations(sim.obs[:, 6:10])
        )  # the start's heading is the target's, as for our controllers

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        action = np.clip(self.policy.evaluate_step(raptor_observation(obs, self.previous, self.heading)), -1.0, 1.0)
        self.previous = action
        return 0.5 * (action[:, FROM_RAPTOR] + 1.0)  # motor commands: each drone's thrust curve makes them thrust


class RaptorPilot:
    """RAPTOR where the evaluation takes a pilot: ``evaluate("hover", RaptorPilot(), env_kwargs=
    {**RaptorPilot.env_kwargs, "vehicle": "crazyflie"})``."""

    name = "raptor"
    dial = False
    clips = False
    action_mode = "command"
    env_kwargs = {"control_rate_hz": RAPTOR_HZ, "action_mode": "command"}

    def __init__(self) -> None:
        self._policy = load_policy()

    def bind(self, sim) -> RaptorFlier:
        return RaptorFlier(sim, self._policy)
