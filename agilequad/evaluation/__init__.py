"""Evaluation: batched episodes with independent seeds, success rates with Wilson intervals."""

from agilequad.evaluation.evaluate import EVAL_SEED, EvalResult, evaluate, evaluate_single
from agilequad.evaluation.pilot import Pilot, load_pilot
from agilequad.evaluation.stats import wilson_interval

__all__ = ["EVAL_SEED", "EvalResult", "Pilot", "load_pilot", "evaluate", "evaluate_single", "wilson_interval"]
