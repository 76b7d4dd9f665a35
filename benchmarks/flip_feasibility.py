"""Is the recovering flip (recover=True) physically possible for this vehicle?

    python benchmarks/flip_feasibility.py

Flies a grid of scripted manoeuvres, all at once in one batch: optional climb at full thrust,
roll acceleration (left motors at full thrust), roll braking (right motors at full thrust), then
a PD attitude and altitude controller. Counts those that pass the conventions' success test for the recovering
flip: 360° of roll, 1 m <= z <= 3 m throughout, then level (tilt < 10°, |w| < 1 rad/s) for 1 s
within 0.5 m of 2 m. Any success shows the target is reachable, so a pilot that fails it is a
learning problem, not physics.
"""

from __future__ import annotations

import itertools

import numpy as np

from agilequad.dynamics import VehicleParams, quaternion_to_euler
from agilequad.dynamics.params import FL, FR, RL, RR
from agilequad.envs import make_batch

P = VehicleParams()
MAX = P.max_thrust_n


def allocation_matrix() -> np.ndarray:
    """Rows: total thrust, tau_x, tau_y, tau_z as linear maps of the four thrusts."""
    h, k = P.rotor_spacing_m / 2, P.torque_ratio_m
    a = np.zeros((4, 4))
    a[0] = 1.0
    a[1, [RL, FL]], a[1, [FR, RR]] = h, -h
    a[2, [RL, RR]], a[2, [FR, FL]] = h, -h
    a[3, [FL, RR]], a[3, [FR, RL]] = k, -k
    return a


def pd_thrusts(states: np.ndarray, inverse: np.ndarray) -> np.ndarray:
    euler = quaternion_to_euler(states[:, 6:10])
    rates = states[:, 10:13]
    tau = np.column_stack(
        [
            P.ixx * (-60 * euler[:, 0] - 14 * rates[:, 0]),
            P.iyy * (-60 * euler[:, 1] - 14 * rates[:, 1]),
            P.izz * (-10 * euler[:, 2] - 5 * rates[:, 2]),
        ]
    )
    cos_tilt = np.maximum(0.3, 1 - 2 * (states[:, 7] ** 2 + states[:, 8] ** 2))
    total = P.mass_kg * (P.gravity_mps2 + 6 * (2 - states[:, 2]) - 4 * states[:, 5]) / cos_tilt
    return np.clip(np.column_stack([total, tau]) @ inverse.T, 0, MAX)


def main() -> None:
    levels = (0.0, 0.3, 0.6, 1.0)
    grid = list(itertools.product(range(0, 7), range(2, 9), range(2, 9), levels, levels))
    n = len(grid)
    c, a, d, ub, ud = (np.array(v) for v in zip(*grid, strict=True))
    sim = make_batch("flip", n, recover=True)
    sim.seed(range(n))
    sim.reset()
    sim.states[:] = 0.0  # exact hover at (0, 0, 2): the scripted part is open loop
    sim.states[:, 2], sim.states[:, 6] = 2.0, 1.0
    sim.task_state[:, 0:2] = 0.0
    inverse = np.linalg.inv(allocation_matrix())
    active, success = np.ones(n, bool), np.zeros(n, bool)
    for t in range(sim.max_episode_steps):
        f = pd_thrusts(sim.states, inverse)
        climb, accel, brake = t < c, (t >= c) & (t < c + a), (t >= c + a) & (t < c + a + d)
        f[climb] = MAX
        f[np.ix_(accel, [RL, FL])] = MAX
        f[np.ix_(accel, [FR, RR])] = (ub[accel] * MAX)[:, None]
        f[np.ix_(brake, [FR, RR])] = MAX
        f[np.ix_(brake, [RL, FL])] = (ud[brake] * MAX)[:, None]
        sim.step(f)
        done = (sim.terminated | sim.truncated) & active
        success |= done & sim.success
        active &= ~done
        if not active.any():
            break
    print(f"{success.sum()} of {n} scripted manoeuvres pass the recovering-flip test")
    for i in np.flatnonzero(success)[:5]:
        print(f"  climb {c[i]} steps, roll {a[i]} steps (right motors {ub[i]:.1f} max), brake {d[i]} steps "
              f"(left motors {ud[i]:.1f} max), then PD")  # fmt: skip


if __name__ == "__main__":
    main()
