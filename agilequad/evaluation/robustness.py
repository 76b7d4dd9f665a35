"""Success under a perturbed vehicle: each perturbation alone at a stated magnitude, the milder
levels all at once, and the randomisation presets.

``robustness(task, pilot)`` flies the same episodes (seeds ``seed + i``) once per condition;
each condition is a :class:`~agilequad.envs.realism.Realism` with fixed values.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from agilequad.envs.realism import PRESETS, Realism, fixed
from agilequad.evaluation.evaluate import EvalResult, evaluate

ROBUSTNESS_SEED = 3_000_000
"""First episode seed of robustness runs: apart from training, in-training and final evaluations."""

NOISE = {"noise_position_m": 0.02, "noise_velocity_mps": 0.05, "noise_attitude_deg": 1.0, "noise_rate_radps": 0.05}


@dataclass(frozen=True)
class Condition:
    name: str
    label: str
    realism: Realism
    short: str = ""
    """A few words for a table's cell (the label if empty)."""


CONDITIONS: tuple[Condition, ...] = (
    Condition("nominal", "nominal", Realism()),
    Condition("mass_plus_15", "mass +15 %", fixed(mass_scale=1.15)),
    Condition("mass_minus_15", "mass −15 %", fixed(mass_scale=0.85)),
    Condition("motors_90", "all motors give 90 % of the commanded thrust", fixed(motor_gain=0.9), "motors at 90 %"),
    Condition("inertia_plus_30", "inertia +30 %", fixed(inertia_scale=1.3)),
    Condition(
        "lag_30ms", "first-order motor lag, 30 ms", fixed(motor_tau_up_s=0.03, motor_tau_down_s=0.03), "motor lag 30 ms"
    ),
    Condition("latency_20ms", "latency 20 ms", fixed(latency_s=0.02)),
    Condition("noise", "sensor noise 2 cm, 5 cm/s, 1°, 0.05 rad/s", fixed(**NOISE), "sensor noise"),
    Condition(
        "wind_1", "constant wind 1 m/s² × mass, random horizontal direction", fixed(wind_mps2=1.0), "wind 1 m/s²"
    ),
    Condition(
        "combined",
        "together: mass +10 %, lag 20 ms, latency 10 ms, sensor noise, wind 0.5 m/s²",
        fixed(mass_scale=1.1, motor_tau_up_s=0.02, motor_tau_down_s=0.02, latency_s=0.01, wind_mps2=0.5, **NOISE),
        "all together",
    ),
    Condition(
        "realistic", "preset 'realistic' (randomised, docs/robustness.md)", PRESETS["realistic"], "preset `realistic`"
    ),
    Condition("hard", "preset 'hard' (randomised)", PRESETS["hard"], "preset `hard`"),
)
BAR = {c.name for c in CONDITIONS if c.name not in ("realistic", "hard")}
SHORT = {c.name: c.short or c.label for c in CONDITIONS}
"""The conditions a bundled pilot must pass: >= 95 % nominal, >= 90 % under each of the others."""


@dataclass
class RobustnessRow:
    condition: str
    label: str
    result: EvalResult

    def to_dict(self) -> dict[str, Any]:
        return {"condition": self.condition, "label": self.label, **self.result.to_dict()}


def robustness(
    task: str,
    pilot: Callable[[np.ndarray], np.ndarray],
    env_kwargs: dict[str, Any] | None = None,
    episodes: int = 200,
    seed: int = ROBUSTNESS_SEED,
    conditions: tuple[Condition, ...] = CONDITIONS,
    progress: Callable[[RobustnessRow], None] | None = None,
) -> list[RobustnessRow]:
    """One evaluation of ``pilot`` per condition, on the same ``episodes`` seeds."""
    rows = []
    for c in conditions:
        result = evaluate(task, pilot, episodes, seed, {**(env_kwargs or {}), "realism": c.realism})
        rows.append(RobustnessRow(c.name, c.label, result))
        if progress is not None:
            progress(rows[-1])
    return rows


def table(rows: list[RobustnessRow]) -> str:
    """Markdown table: condition, success with its 95 % interval, crash rate."""
    out = ["| condition | success | 95 % CI | crashes |", "| --- | --- | --- | --- |"]
    for r in rows:
        lo, hi = r.result.success_ci95
        crashed = r.result.metrics.get("crashed", float("nan"))
        out.append(f"| {r.label} | {100 * r.result.success_rate:.1f} % | {100 * lo:.1f}–{100 * hi:.1f} % | "
                   f"{100 * crashed:.1f} % |")  # fmt: skip
    return "\n".join(out)


def meets_bar(rows: list[RobustnessRow]) -> bool:
    by_name = {r.condition: r.result.success_rate for r in rows}
    return by_name.get("nominal", 0.0) >= 0.95 and all(by_name.get(n, 0.0) >= 0.90 for n in BAR - {"nominal"})
