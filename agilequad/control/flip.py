"""The rate-mode flip sequence every controller flies the flip with: climb, spin, level out.

Lupashin et al. (ICRA 2010) split a multi-flip into phases: accelerate upward, spin at the
highest rate with little collective, then recover. This is that sequence for our tasks, as the
ctbr teacher of agilequad.training.teachers flies it:

1. **Climb** level at ``climb_g`` x weight until the drone rises at ``climb_mps``.
2. **Spin** at the full rate setpoint about the flip axis, in the flip's direction, with a
   collective of (``spin_g`` + k ``pump_g`` max(0, cos angle)) x weight: thrust while the thrust
   axis points up, little while it points down (over a turn max(0, cos) cos averages 1/4, so
   ``pump_g`` 4 holds the weight). k = clip(1 + ``spin_kz`` (z_target - z) - ``spin_kv`` v_z, 0, 2)
   is the spin's altitude feedback.
3. **Recover** ``lead_rad`` before the goal: the controller's own attitude and position loops.

Observation entries used (docs/conventions.md, the flip): z [2], v_z [5], the three angles
[6:9] and φ_cum [16].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

# climb_mps, lead_rad, pump_g, spin_kz, spin_kv by number of turns: two turns need more height,
# more thrust while upright and the spin's altitude feedback.
PER_TURNS = {1: (1.0, 1.0, 1.0, 0.0, 0.0), 2: (1.25, 1.6, 4.0, 1.0, 0.5)}


@dataclass
class FlipPhases:
    climbing: np.ndarray  # (N,) bool
    spinning: np.ndarray  # (N,) bool
    spin_collective: np.ndarray  # (N,) N, the spin's collective (meaningful where spinning)


class FlipSequence:
    """The phases of the flip for a batch's task options and nominal vehicle."""

    def __init__(self, sim, climb_mps=None, lead_rad=None, pump_g=None, climb_g=2.8, spin_g=0.3, spin_kz=None,
                 spin_kv=None) -> None:  # fmt: skip
        opts = sim.task.options
        given = (climb_mps, lead_rad, pump_g, spin_kz, spin_kv)
        climb_mps, lead_rad, pump_g, spin_kz, spin_kv = (
            default if value is None else value for value, default in zip(given, PER_TURNS[opts.turns])
        )
        self.axis = 0 if opts.axis == "roll" else 1  # which observed angle (and body rate) turns
        self.sign = float(opts.direction)
        self.goal = 2.0 * math.pi * opts.turns
        self.target_z = opts.target_altitude_m
        self.mass, self.g = sim.params.mass_kg, sim.params.gravity_mps2
        self.climb_mps, self.lead, self.pump = climb_mps, lead_rad, pump_g
        self.climb_g, self.spin_g = climb_g, spin_g
        self.spin_kz, self.spin_kv = spin_kz, spin_kv

    def phases(self, obs: np.ndarray) -> FlipPhases:
        z, vz = obs[:, 2], obs[:, 5]
        turned = self.sign * obs[:, 16]
        climbing = (turned < 0.3) & (vz < self.climb_mps)
        spinning = ~climbing & (turned < self.goal - self.lead)
        pump = self.pump * np.clip(1.0 + self.spin_kz * (self.target_z - z) - self.spin_kv * vz, 0.0, 2.0)
        weight = self.mass * self.g
        spin_collective = weight * (self.spin_g + pump * np.maximum(np.cos(obs[:, 6 + self.axis]), 0.0))
        return FlipPhases(climbing, spinning, spin_collective)
