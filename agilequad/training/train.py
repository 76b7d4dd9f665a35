"""``agilequad train``: PPO on the batched simulator with run folders, checkpoints and resume."""

from __future__ import annotations

import ctypes
import datetime as dt
import json
import shlex
import shutil
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import torch
import yaml
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import VecMonitor

from agilequad import kernels
from agilequad.envs.actions import ACTION_MAPPING
from agilequad.envs.factory import task_options
from agilequad.envs.sb3 import BatchVecNormalize, QuadRotorSB3VecEnv
from agilequad.evaluation.evaluate import EVAL_SEED, evaluate
from agilequad.evaluation.pilot import Pilot
from agilequad.files import atomic_write_bytes
from agilequad.models.files import (
    ModelFileError,
    load_model,
    normalisation_state,
    open_archive,
    read_meta,
    restore_normalisation,
    save_model,
)
from agilequad.tasks.registry import task_class
from agilequad.training.callbacks import Checkpoints, PeriodicEval, ProgressBar, RewardTermLogger, StopOnSignal
from agilequad.training.config import (
    ConfigError,
    apply_overrides,
    check_stop_rate,
    env_id_for,
    load_profile,
    ppo_kwargs,
    stages,
)
from agilequad.training.learner import FastPPO
from agilequad.training.pretrain import base_env, behaviour_clone
from agilequad.training.run_folder import (
    DEFAULT_KEEP_CHECKPOINTS,
    RunLock,
    checkpoint_files,
    newest_checkpoint,
    prune_checkpoints,
    remove_partial_writes,
    write_failure,
)
from agilequad.version import __version__

TRAIN_EVAL_SEED = EVAL_SEED + 500_000
"""Seeds of the evaluations during training: disjoint from training and from final evaluation."""


class Interrupted(Exception):
    def __init__(self, checkpoint: Path, timesteps: int, signum: int) -> None:
        super().__init__(f"interrupted at {timesteps} steps")
        self.checkpoint, self.timesteps, self.signum = checkpoint, timesteps, signum


def resolve_config(task: str, profile: str, overrides: dict[str, Any], seed: int) -> dict[str, Any]:
    config = apply_overrides(load_profile(task, profile), overrides)
    check_task_settings(task, config)
    return {
        "task": task,
        "env_id": env_id_for(task),
        "profile": profile,
        "seed": seed,
        "algo": "ppo",
        "hyperparams": config,
    }


def check_task_settings(task: str, hp: dict[str, Any]) -> None:
    """Build the task of every training stage once, so a bad reward variant or env option fails
    before a run folder is written."""
    cls = task_class(task)
    for stage in stages(hp):
        try:
            cls(
                reward_variant=stage["reward_variant"],
                fast_weights=stage["env_kwargs"].get("fast_weights"),
                **task_options(stage["env_kwargs"]),
            )
        except ValueError as exc:
            raise ConfigError(str(exc)) from None


