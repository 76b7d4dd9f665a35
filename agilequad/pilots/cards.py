"""A bundled pilot's model card, read: what `agilequad pilots` lists and the docs' generated
figures quote (scripts/doc_figures.py). The card itself is the JSON beside the zip."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Any

from agilequad.pilots import bundled_names, card_path

# The robustness presets that are reported beside the bar but are not part of it.
PRESETS = ("realistic", "hard")


@dataclass(frozen=True)
class Card:
    name: str
    data: dict[str, Any]

    @classmethod
    def load(cls, name: str) -> Card:
        return cls(name, json.loads(card_path(name).read_text()))

    @property
    def task(self) -> str:
        return self.data["task"]

    @property
    def evaluation(self) -> dict[str, Any]:
        return self.data["evaluation"]

    @property
    def robustness(self) -> dict[str, float]:
        """Success rate per robustness condition (empty for a pilot never judged)."""
        return {r["condition"]: r["success_rate"] for r in self.data.get("robustness", {}).get("rows", [])}

    @property
    def robustness_rows(self) -> list[dict[str, Any]]:
        return self.data.get("robustness", {}).get("rows", [])

    @property
    def meets_bar(self) -> bool | None:
        return self.data.get("robustness", {}).get("meets_bar")

    def worst_perturbed(self) -> tuple[str, float]:
        """The bar's hardest condition (a single perturbation or all together, by name) and its
        success rate."""
        rows = [r for r in self.robustness_rows if r["condition"] not in ("nominal", *PRESETS)]
        if not rows:
            return "-", math.nan
        worst = min(rows, key=lambda r: r["success_rate"])
        return worst["condition"], worst["success_rate"]

    @property
    def own_env_steps(self) -> int:
        """Env-steps of this card's own run: PPO's, and the teacher's and DAgger's where the card
        counts them apart (``pretrain_env_steps``)."""
        return self.data["env_steps"] + self.data.get("pretrain_env_steps", 0)

    @property
    def training_cost(self) -> tuple[int, float]:
        """Env-steps and wall-clock seconds of the whole training: this card's run plus, for a
        fine-tuned pilot, the runs of the pilot it started from (``init_from.before``)."""
        before = (self.data.get("init_from") or {}).get("before", {})
        return (self.own_env_steps + before.get("env_steps", 0),
                round(self.data["wall_clock_seconds"] + before.get("wall_clock_seconds", 0.0), 1))  # fmt: skip

    def condition(self, name: str) -> float:
        return self.robustness.get(name, math.nan)

    @property
    def options(self) -> dict[str, Any]:
        return {k: v for k, v in self.data["env_kwargs"].items() if k != "reward_variant"}

    @property
    def has_dial(self) -> bool:
        return "pareto" in self.data

    def dial_row(self, aggressiveness: float, condition: str = "nominal") -> dict[str, Any] | None:
        """The card's Pareto row at a dial setting (None for a pilot without the dial)."""
        for row in self.data.get("pareto", {}).get("rows", []):
            if row["aggressiveness"] == aggressiveness and row["condition"] == condition:
                return row
        return None


def cards() -> list[Card]:
    """Every bundled pilot's card, by name."""
    return [Card.load(name) for name in bundled_names()]
