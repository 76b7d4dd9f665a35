"""Training configuration: profiles from the per-algorithm YAML file, plus overrides."""

from __future__ import annotations

import copy
import inspect
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

from agilequad.envs.realism import Realism
from agilequad.errors import ConfigError, OptionError
from agilequad.models.algorithms import algorithm
from agilequad.tasks.registry import env_id, task_class

PROFILES = ("default", "report", "ctbr", "racer", "generalist", "generalist-student", "generalist-realistic")
"""``ctbr``: collective thrust and body rates at 50 Hz, for a flight controller's rate loop;
``racer``: the slalom on any course; ``generalist``: the hover on any airframe by PPO,
``generalist-student``: the same policy cloned from a privileged teacher (docs/vehicles.md);
``generalist-realistic``: cloned under ``realistic`` from that teacher with its disturbance observer."""

# Our own keys; everything else must be an argument of the algorithm's constructor.
RUN_KEYS = {
    "n_timesteps": "total env-steps to train",
    "n_envs": "number of batched drones",
    "normalize": "normalise observations and rewards (VecNormalize)",
    "reward_variant": "reward table: 'default', 'report' (or a task's own, e.g. the flip's 'roll')",
    "env_kwargs": "task options, e.g. {recover: true}",
    "realism": "randomisation trained under (preset 'none', 'realistic', 'hard' or a dict); evaluations stay nominal",
    "curriculum": "stages trained before the task itself: [{until: STEPS, reward_variant: ..., env_kwargs: {...}}]",
    "eval_freq": "env-steps between evaluations during training",
    "eval_episodes": "episodes per evaluation",
    "checkpoint_freq": "env-steps between checkpoints",
    "pretrain": "behaviour cloning from a teacher before PPO: {teacher: NAME, steps: N, ...}, or a list of such stages",
    "normalize_reward": "with normalize: normalise rewards too (default true; SAC's and TD3's profiles: false)",
    "initial_action": "'hover': a new run's policy starts with its mean action at the nominal vehicle's hover (PPO)",
    "anchor": "PPO's loss plus weight x the squared distance of the policy's mean to a teacher's actions on the "
    "rollouts' states: {teacher: NAME, weight: W, teacher_kwargs: {...}}",
}
PRETRAIN_KEYS = {
    "teacher": "name of a teacher (agilequad.training.teachers.TEACHERS): ctbr-flip, airframe-hover or pilot",
    "teacher_kwargs": "its settings, e.g. {pump_g: 3.0}",
    "steps": "env-steps of demonstrations",
    "action_noise": "std of the Gaussian noise on executed actions (normalised units); default: the policy's initial std",
    "epochs": "passes over the demonstrations",
    "batch_size": "samples per gradient step",
    "learning_rate": "Adam's step size for cloning",
    "dagger_rounds": "rounds of DAgger after the first fit: the policy flies, the teacher labels (0: none)",
    "dagger_epochs": "passes over all samples after each DAgger round",
    "dagger_beta": "DAgger's beta: in round k each drone's step is the teacher's with probability beta**k (default 0)",
    "failure_weight": "weight in the action loss of the samples of episodes that failed (default 1: all alike)",
    "smoothness": "weight of the squared change of the policy's mean when the normalised observation moves by "
    "Gaussian noise of std smoothness_noise (CAPS's spatial term; default 0: off)",
    "smoothness_noise": "that noise's std, in normalised observation units (default 0.05)",
    "teacher_flies_first": "true (default): the first round is the teacher's flights; false: the policy flies it too, "
    "so a stage from a trained policy starts from its own states",
}
PRETRAIN_DEFAULTS = {"teacher_kwargs": {}, "epochs": 20, "batch_size": 4096, "learning_rate": 1e-3,
                     "dagger_rounds": 0, "dagger_epochs": 5, "dagger_beta": 0.0, "failure_weight": 1.0,
                     "smoothness": 0.0, "smoothness_noise": 0.05,
                     "teacher_flies_first": True}  # fmt: skip

__all__ = [
    "PRETRAIN_KEYS",
    "PROFILES",
    "RUN_KEYS",
    "check_anchor",
    "check_pretrain",
    "pretrain_stages",
    "ConfigError",
    "apply_overrides",
    "load_profile",
    "algorithm_keys",
    "algorithm_kwargs",
    "stages",
]


def algorithm_keys(algo: str = "ppo") -> set[str]:
    """The constructor arguments of ``algo`` a profile may set (SB3 is imported here, not at module load)."""
    return algorithm(algo).keys()