def effective_end(hp: dict[str, Any], start: int) -> int:
    """Where training really ends: SB3 trains whole rollouts (n_envs x n_steps env-steps), so each
    stage ends at the first rollout boundary at or past its ``until``."""
    rollout = hp["n_envs"] * hp.get("n_steps", 2048)
    t = start
    for stage in stages(hp):
        if stage["until"] > t:
            t += -(-(stage["until"] - t) // rollout) * rollout
    return t


def stage_at(hp: dict[str, Any], steps: int) -> dict[str, Any]:
    """The training stage a run is in after ``steps`` env-steps (the last one once past them all)."""
    all_stages = stages(hp)
    return next((stage for stage in all_stages if steps < stage["until"]), all_stages[-1])


def make_train_env(task: str, hp: dict[str, Any], stage: dict[str, Any], seed: int, normalisation: dict | None = None):
    """The SB3 training env; ``stage`` (from :func:`stage_at`) picks reward variant and env options."""
    venv = QuadRotorSB3VecEnv(
        task, hp["n_envs"], reward_variant=stage["reward_variant"], realism=stage.get("realism"), **stage["env_kwargs"]
    )
    venv.seed(seed)
    venv = VecMonitor(venv)
    if hp.get("normalize", False):
        venv = BatchVecNormalize(venv, gamma=hp.get("gamma", 0.99))
        if normalisation is not None:
            restore_normalisation(venv, normalisation)
    return venv


def model_meta(config: dict[str, Any], model: PPO, venv, run_dir: Path | None) -> dict[str, Any]:
    base = base_env(venv)
    return {
        "agilequad_version": __version__,
        "task": config["task"],
        "env_id": config["env_id"],
        "obs_dim": base.sim.obs_dim,
        "env_kwargs": env_kwargs_of(config),
        "action_mapping": {
            "kind": ACTION_MAPPING,
            "max_thrust_n": base.sim.max_thrust,
            "action_mode": base.sim.action_mode,
            "low": base.sim.action_low.tolist(),
            "high": base.sim.action_high.tolist(),
        },
        "train_realism": base.sim.realism.to_dict() if base.sim.realism.enabled else None,
        "normalisation": normalisation_state(venv),
        "num_timesteps": int(model.num_timesteps),
        "config": config,
        "run_dir": str(run_dir) if run_dir else None,
    }


def default_run_dir(task: str) -> Path:
    stamp = dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    return Path("runs") / f"{task}-{stamp}"


def _write_atomic(path: Path, text: str) -> None:
    atomic_write_bytes(path, text.encode())


def train(
    task: str | None = None,
    profile: str = "default",
    overrides: dict[str, Any] | None = None,
    seed: int = 0,
    out: Path | None = None,
    resume: Path | None = None,
    extra_timesteps: int | None = None,
    progress: bool = True,
    torch_threads: int | None = None,
    command: list[str] | None = None,
    stop_at_success: float | None = None,
    keep_checkpoints: int = DEFAULT_KEEP_CHECKPOINTS,
    init_from: str | Path | None = None,
    on_eval: Callable[[dict], None] | None = None,
) -> Path:
    """Train (or resume) a run; returns the run folder. Raises ConfigError/ModelFileError on bad
    input, RunLockedError when another training holds the folder, RunWriteError when a file of
    the run cannot be written.

    ``stop_at_success``: end training early once an evaluation during training (on seeds of its
    own, disjoint from the final evaluation's) reaches this success rate. ``keep_checkpoints``:
    how many step checkpoints to keep (the newest; ``latest.zip`` and ``model.zip`` always stay).
    ``init_from``: a bundled pilot's name or a model zip whose policy weights and observation
    statistics a new run starts from (transfer between tasks or from the ideal vehicle).
    ``on_eval``: called with each in-training evaluation (``timesteps``, ``wall_seconds``,
    ``success_rate``, ``mean_return``), e.g. to report to a sweep.
    """
    if init_from is not None and resume is not None:
        raise ConfigError("--init-from starts a new run; it cannot be combined with --resume")
    check_stop_rate(stop_at_success)
    if isinstance(keep_checkpoints, bool) or not isinstance(keep_checkpoints, int) or keep_checkpoints < 1:
        raise ConfigError(f"keep-checkpoints must be a positive integer, got {keep_checkpoints!r}")
    overrides = dict(overrides or {})
    threads_before, sim_threads_before = torch.get_num_threads(), kernels.threads()
    try:
        if torch_threads:  # the learner's and the simulator's threads both keep to the CPUs given
            torch.set_num_threads(torch_threads)
            kernels.set_threads(torch_threads)
        return _train(task, profile, overrides, seed, out, resume, extra_timesteps, progress, command,
                      stop_at_success, keep_checkpoints, init_from, on_eval)  # fmt: skip
    finally:
        torch.set_num_threads(threads_before)
        kernels.set_threads(sim_threads_before)


def _train(
    task, profile, overrides, seed, out, resume, extra_timesteps, progress, command, stop_at_success, keep, init_from,
    on_eval=None,
) -> Path:  # fmt: skip
    if resume is not None:
        run_dir = _resume_folder(Path(resume), out)
    else:
        if task is None:
            raise ConfigError("name a task or pass --resume")
        run_dir = Path(out) if out else default_run_dir(task)
    fresh = resume is None and (not run_dir.exists() or (run_dir.is_dir() and not any(run_dir.iterdir())))
    if resume is None:
        try:
            run_dir.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ConfigError(f"cannot create run folder {run_dir}: {exc.strerror}") from None
    try:
        with RunLock(run_dir):
            try:
                return _train_locked(run_dir, task, profile, overrides, seed, resume, extra_timesteps, progress,
                                     command, stop_at_success, keep, init_from, on_eval)  # fmt: skip
            except OSError as exc:
                failure = write_failure(exc, run_dir)
                if failure is None:
                    raise
                raise failure from None
    except BaseException:
        if fresh and run_dir.is_dir() and not checkpoint_files(run_dir):
            shutil.rmtree(run_dir, ignore_errors=True)  # a failed start leaves no folder behind
        raise


def _resume_folder(path: Path, out: Path | None) -> Path:
    """The run folder a ``--resume`` argument names (a run folder, or a model zip)."""
    if path.is_dir():
        return path
    if not path.exists():
        raise ModelFileError(f"nothing to resume at {path}: no such run folder or model file")
    meta = read_meta(path)
    if out is not None:
        run_dir = Path(out)
    elif meta.get("run_dir") and Path(meta["run_dir"]).is_dir():
        run_dir = Path(meta["run_dir"])
    else:
        run_dir = default_run_dir(meta["task"])
    run_dir.mkdir(parents=True, exist_ok=True)
    return run_dir


def _train_locked(
    run_dir,
    task,
    profile,
    overrides,
    seed,
    resume,
    extra_timesteps,
    progress,
    command,
    stop_at_success,
    keep,
    init_from=None,
    on_eval=None,
) -> Path:
    keep_freed_memory()
    history: list[dict[str, Any]] = []
    zip_path = None
    if resume is not None:
        remove_partial_writes(run_dir)
        zip_path = _checkpoint_to_resume(Path(resume), run_dir)
        if zip_path is None:  # killed before its first checkpoint: start it again from its config
            saved = yaml.safe_load((run_dir / "config.yaml").read_text())
            task, profile, seed = saved["task"], saved["profile"], saved["seed"]
            overrides = {**saved["hyperparams"], **overrides}
            print(f"agilequad: {run_dir} has no checkpoint yet; starting it again from its config.yaml",
                  file=sys.stderr)  # fmt: skip
            for stale in ("checkpoints", "tb"):
                _clear(run_dir / stale)
    if zip_path is not None:
        meta = read_meta(zip_path)
        if "config" not in meta:
            raise ConfigError(f"{zip_path} was imported (agilequad import), not trained here: it has no training "
                              f"configuration to resume; start a run from its weights with --init-from {zip_path}")  # fmt: skip
        config = meta["config"]
        if not (run_dir / "config.yaml").exists():
            (run_dir / "config.yaml").write_text(yaml.safe_dump(config, sort_keys=False))
        if task is not None and task != config["task"]:
            raise ConfigError(f"{resume} is a {config['task']} run, not {task}")
        task = config["task"]
        if overrides:
            config["hyperparams"] = apply_overrides(config["hyperparams"], overrides)
            check_task_settings(task, config["hyperparams"])
        hp = config["hyperparams"]
        fixed = {"policy", "policy_kwargs"} & set(overrides)
        if fixed:
            raise ConfigError(f"cannot change {', '.join(sorted(fixed))} when resuming: the network is already built")
        done_steps = int(meta["num_timesteps"])
        if extra_timesteps is not None:
            hp["n_timesteps"] = done_steps + extra_timesteps
        if done_steps >= hp["n_timesteps"]:
            raise ConfigError(f"{zip_path} already has {done_steps} steps; pass --timesteps N to train N more")
        # A fresh seed stream for the resumed episodes, still reproducible from the run.
        stage = stage_at(hp, done_steps)
        venv = make_train_env(task, hp, stage, config["seed"] + done_steps, meta["normalisation"])
        model, _ = load_model(zip_path, env=venv, algorithm=FastPPO, **ppo_kwargs(overrides))
        model.tensorboard_log = str(run_dir / "tb")
        history = _read_history(run_dir)
        _append_command(run_dir, command)
    else:
        if extra_timesteps is not None:
            overrides["n_timesteps"] = extra_timesteps
        config = resolve_config(task, profile, overrides, seed)
        hp = config["hyperparams"]
        if resume is None and ((run_dir / "model.zip").exists() or (run_dir / "checkpoints").exists()):
            raise ConfigError(f"{run_dir} already holds a run; choose another --out or use --resume {run_dir}")
        source = _init_source(init_from, task) if init_from is not None else None
        if source is not None:
            config["init_from"] = source
        (run_dir / "config.yaml").write_text(yaml.safe_dump(config, sort_keys=False))
        _append_command(run_dir, command)
        stage = stage_at(hp, 0)
        init_norm = read_meta(source["path"])["normalisation"] if source is not None else None
        gains_dial = source is not None and _gains_dial(source["path"], stage)
        if gains_dial:
            init_norm = _with_dial_statistics(init_norm)
        venv = make_train_env(task, hp, stage, seed, init_norm)
        model = FastPPO(
            env=venv, seed=seed, device="cpu", tensorboard_log=str(run_dir / "tb"), verbose=0, **ppo_kwargs(hp)
        )
        if source is not None:
            _load_weights(model, Path(source["path"]), gains_dial)
        if "pretrain" in hp:
            _pretrain(model, venv, hp["pretrain"], seed, run_dir)
        done_steps = 0

    use_fused_adam(model)
    (run_dir / "checkpoints").mkdir(exist_ok=True)
    eval_kwargs = env_kwargs_of(config)
    end = effective_end(hp, done_steps)
    if end != hp["n_timesteps"]:
        rollout = hp["n_envs"] * hp.get("n_steps", 2048)
        print(f"agilequad: training to {end:,} env-steps: {hp['n_timesteps']:,} rounded up to whole rollouts of "
              f"{hp['n_envs']} drones x {hp.get('n_steps', 2048)} steps = {rollout:,}", flush=True)  # fmt: skip
    if done_steps == 0:
        config["n_timesteps_effective"] = end
        (run_dir / "config.yaml").write_text(yaml.safe_dump(config, sort_keys=False))

    def save(tag: str) -> Path:
        path = run_dir / "checkpoints" / f"step-{tag}.zip"
        save_model(model, path, model_meta(config, model, venv, run_dir))
        save_model(model, run_dir / "checkpoints" / "latest.zip", model_meta(config, model, venv, run_dir))
        prune_checkpoints(run_dir, keep)
        return path

    def live_eval():
        pilot = Pilot(model.policy, {**model_meta(config, model, venv, run_dir)}, normalisation_state(venv))
        return evaluate(task, pilot, hp.get("eval_episodes", 100), TRAIN_EVAL_SEED, eval_kwargs)

    _set_learning_rate(model, stage)
    stopper = StopOnSignal()
    evaluator = PeriodicEval(hp.get("eval_freq", 250_000), live_eval, history, stop_at_success, on_eval)
    callbacks = [
        stopper,
        RewardTermLogger(),
        evaluator,
        Checkpoints(hp.get("checkpoint_freq", 500_000), save),
        ProgressBar(end, disable=not progress),
    ]
    t0 = time.perf_counter()
    stopper.install()
    try:
        while True:
            model.learn(
                total_timesteps=stage["until"] - model.num_timesteps,
                callback=callbacks,
                reset_num_timesteps=False,
                tb_log_name="ppo",
            )
            if stopper.received is not None or evaluator.reached or model.num_timesteps >= hp["n_timesteps"]:
                break
            # Next curriculum stage: same policy and normalisation statistics, new env options.
            stage = stage_at(hp, model.num_timesteps)
            normalisation = normalisation_state(venv)
            venv.close()
            venv = make_train_env(task, hp, stage, config["seed"] + model.num_timesteps, normalisation)
            model.set_env(venv)
            _set_learning_rate(model, stage)
            print(f"curriculum: from step {model.num_timesteps}, training with "
                  f"{env_kwargs_of({'hyperparams': stage})}, realism {stage.get('realism') or 'none'}",
                  file=sys.stderr)  # fmt: skip
    finally:
        stopper.uninstall()
    wall = time.perf_counter() - t0
    _write_history(run_dir, history)
    _log_time(run_dir, model.num_timesteps - done_steps, wall)
    if stopper.received is not None:
        path = save(f"{model.num_timesteps}")
        raise Interrupted(path, model.num_timesteps, stopper.received)

    save_model(model, run_dir / "model.zip", model_meta(config, model, venv, run_dir))
    save(f"{model.num_timesteps}")
    final = Pilot.load(run_dir / "model.zip")
    result = evaluate(task, final, 100, EVAL_SEED, eval_kwargs)
    report = result.to_dict()
    report.update(
        {
            "num_timesteps": int(model.num_timesteps),
            "train_seconds_this_session": wall,
            "stopped_at_success": evaluator.reached,
            "model": "model.zip",
        }
    )
    _write_atomic(run_dir / "eval.json", json.dumps(report, indent=1))
    venv.close()
    return run_dir


def env_kwargs_of(config: dict[str, Any]) -> dict[str, Any]:
    """The env options a run trains (and is evaluated) with."""
    hp = config["hyperparams"]
    return {"reward_variant": hp.get("reward_variant", "default"), **hp.get("env_kwargs", {})}


def use_fused_adam(model: PPO) -> None:
    """Step the policy's Adam with PyTorch's fused kernel: the same update, in one pass over all
    parameters instead of a dozen small operations per tensor (the hover's update about a tenth
    faster: docs/benchmarks.md). Set on the optimizer, not in ``policy_kwargs``, so that zips
    saved without it load and resume as they are."""
    optimizer = model.policy.optimizer
    if isinstance(optimizer, torch.optim.Adam):
        for group in optimizer.param_groups:
            group.update(fused=True, foreach=None)


def keep_freed_memory() -> None:
    """Have glibc's malloc keep freed memory for the next allocation instead of unmapping it.

    By default every freed block of over 128 KB (a 2,048 x 128 activation is 1 MB) goes back to
    the kernel and the next one page-faults in afresh: some 20-35 thousand page faults per PPO
    update of the hover, about a hundred with this (docs/benchmarks.md). The process keeps the
    memory a minibatch needs, a few tens of MB. A no-op where the C library is not glibc."""
    if not sys.platform.startswith("linux"):
        return
    try:
        libc = ctypes.CDLL("libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return
    m_trim_threshold, m_mmap_threshold = -1, -3  # <malloc.h>
    mallopt(m_mmap_threshold, 32 << 20)  # glibc's largest
    mallopt(m_trim_threshold, 1 << 30)


def _set_learning_rate(model: PPO, stage: dict[str, Any]) -> None:
    """A stage may train at a learning rate of its own (e.g. lower once the dynamics are randomised)."""
    rate = stage.get("learning_rate")
    if rate is not None and rate != model.learning_rate:
        model.learning_rate = rate
        model._setup_lr_schedule()


def _pretrain(model: PPO, venv, spec: dict[str, Any], seed: int, run_dir: Path) -> None:
    """Behaviour cloning from the profile's scripted teacher (agilequad.training.pretrain);
    its summary goes to ``pretrain.json`` in the run folder."""
    summary = behaviour_clone(model, venv, spec, seed)
    _write_atomic(run_dir / "pretrain.json", json.dumps(summary, indent=1))
    rounds = summary["rounds"]
    dagger = "".join(f"; DAgger round {k}: the policy {r['success_rate']:.0%}" for k, r in enumerate(rounds[1:], 1))
    print(f"pretrain: {summary['env_steps']:,} env-steps (teacher {summary['teacher']!r}: "
          f"{summary['teacher_success_rate']:.0%} of its {summary['teacher_episodes']} episodes succeeded{dagger}), "
          f"cloned in {summary['fit_seconds']:.0f} s: action MSE {summary['action_mse']:.4f}", file=sys.stderr)  # fmt: skip


def _init_source(init_from: str | Path, task: str) -> dict[str, Any]:
    """Where a new run's starting weights come from: a bundled pilot's name or a model zip."""
    import hashlib

    from agilequad.pilots import bundled_names, pilot_path

    path = pilot_path(str(init_from)) if str(init_from) in bundled_names() else Path(init_from)
    meta = read_meta(path)
    return {
        "path": str(path),
        "task": meta["task"],
        "num_timesteps": int(meta["num_timesteps"]),
        "sha256": hashlib.sha256(path.read_bytes()).hexdigest(),
    }


DIAL_STATISTICS = (0.5, 1.0 / 12.0)
"""Mean and variance of a dial drawn from U(0, 1): the observation statistics a pilot that gains
the dial starts with for its new entry."""
FIRST_LAYERS = ("mlp_extractor.policy_net.0.weight", "mlp_extractor.value_net.0.weight")


def _gains_dial(path, stage: dict[str, Any]) -> bool:
    """True when a run with the speed-safety dial starts from a pilot without it."""
    return "aggressiveness" in stage["env_kwargs"] and "aggressiveness" not in read_meta(path).get("env_kwargs", {})


def _with_dial_statistics(normalisation: dict | None) -> dict | None:
    """The source's observation statistics with the dial's appended (its last entry)."""
    if normalisation is None or "obs_rms" not in normalisation:
        return normalisation
    rms = normalisation["obs_rms"]
    mean, var = DIAL_STATISTICS
    return {**normalisation, "obs_rms": {**rms, "mean": [*rms["mean"], mean], "var": [*rms["var"], var]}}


def _load_weights(model: PPO, path: Path, gains_dial: bool = False) -> None:
    """The source's policy weights; for a run that adds the dial to a pilot without it, its first
    layers get a zero weight on the new last entry, so it starts flying as the source at every setting."""
    import torch

    archive = open_archive(path)
    tensors = dict(archive.tensors["policy"])
    if gains_dial:
        for name in FIRST_LAYERS:
            if name in tensors:
                w = tensors[name]
                tensors[name] = torch.cat([w, torch.zeros(w.shape[0], 1, dtype=w.dtype)], dim=1)
    try:
        model.policy.load_state_dict(tensors)
    except (KeyError, RuntimeError):
        raise ConfigError(
            f"--init-from {path}: its network does not fit this run's (observation size "
            f"({archive.meta['obs_dim']},) vs {model.observation_space.shape}, or another net_arch)"
        ) from None


def _checkpoint_to_resume(path: Path, run_dir: Path) -> Path | None:
    """The model zip to continue: ``path`` itself, or a run folder's newest readable checkpoint
    (None if the folder has a config but no checkpoint yet)."""
    if path.is_file():
        return path
    best = newest_checkpoint(run_dir)
    if best is not None:
        return best.path
    if (run_dir / "config.yaml").exists():
        return None
    raise ModelFileError(f"{path} holds no checkpoint to resume and no config.yaml: is it a run folder?")


def _clear(folder: Path) -> None:
    if folder.is_dir():
        for p in sorted(folder.rglob("*"), reverse=True):
            p.unlink() if p.is_file() else p.rmdir()


def _append_command(run_dir: Path, command: list[str] | None) -> None:
    line = shlex.join(command if command is not None else sys.argv)
    with open(run_dir / "command.txt", "a") as f:
        f.write(f"{dt.datetime.now().isoformat(timespec='seconds')}  agilequad {__version__}  {line}\n")


def _read_history(run_dir: Path) -> list[dict[str, Any]]:
    path = run_dir / "eval_history.json"
    return json.loads(path.read_text()) if path.exists() else []


def _write_history(run_dir: Path, history: list[dict[str, Any]]) -> None:
    _write_atomic(run_dir / "eval_history.json", json.dumps(history, indent=1))


def _log_time(run_dir: Path, steps: int, seconds: float) -> None:
    path = run_dir / "timing.json"
    sessions = json.loads(path.read_text()) if path.exists() else []
    sessions.append(
        {"env_steps": int(steps), "wall_seconds": round(seconds, 2), "steps_per_second": steps / max(seconds, 1e-9)}
    )
    _write_atomic(path, json.dumps(sessions, indent=1))