def env_id_for(task: str) -> str:
    try:
        return env_id(task)
    except OptionError as exc:
        raise ConfigError(str(exc)) from None


def load_profile(task: str, profile: str = "default", algo: str = "ppo") -> dict[str, Any]:
    """The hyperparameters of ``task`` under ``profile``: from ``hyperparams/<algo>.yml`` for the
    package's tasks, or from the YAML file a task names in its ``profiles`` (beside its module, in
    its own package; the same format: profile name -> settings)."""
    if profile not in PROFILES:
        raise ConfigError(f"unknown profile {profile!r}; choose one of {', '.join(PROFILES)}")
    text = resources.files("agilequad.training").joinpath(f"hyperparams/{algo}.yml").read_text()
    profiles = yaml.safe_load(text)
    entry = profiles.get(env_id_for(task))
    where = f"hyperparams/{algo}.yml"
    if entry is None and algo != "ppo":
        have = ", ".join(name.split("/")[1].removesuffix("-v0").lower() for name in profiles)
        raise ConfigError(
            f"{task} has no {algo.upper()} profile; {algo.upper()} has profiles for {have} (PPO for every task)"
        )
    if entry is None:
        entry, where = _task_profiles(task)
    if profile not in entry:
        have = ", ".join(entry) or "none"
        raise ConfigError(f"{task} has no {profile!r} profile in {where} (it has: {have})")
    return copy.deepcopy(entry[profile])


def _task_profiles(task: str) -> tuple[dict[str, Any], str]:
    """The training profiles a task keeps beside its own module (``Task.profiles``), and where."""
    cls = task_class(task)
    if cls.profiles is None:
        return {}, f"hyperparams/ppo.yml or a `profiles` file of {cls.__qualname__}"
    path = Path(inspect.getfile(cls)).parent / cls.profiles
    try:
        entry = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise ConfigError(f"cannot read {task}'s training profiles {path}: {exc}") from None
    if not isinstance(entry, dict):
        raise ConfigError(f"{path} must map profile names to settings")
    return entry, str(path)


def parse_value(text: str) -> Any:
    """A command-line override value, read as YAML (numbers, booleans, lists, dicts)."""
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f"cannot read value {text!r}: {exc}") from None
    if isinstance(value, str):  # YAML 1.1 reads "1e-4" and "5e6" as strings
        for number in (int, float):
            try:
                value = number(value.replace("_", ""))
                break
            except ValueError:
                pass
    if isinstance(value, float) and value.is_integer() and "e" in text.lower() and "." not in text:
        value = int(value)  # "5e6" steps
    return value


def apply_overrides(config: dict[str, Any], overrides: dict[str, Any], algo: str = "ppo") -> dict[str, Any]:
    out = copy.deepcopy(config)
    own = algorithm_keys(algo)
    for key, value in overrides.items():
        if key not in own and key not in RUN_KEYS:
            raise ConfigError(
                f"unknown hyperparameter {key!r}; {algo.upper()} takes {', '.join(sorted(own))} and runs take "
                f"{', '.join(sorted(RUN_KEYS))}"
            )
        out[key] = value
    if "learning_rate" in overrides and "curriculum" not in overrides:
        # a learning rate asked for applies to every stage, not only to the last one
        out["curriculum"] = [{k: v for k, v in st.items() if k != "learning_rate"} for st in out.get("curriculum", [])]
        if not out["curriculum"]:
            out.pop("curriculum")
    validate(out, algo)
    return out


def validate(config: dict[str, Any], algo: str = "ppo") -> None:
    own = algorithm_keys(algo)
    for key in config:
        if key not in own and key not in RUN_KEYS:
            raise ConfigError(f"unknown hyperparameter {key!r} for {algo.upper()}")
    if algo != "ppo" and "pretrain" in config:
        raise ConfigError(
            f"pretrain (behaviour cloning into PPO's policy) is PPO's; {algo.upper()} starts from scratch"
        )
    if config.get("initial_action", "hover") != "hover":
        raise ConfigError(f"initial_action must be 'hover', got {config['initial_action']!r}")
    if algo != "ppo" and "initial_action" in config:
        raise ConfigError(f"initial_action sets PPO's policy mean; {algo.upper()} starts from scratch")
    for key in ("n_timesteps", "n_envs", "eval_freq", "eval_episodes", "checkpoint_freq", "n_steps", "batch_size"):
        if key in config:
            value = config[key]
            if key == "n_timesteps" and value == 0 and not isinstance(value, bool):
                if "pretrain" in config:
                    continue  # the cloned policy is the pilot: no PPO after the pretrain
                raise ConfigError("n_timesteps 0 (no PPO) needs a pretrain: with neither, nothing would be trained")
            if not isinstance(value, int) or isinstance(value, bool) or value <= 0:
                raise ConfigError(f"{key} must be a positive integer, got {value!r}")
    if not isinstance(config.get("reward_variant", "default"), str):
        raise ConfigError(
            f"reward_variant must be a name such as 'default' or 'report', got {config['reward_variant']!r}"
        )
    if not isinstance(config.get("env_kwargs", {}), dict):
        raise ConfigError(f"env_kwargs must be a mapping such as {{recover: true}}, got {config['env_kwargs']!r}")
    validate_curriculum(config.get("curriculum", []))
    if "pretrain" in config:
        pretrain_stages(config["pretrain"])
    if "anchor" in config:
        check_anchor(config["anchor"], algo)
    try:
        Realism.coerce(config.get("realism"))
    except OptionError as exc:
        raise ConfigError(str(exc)) from None
    if "learning_rate" in config and not (
        isinstance(config["learning_rate"], (int, float)) and config["learning_rate"] > 0
    ):
        raise ConfigError(f"learning_rate must be a positive number, got {config['learning_rate']!r}")


STAGE_KEYS = ("until", "reward_variant", "env_kwargs", "realism", "learning_rate")


def validate_curriculum(stages: Any) -> None:
    """A curriculum is a list of stages with strictly increasing ``until`` (env-steps)."""
    if not isinstance(stages, list):
        raise ConfigError(f"curriculum must be a list of stages, got {stages!r}")
    previous = 0
    for i, stage in enumerate(stages, 1):
        if not isinstance(stage, dict) or "until" not in stage or set(stage) - set(STAGE_KEYS):
            raise ConfigError(f"curriculum stage {i} must be a mapping with 'until' and optional "
                              f"'reward_variant', 'env_kwargs', 'realism', 'learning_rate'; got {stage!r}")  # fmt: skip
        until = stage["until"]
        if not isinstance(until, int) or isinstance(until, bool) or until <= previous:
            raise ConfigError(f"curriculum stage {i}: 'until' must be an integer above {previous}, got {until!r}")
        if not isinstance(stage.get("env_kwargs", {}), dict):
            raise ConfigError(f"curriculum stage {i}: env_kwargs must be a mapping, got {stage['env_kwargs']!r}")
        previous = until


def check_anchor(spec: Any, algo: str = "ppo") -> dict[str, Any]:
    """A profile's ``anchor`` with its defaults; a ConfigError naming the problem otherwise."""
    if algo != "ppo":
        raise ConfigError(f"anchor (a term of PPO's loss) is PPO's, not {algo.upper()}'s")
    if not isinstance(spec, dict) or set(spec) - {"teacher", "weight", "teacher_kwargs"} or "teacher" not in spec:
        raise ConfigError(
            f"anchor must be a mapping {{teacher: NAME, weight: W, teacher_kwargs: {{...}}}}, got {spec!r}"
        )
    weight = spec.get("weight", 1.0)
    if isinstance(weight, bool) or not isinstance(weight, (int, float)) or not weight > 0:
        raise ConfigError(f"anchor weight must be a positive number, got {weight!r}")
    if not isinstance(spec.get("teacher_kwargs", {}), dict):
        raise ConfigError(f"anchor teacher_kwargs must be a mapping, got {spec['teacher_kwargs']!r}")
    return {"weight": float(weight), "teacher_kwargs": {}, **spec}


def pretrain_stages(spec: Any) -> list[dict[str, Any]]:
    """A profile's ``pretrain`` as a list of checked stages: one mapping is one stage; a list is
    flown in order, each stage with its own demonstrations, from the policy the one before left."""
    if isinstance(spec, list):
        if not spec:
            raise ConfigError("pretrain must be a mapping or a non-empty list of mappings, got []")
        return [check_pretrain(stage) for stage in spec]
    return [check_pretrain(spec)]


def check_pretrain(spec: Any) -> dict[str, Any]:
    """A profile's ``pretrain`` mapping with defaults filled in; a ConfigError naming the problem otherwise."""
    if not isinstance(spec, dict) or "teacher" not in spec or "steps" not in spec:
        raise ConfigError(f"pretrain must be a mapping with 'teacher' and 'steps', got {spec!r}")
    unknown = set(spec) - set(PRETRAIN_KEYS)
    if unknown:
        raise ConfigError(f"unknown pretrain key(s) {', '.join(sorted(unknown))}; it takes {', '.join(PRETRAIN_KEYS)}")
    out = {**PRETRAIN_DEFAULTS, **spec}
    for key in ("steps", "epochs", "batch_size", "dagger_epochs"):
        if isinstance(out[key], bool) or not isinstance(out[key], int) or out[key] <= 0:
            raise ConfigError(f"pretrain {key} must be a positive integer, got {out[key]!r}")
    rounds = out["dagger_rounds"]
    if isinstance(rounds, bool) or not isinstance(rounds, int) or rounds < 0:
        raise ConfigError(f"pretrain dagger_rounds must be a whole number >= 0, got {rounds!r}")
    if (
        isinstance(out["learning_rate"], bool)
        or not isinstance(out["learning_rate"], (int, float))
        or out["learning_rate"] <= 0
    ):
        raise ConfigError(f"pretrain learning_rate must be a positive number, got {out['learning_rate']!r}")
    beta = out["dagger_beta"]
    if isinstance(beta, bool) or not isinstance(beta, (int, float)) or not 0.0 <= beta < 1.0:
        raise ConfigError(f"pretrain dagger_beta must be a number in [0, 1), got {beta!r}")
    weight = out["failure_weight"]
    if isinstance(weight, bool) or not isinstance(weight, (int, float)) or not weight >= 1.0:
        raise ConfigError(f"pretrain failure_weight must be a number >= 1, got {weight!r}")
    for key in ("smoothness", "smoothness_noise"):
        value = out[key]
        if isinstance(value, bool) or not isinstance(value, (int, float)) or value < 0:
            raise ConfigError(f"pretrain {key} must be a number >= 0, got {value!r}")
    if not isinstance(out["teacher_flies_first"], bool):
        raise ConfigError(f"pretrain teacher_flies_first must be true or false, got {out['teacher_flies_first']!r}")
    noise = out.get("action_noise")
    if noise is not None and (isinstance(noise, bool) or not isinstance(noise, (int, float)) or noise < 0):
        raise ConfigError(f"pretrain action_noise must be a number >= 0, got {noise!r}")
    if not isinstance(out["teacher_kwargs"], dict):
        raise ConfigError(f"pretrain teacher_kwargs must be a mapping, got {out['teacher_kwargs']!r}")
    from agilequad.training.teachers import TEACHERS

    if out["teacher"] not in TEACHERS:
        raise ConfigError(f"unknown teacher {out['teacher']!r}; choose one of {', '.join(TEACHERS)}")
    return out


def check_stop_rate(rate: float | None) -> None:
    """A ``--stop-at-success`` rate must be in (0, 1] (or None: no early stop)."""
    if rate is not None and not 0 < rate <= 1:
        raise ConfigError(f"--stop-at-success must be a rate in (0, 1], got {rate}")


def stages(config: dict[str, Any]) -> list[dict[str, Any]]:
    """The training stages of a run: its curriculum, then the task itself up to ``n_timesteps``.

    Each stage is ``{until, reward_variant, env_kwargs, realism}``; a curriculum stage takes the
    run's reward variant and realism unless it names its own, and the run's env options updated
    with its own (so the action mode and control rate hold in every stage). A run shorter than its curriculum
    ends inside it (the stage it ends in is cut short; later ones are dropped).
    """
    main = {
        "until": config["n_timesteps"],
        "reward_variant": config.get("reward_variant", "default"),
        "env_kwargs": config.get("env_kwargs", {}),
        "realism": config.get("realism"),
        "learning_rate": config.get("learning_rate", 3e-4),
    }
    out = []
    for stage in [*config.get("curriculum", []), main]:
        env_kwargs = {**main["env_kwargs"], **stage.get("env_kwargs", {})}
        out.append({**main, **stage, "env_kwargs": env_kwargs, "until": min(stage["until"], main["until"])})
        if out[-1]["until"] == main["until"]:
            break
    return out


def algorithm_kwargs(config: dict[str, Any], algo: str = "ppo") -> dict[str, Any]:
    """The keyword arguments of ``algo``'s constructor from a configuration's hyperparameters (a
    profile or a run's config.yaml: the user's own files). A ``policy`` written ``"module:Class"``,
    as in Gymnasium entry points, is imported. A model file's network is built by
    ``models.load_model`` instead, from one of the classes a file may name."""
    return algorithm(algo).kwargs(config)
