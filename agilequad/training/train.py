"""``agilequad train``: PPO on the batched simulator with run folders, checkpoints and resume."""

from __future__ import annotations

import ctypes
import datetime as dt
import json
import shlex
import shutil
import signal
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
import yaml
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import VecMonitor

from agilequad import kernels
from agilequad.dynamics.vehicles import N_AIRFRAME_FEATURES
from agilequad.envs.actions import ACTION_MAPPING, action_to_normalised
from agilequad.envs.options import SimOptions
from agilequad.envs.sb3 import BatchVecNormalize, QuadRotorSB3VecEnv
from agilequad.evaluation.evaluate import EVAL_SEED, evaluate
from agilequad.evaluation.pilot import Pilot
from agilequad.files import atomic_write_bytes
from agilequad.models.algorithms import algorithm, attribute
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
    algorithm_kwargs,
    apply_overrides,
    check_anchor,
    check_stop_rate,
    env_id_for,
    load_profile,
    pretrain_stages,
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
from agilequad.training.teachers import make_teacher
from agilequad.version import __version__

TRAIN_EVAL_SEED = EVAL_SEED + 500_000
"""Seeds of the evaluations during training: disjoint from training and from final evaluation."""


class Interrupted(Exception):
    def __init__(self, checkpoint: Path, timesteps: int, signum: int) -> None:
        super().__init__(f"interrupted at {timesteps} steps")
        self.checkpoint, self.timesteps, self.signum = checkpoint, timesteps, signum


def resolve_config(
    task: str, profile: str, *, overrides: dict[str, Any], seed: int, algo: str = "ppo"
) -> dict[str, Any]:
    config = apply_overrides(load_profile(task, profile, algo), overrides, algo)
    check_task_settings(task, config)
    return {
        "task": task,
        "env_id": env_id_for(task),
        "profile": profile,
        "seed": seed,
        "algo": algo,
        "hyperparams": config,
    }


def trainer_class(algo: str) -> type:
    """The class a run of ``algo`` trains: :class:`FastPPO` for PPO, SB3's own for the others."""
    return FastPPO if algo == "ppo" else algorithm(algo).cls()


def check_task_settings(task: str, hp: dict[str, Any]) -> None:
    """Build the task of every training stage once, so a bad reward variant or env option fails
    before a run folder is written."""
    cls = task_class(task)
    for stage in stages(hp):
        try:
            given = {**stage["env_kwargs"], "reward_variant": stage["reward_variant"], "realism": stage.get("realism")}
            sim, own = SimOptions.split(given)
            cls(
                reward_variant=sim.reward_variant,
                reward_weights=sim.reward_weights,
                fast_weights=sim.fast_weights,
                **own,
            )
        except ValueError as exc:
            raise ConfigError(str(exc)) from None


def effective_end(hp: dict[str, Any], start: int, algo: str = "ppo") -> int:
    """Where training really ends: SB3 trains whole rollouts (PPO's n_envs x n_steps env-steps,
    an off-policy algorithm's n_envs x train_freq), so each stage ends at the first rollout
    boundary at or past its ``until``."""
    rollout = algorithm(algo).rollout(hp)
    t = start
    for stage in stages(hp):
        if stage["until"] > t:
            t += -(-(stage["until"] - t) // rollout) * rollout
    return t


def stage_at(hp: dict[str, Any], steps: int) -> dict[str, Any]:
    """The training stage a run is in after ``steps`` env-steps (the last one once past them all)."""
    all_stages = stages(hp)
    return next((stage for stage in all_stages if steps < stage["until"]), all_stages[-1])


def make_train_env(
    task: str, hp: dict[str, Any], *, stage: dict[str, Any], seed: int, normalisation: dict | None = None
):
    """The SB3 training env; ``stage`` (from :func:`stage_at`) picks reward variant and env options."""
    venv = QuadRotorSB3VecEnv(
        task, hp["n_envs"], reward_variant=stage["reward_variant"], realism=stage.get("realism"), **stage["env_kwargs"]
    )
    venv.seed(seed)
    venv = VecMonitor(venv)
    if hp.get("normalize", False):
        venv = BatchVecNormalize(venv, gamma=hp.get("gamma", 0.99), norm_reward=hp.get("normalize_reward", True))
        if normalisation is not None:
            restore_normalisation(venv, normalisation)
    return venv


def model_meta(config: dict[str, Any], model: PPO, *, venv, run_dir: Path | None) -> dict[str, Any]:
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


@dataclass(frozen=True)
class TrainRequest:
    """What a user asks of ``agilequad train``: a new run (task, profile, overrides, seed, out,
    init_from) or a resumed one (resume), and how to run it.

    ``stop_at_success``: end training early once an evaluation during training (on seeds of its
    own, disjoint from the final evaluation's) reaches this success rate. ``keep_checkpoints``:
    how many step checkpoints to keep (the newest; ``latest.zip`` and ``model.zip`` always stay).
    ``init_from``: a bundled pilot's name or a model zip whose policy weights and observation
    statistics a new run starts from (transfer between tasks or from the ideal vehicle).
    ``on_eval``: called with each in-training evaluation (``timesteps``, ``wall_seconds``,
    ``success_rate``, ``mean_return``), e.g. to report to a sweep.
    """

    task: str | None = None
    profile: str = "default"
    overrides: dict[str, Any] = field(default_factory=dict)
    seed: int = 0
    out: Path | None = None
    resume: Path | None = None
    extra_timesteps: int | None = None
    progress: bool = True
    torch_threads: int | None = None
    command: list[str] | None = None
    stop_at_success: float | None = None
    keep_checkpoints: int = DEFAULT_KEEP_CHECKPOINTS
    init_from: str | Path | None = None
    on_eval: Callable[[dict], None] | None = None
    algo: str = "ppo"

    def check(self) -> None:
        if self.init_from is not None and self.resume is not None:
            raise ConfigError("--init-from starts a new run; it cannot be combined with --resume")
        algorithm(self.algo)
        if self.algo != "ppo" and self.init_from is not None:
            raise ConfigError(
                f"--init-from starts from a PPO pilot's weights; a {self.algo.upper()} run starts from scratch"
            )
        check_stop_rate(self.stop_at_success)
        keep = self.keep_checkpoints
        if isinstance(keep, bool) or not isinstance(keep, int) or keep < 1:
            raise ConfigError(f"keep-checkpoints must be a positive integer, got {keep!r}")
        if self.resume is None and self.task is None:
            raise ConfigError("name a task or pass --resume")


def train(task: str | None = None, profile: str = "default", **request: Any) -> Path:
    """Train (or resume) a run; returns the run folder. The keywords are :class:`TrainRequest`'s.

    Raises ConfigError/ModelFileError on bad input, RunLockedError when another training holds
    the folder, RunWriteError when a file of the run cannot be written, :class:`Interrupted` on
    SIGINT/SIGTERM (after saving a checkpoint).
    """
    request = TrainRequest(task, profile, **{**request, "overrides": dict(request.get("overrides") or {})})
    request.check()
    threads_before, sim_threads_before = torch.get_num_threads(), kernels.threads()
    try:
        if request.torch_threads:  # the learner's and the simulator's threads both keep to the CPUs given
            torch.set_num_threads(request.torch_threads)
            kernels.set_threads(request.torch_threads)
        return _train_in_folder(request)
    finally:
        torch.set_num_threads(threads_before)
        kernels.set_threads(sim_threads_before)


def _train_in_folder(request: TrainRequest) -> Path:
    """Find (or make) the run folder, lock it, and train: prepare, the stages, finish."""
    if request.resume is not None:
        run_dir = _resume_folder(Path(request.resume), request.out)
    else:
        run_dir = Path(request.out) if request.out else default_run_dir(request.task)
    fresh = request.resume is None and (not run_dir.exists() or (run_dir.is_dir() and not any(run_dir.iterdir())))
    if request.resume is None:
        try:
            run_dir.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ConfigError(f"cannot create run folder {run_dir}: {exc.strerror}") from None
    try:
        with RunLock(run_dir):
            try:
                run = TrainingRun(request, run_dir)
                run.prepare()
                run.train_stages()
                return run.finish()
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


class TrainingRun:
    """One training session in its (locked) run folder: :meth:`prepare` builds the model and env
    (a new run, or one resumed from its checkpoint), :meth:`train_stages` trains through the
    curriculum, :meth:`finish` saves and evaluates the model."""

    def __init__(self, request: TrainRequest, run_dir: Path) -> None:
        self.request = request
        self.run_dir = run_dir
        self.task = request.task
        self.history: list[dict[str, Any]] = []
        self.config: dict[str, Any] = {}
        self.hp: dict[str, Any] = {}
        self.stage: dict[str, Any] = {}
        self.model: PPO | None = None
        self.algo = request.algo
        self.venv = None
        self.done_steps = 0
        """Env-steps the model had when this session started."""
        self.end = 0
        """Env-steps the session trains to (the budget rounded up to whole rollouts)."""
        self.wall = 0.0

    # ------------------------------------------------------------------------------- prepare

    def prepare(self) -> None:
        keep_freed_memory()
        request, zip_path = self.request, None
        task, profile, seed, overrides = request.task, request.profile, request.seed, dict(request.overrides)
        if request.resume is not None:
            remove_partial_writes(self.run_dir)
            zip_path = _checkpoint_to_resume(Path(request.resume), self.run_dir)
            if zip_path is None:  # killed before its first checkpoint: start it again from its config
                saved = yaml.safe_load((self.run_dir / "config.yaml").read_text())
                task, profile, seed = saved["task"], saved["profile"], saved["seed"]
                self.algo = saved.get("algo", "ppo")
                overrides = {**saved["hyperparams"], **overrides}
                print(f"agilequad: {self.run_dir} has no checkpoint yet; starting it again from its config.yaml",
                      file=sys.stderr)  # fmt: skip
                for stale in ("checkpoints", "tb"):
                    _clear(self.run_dir / stale)
        if zip_path is not None:
            self._resume(zip_path, task, overrides=overrides)
        else:
            self._start(task, profile, seed=seed, overrides=overrides)
        use_fused_adam(self.model, self.algo)
        (self.run_dir / "checkpoints").mkdir(exist_ok=True)
        self.end = effective_end(self.hp, self.done_steps, self.algo)
        hp = self.hp
        if self.end != hp["n_timesteps"]:
            rollout = algorithm(self.algo).rollout(hp)
            print(f"agilequad: training to {self.end:,} env-steps: {hp['n_timesteps']:,} rounded up to whole rollouts "
                  f"of {hp['n_envs']} drones x {rollout // hp['n_envs']} steps = {rollout:,}", flush=True)  # fmt: skip
        if self.done_steps == 0:
            self.config["n_timesteps_effective"] = self.end
            self._write_config()

    def _resume(self, zip_path: Path, task: str | None, *, overrides: dict[str, Any]) -> None:
        """Continue from the checkpoint ``zip_path``, with ``overrides`` applied to its settings."""
        meta = read_meta(zip_path)
        if "config" not in meta:
            raise ConfigError(f"{zip_path} was imported (agilequad import), not trained here: it has no training "
                              f"configuration to resume; start a run from its weights with --init-from {zip_path}")  # fmt: skip
        config = self.config = meta["config"]
        if not (self.run_dir / "config.yaml").exists():
            self._write_config()
        if task is not None and task != config["task"]:
            raise ConfigError(f"{self.request.resume} is a {config['task']} run, not {task}")
        self.task = config["task"]
        algo = self.algo = config.get("algo", "ppo")
        if overrides:
            config["hyperparams"] = apply_overrides(config["hyperparams"], overrides, algo)
            check_task_settings(self.task, config["hyperparams"])
        hp = self.hp = config["hyperparams"]
        fixed = {"policy", "policy_kwargs"} & set(overrides)
        if fixed:
            raise ConfigError(f"cannot change {', '.join(sorted(fixed))} when resuming: the network is already built")
        self.done_steps = done = int(meta["num_timesteps"])
        if self.request.extra_timesteps is not None:
            hp["n_timesteps"] = done + self.request.extra_timesteps
        pretrain_left = _pretrain_left(hp, self.run_dir, done)
        if done >= hp["n_timesteps"] and not pretrain_left:
            raise ConfigError(f"{zip_path} already has {done} steps; pass --timesteps N to train N more")
        # A fresh seed stream for the resumed episodes, still reproducible from the run.
        self.stage = stage_at(hp, done)
        self.venv = make_train_env(
            self.task, hp, stage=self.stage, seed=config["seed"] + done, normalisation=meta["normalisation"]
        )
        self.model, _ = load_model(zip_path, env=self.venv, algorithm=trainer_class(algo),
                                   **algorithm_kwargs(overrides, algo))  # fmt: skip
        if not algorithm(algo).on_policy:  # its replay buffer starts empty: fill it again before updating
            self.model.learning_starts += done
        self.model.tensorboard_log = str(self.run_dir / "tb")
        _set_anchor(self.model, self.venv, hp)
        self.history = _read_history(self.run_dir)
        _append_command(self.run_dir, self.request.command)
        if pretrain_left:
            self._pretrain()

    def _start(self, task: str, profile: str, *, seed: int, overrides: dict[str, Any]) -> None:
        """A new run of ``task`` from its profile (or from ``init_from``'s weights)."""
        run_dir, request = self.run_dir, self.request
        if request.extra_timesteps is not None:
            overrides["n_timesteps"] = request.extra_timesteps
        self.task = task
        config = self.config = resolve_config(task, profile, overrides=overrides, seed=seed, algo=self.algo)
        hp = self.hp = config["hyperparams"]
        if request.resume is None and ((run_dir / "model.zip").exists() or (run_dir / "checkpoints").exists()):
            raise ConfigError(f"{run_dir} already holds a run; choose another --out or use --resume {run_dir}")
        source = _init_source(request.init_from, task) if request.init_from is not None else None
        if source is not None:
            config["init_from"] = source
        self._write_config()
        _append_command(run_dir, request.command)
        self.stage = stage_at(hp, 0)
        self.venv = make_train_env(task, hp, stage=self.stage, seed=seed)
        inputs = None
        if source is not None:  # the source's statistics, widened where this run's observation is
            sim, meta = base_env(self.venv).sim, read_meta(source["path"])
            gains_dial = _gains_dial(meta, self.stage)
            inputs = input_map(meta, sim, gains_dial=gains_dial)
            norm = meta["normalisation"]
            if norm is not None and hp.get("normalize", False):
                restore_normalisation(
                    self.venv, norm if inputs is None else widened_statistics(norm, inputs, sim, gains_dial)
                )
        self.model = trainer_class(self.algo)(
            env=self.venv, seed=seed, device="cpu", tensorboard_log=str(run_dir / "tb"), verbose=0,
            **algorithm_kwargs(hp, self.algo),
        )  # fmt: skip
        if source is not None:
            _load_weights(self.model, Path(source["path"]), inputs)
            std = overrides.get("policy_kwargs", {}).get("log_std_init")
            if std is not None and hasattr(self.model.policy, "log_std"):  # asked for: the source's is replaced
                with torch.no_grad():
                    self.model.policy.log_std.fill_(float(std))
        elif hp.get("initial_action") == "hover":
            _start_at_hover(self.model, base_env(self.venv).sim)
        _set_anchor(self.model, self.venv, hp)
        if "pretrain" in hp:
            self._pretrain()

    def _pretrain(self) -> None:
        """The profile's pretrain, a checkpoint after each stage (at step 0: PPO has not started);
        SIGINT or SIGTERM during a stage stops it there, and the last checkpoint is the one to
        resume from (the stage it stopped in is flown again)."""
        hp, seed = self.hp, self.config["seed"]
        previous = {}
        if threading.current_thread() is threading.main_thread():  # signals reach only the main thread
            for sig in (signal.SIGINT, signal.SIGTERM):
                previous[sig] = signal.signal(sig, _stop_pretrain)
        try:
            _pretrain(self.model, self.venv, spec=hp["pretrain"], seed=seed, run_dir=self.run_dir,
                      save=lambda: self.save("0"))  # fmt: skip
        except KeyboardInterrupt as stop:
            last = newest_checkpoint(self.run_dir, warn=False)
            if last is None:
                raise
            raise Interrupted(last.path, 0, getattr(stop, "signum", signal.SIGINT)) from None
        finally:
            for sig, handler in previous.items():
                signal.signal(sig, handler)

    def _write_config(self) -> None:
        (self.run_dir / "config.yaml").write_text(yaml.safe_dump(self.config, sort_keys=False))

    # -------------------------------------------------------------------------------- stages

    def save(self, tag: str) -> Path:
        """A step checkpoint (and ``latest.zip``), pruned to the newest ``keep_checkpoints``."""
        path = self.run_dir / "checkpoints" / f"step-{tag}.zip"
        meta = model_meta(self.config, self.model, venv=self.venv, run_dir=self.run_dir)
        save_model(self.model, path, meta)
        save_model(self.model, self.run_dir / "checkpoints" / "latest.zip", meta)
        prune_checkpoints(self.run_dir, self.request.keep_checkpoints)
        return path

    def live_eval(self):
        """An evaluation during training, on its own seeds, of the policy as it stands."""
        model, venv = self.model, self.venv
        pilot = Pilot(
            model.policy, {**model_meta(self.config, model, venv=venv, run_dir=self.run_dir)}, normalisation_state(venv)
        )
        return evaluate(
            self.task, pilot, self.hp.get("eval_episodes", 100), TRAIN_EVAL_SEED, env_kwargs_of(self.config)
        )

    def train_stages(self) -> None:
        """Train to the end of the run, stage by stage, until done, stopped by a signal or at the
        success rate asked for."""
        hp, model, request = self.hp, self.model, self.request
        _set_learning_rate(model, self.stage)
        self.stopper = StopOnSignal()
        self.evaluator = PeriodicEval(hp.get("eval_freq", 250_000), self.live_eval, self.history,
                                      request.stop_at_success, request.on_eval)  # fmt: skip
        callbacks = [
            self.stopper,
            RewardTermLogger(),
            self.evaluator,
            Checkpoints(hp.get("checkpoint_freq", 500_000), self.save),
            ProgressBar(self.end, disable=not request.progress),
        ]
        t0 = time.perf_counter()
        self.stopper.install()
        try:
            while model.num_timesteps < hp["n_timesteps"]:  # n_timesteps 0: the pretrained policy as it is
                model.learn(total_timesteps=self.stage["until"] - model.num_timesteps, callback=callbacks,
                            reset_num_timesteps=False, tb_log_name=self.algo)  # fmt: skip
                if (
                    self.stopper.received is not None
                    or self.evaluator.reached
                    or model.num_timesteps >= hp["n_timesteps"]
                ):
                    break
                self._next_stage()
        finally:
            self.stopper.uninstall()
            self.wall = time.perf_counter() - t0

    def _next_stage(self) -> None:
        """The next curriculum stage: the same policy and normalisation statistics, new env options."""
        model = self.model
        self.stage = stage_at(self.hp, model.num_timesteps)
        normalisation = normalisation_state(self.venv)
        self.venv.close()
        self.venv = make_train_env(self.task, self.hp, stage=self.stage, seed=self.config["seed"] + model.num_timesteps,
                                   normalisation=normalisation)  # fmt: skip
        model.set_env(self.venv)
        _set_anchor(model, self.venv, self.hp)  # its teacher on the new stage's simulator
        _set_learning_rate(model, self.stage)
        print(f"curriculum: from step {model.num_timesteps}, training with "
              f"{env_kwargs_of({'hyperparams': self.stage})}, realism {self.stage.get('realism') or 'none'}",
              file=sys.stderr)  # fmt: skip

    # -------------------------------------------------------------------------------- finish

    def finish(self) -> Path:
        """Record the session; save ``model.zip`` and its 100-episode evaluation (``eval.json``),
        or, after a signal, a checkpoint and :class:`Interrupted`."""
        model, run_dir = self.model, self.run_dir
        _write_history(run_dir, self.history)
        _log_time(run_dir, steps=model.num_timesteps - self.done_steps, seconds=self.wall)
        if self.stopper.received is not None:
            path = self.save(f"{model.num_timesteps}")
            raise Interrupted(path, model.num_timesteps, self.stopper.received)
        save_model(model, run_dir / "model.zip", model_meta(self.config, model, venv=self.venv, run_dir=run_dir))
        self.save(f"{model.num_timesteps}")
        final = Pilot.load(run_dir / "model.zip")
        report = evaluate(self.task, final, 100, EVAL_SEED, env_kwargs_of(self.config)).to_dict()
        report.update(
            {
                "num_timesteps": int(model.num_timesteps),
                "train_seconds_this_session": self.wall,
                "stopped_at_success": self.evaluator.reached,
                "model": "model.zip",
            }
        )
        _write_atomic(run_dir / "eval.json", json.dumps(report, indent=1))
        self.venv.close()
        return run_dir


def env_kwargs_of(config: dict[str, Any]) -> dict[str, Any]:
    """The env options a run trains (and is evaluated) with."""
    hp = config["hyperparams"]
    return {"reward_variant": hp.get("reward_variant", "default"), **hp.get("env_kwargs", {})}


def use_fused_adam(model: PPO, algo: str = "ppo") -> None:
    """Step the algorithm's Adam optimizers with PyTorch's fused kernel: the same update, in one
    pass over all parameters instead of a dozen small operations per tensor (the hover's update
    about a tenth faster: docs/benchmarks.md). Set on the optimizers, not in ``policy_kwargs``, so
    that zips saved without it load and resume as they are."""
    for path in algorithm(algo).optimizers:
        optimizer = attribute(model, path)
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


def _set_anchor(model: PPO, venv, hp: dict[str, Any]) -> None:
    """The profile's ``anchor``: its teacher, on the run's simulator, and its weight (the teacher
    is not saved with the model, so a resumed run makes it again)."""
    if "anchor" in hp:
        spec = check_anchor(hp["anchor"])
        model.anchor = (make_teacher(spec["teacher"], base_env(venv).sim, **spec["teacher_kwargs"]), spec["weight"])


def _start_at_hover(model: PPO, sim) -> None:
    """Set the policy's mean layer bias so that its first mean action is the nominal vehicle's
    hover: four motors at weight / 4, or a collective of the weight with zero rates. Through the
    rate loop the box's middle is half of four motors' maximum, on the 5-inch racer 3.1 times its
    weight. (Tried there, it did not shorten the ideal stage: docs/notebook/vehicles.md.)"""
    hover = sim.params.hover_thrust_n
    if sim.action_mode == "thrust":
        action = np.full(4, hover)
    elif sim.action_mode == "ctbr":
        action = np.array([4.0 * hover, 0.0, 0.0, 0.0])
    else:
        raise ConfigError(f"initial_action 'hover' takes action_mode thrust or ctbr, not {sim.action_mode!r}")
    mean = np.clip(action_to_normalised(action, sim.action_low, sim.action_high), -0.999, 0.999)
    net = model.policy.action_net
    bounded = isinstance(net, torch.nn.Sequential)  # BoundedMeanPolicy's Linear then tanh
    layer = net[0] if bounded else net
    with torch.no_grad():
        layer.bias.copy_(torch.as_tensor(np.arctanh(mean) if bounded else mean, dtype=layer.bias.dtype))


def _pretrain(model: PPO, venv, *, spec: Any, seed: int, run_dir: Path, save=None) -> None:
    """Behaviour cloning from the profile's teacher (agilequad.training.pretrain), stage by stage
    when ``spec`` is a list; the summary goes to ``pretrain.json`` in the run folder, rewritten
    after each stage (a list of the stages' summaries when there are several), and ``save()``
    writes a checkpoint after each stage. Stages ``pretrain.json`` already lists are not flown
    again (a resumed run continues with the next one)."""
    specs, path = pretrain_stages(spec), run_dir / "pretrain.json"
    summaries: list[dict[str, Any]] = []
    if isinstance(spec, list) and path.exists():
        summaries = json.loads(path.read_text())
    for k in range(len(summaries), len(specs)):
        summary = behaviour_clone(model, venv, specs[k], seed + 1000 * k)
        summaries.append(summary)
        _write_atomic(path, json.dumps(summaries if isinstance(spec, list) else summary, indent=1))
        if save is not None:
            save()
        rounds = summary["rounds"]
        first = rounds[0]["flown_by"] == "teacher"
        dagger = "".join(
            f"; DAgger round {i}: the policy"
            + (f" with the teacher's {r['teacher_share']:.0%} of steps" if r["teacher_share"] > 0 else "")
            + f" {r['success_rate']:.0%}"
            for i, r in enumerate(rounds[1:] if first else rounds, 1 if first else 0)
        )
        flights = (f"{summary['teacher_success_rate']:.0%} of its {summary['teacher_episodes']} episodes succeeded"
                   if first else "labelling the policy's flights from the first round")  # fmt: skip
        where = f" (stage {k + 1} of {len(specs)})" if len(specs) > 1 else ""
        print(f"pretrain{where}: {summary['env_steps']:,} env-steps (teacher {summary['teacher']!r}: "
              f"{flights}{dagger}), "
              f"cloned in {summary['fit_seconds']:.0f} s: action MSE {summary['action_mse']:.4f}", file=sys.stderr)  # fmt: skip


class _PretrainStopped(KeyboardInterrupt):
    """A signal during a pretrain stage (a KeyboardInterrupt, so that nothing on the way catches it)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


def _stop_pretrain(signum, frame) -> None:
    raise _PretrainStopped(signum)


def _pretrain_left(hp: dict[str, Any], run_dir: Path, done: int) -> bool:
    """Whether a run resumed at ``done`` env-steps still has pretrain stages to fly."""
    if done > 0 or not isinstance(hp.get("pretrain"), list):
        return False
    path = run_dir / "pretrain.json"
    return len(json.loads(path.read_text())) < len(hp["pretrain"]) if path.exists() else True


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


def _gains_dial(meta: dict[str, Any], stage: dict[str, Any]) -> bool:
    """True when a run with the speed-safety dial starts from a pilot (its metadata ``meta``) without it."""
    return "aggressiveness" in stage["env_kwargs"] and "aggressiveness" not in meta.get("env_kwargs", {})


def input_map(meta: dict[str, Any], sim, *, gains_dial: bool = False) -> np.ndarray | None:
    """Where each entry of the observation of ``sim`` (a run's batch) is in the observation of the
    pilot whose metadata is ``meta``, -1 for an entry that pilot did not have; None when they are
    the same. Four widenings keep the pilot's flight: the dial appended (``gains_dial``), more
    ``observation_history`` (the earlier observations the pilot lacks come after those it has),
    ``observation_filters`` where the pilot had none (their moving averages come after the
    earlier observations) and the airframe features where the pilot had none (before its dial),
    in the observation's order (docs/conventions.md). Otherwise also None, and the weights load
    as they are or not at all."""
    task_dim = sim.task.obs_dim
    kw = meta.get("env_kwargs", {})
    had = int(kw.get("observation_history", 0) or 0)
    had_filters = tuple(float(t) for t in kw.get("observation_filters") or ())
    extra = task_dim * (sim.observation_history - had)
    filters = sim._features_start - sim._past_end if not had_filters else 0  # the moving averages it lacks
    features = N_AIRFRAME_FEATURES if sim.airframe_observation and not kw.get("airframe_observation") else 0
    if (
        extra < 0
        or (had_filters and had_filters != sim.observation_filters)
        or not (extra or filters or features or gains_dial)
    ):
        return None
    end = sim._past_start + task_dim * had  # the end of the pilot's earlier observations
    own = int(meta["obs_dim"])
    dial = own - int(kw.get("aggressiveness") is not None)  # where the pilot's dial entry is (its last), if it has one
    inputs = np.concatenate([
        np.arange(end), np.full(extra + filters, -1), np.arange(end, dial), np.full(features, -1), np.arange(dial, own),
        np.full(int(gains_dial), -1),
    ])  # fmt: skip
    return inputs if len(inputs) == sim.obs_dim else None


def widened_statistics(normalisation: dict, inputs: np.ndarray, sim, gains_dial: bool = False) -> dict:
    """The pilot's observation statistics for the widened observation of :func:`input_map`: an
    entry it lacks starts with the statistics of the same quantity now (an earlier observation's
    or a moving average's entry of the task's observation those of the task's observation, at the
    vector's start; a moving average's command those of the newest command after it); an airframe
    feature with mean 0 and variance 1 (each is of order 1: docs/conventions.md); the dial
    (``gains_dial``: the last entry) with those of U(0, 1)."""
    if "obs_rms" not in normalisation:
        return normalisation
    rms = normalisation["obs_rms"]
    at = np.arange(len(inputs))
    filtered = (at >= sim._past_end) & (at < sim._features_start)
    now = np.where(filtered, (at - sim._past_end) % (sim.task.obs_dim + 4), (at - sim._past_start) % sim.task.obs_dim)
    same = np.where(inputs < 0, now, inputs)
    mean, var = np.asarray(rms["mean"])[same], np.asarray(rms["var"])[same]
    if sim.airframe_observation:
        feature = (inputs < 0) & (at >= sim._features_start) & (at < sim._features_start + N_AIRFRAME_FEATURES)
        mean[feature], var[feature] = 0.0, 1.0
    if gains_dial:
        mean[-1], var[-1] = DIAL_STATISTICS
    return {**normalisation, "obs_rms": {**rms, "mean": mean.tolist(), "var": var.tolist()}}


def _load_weights(model: PPO, path: Path, inputs: np.ndarray | None = None) -> None:
    """The source's policy weights; with ``inputs`` (:func:`input_map`), its first layers take
    each entry's weights from where the source had it and a zero weight on an entry it lacked, so
    that the run starts flying as the source."""
    import torch

    archive = open_archive(path)
    tensors = dict(archive.tensors["policy"])
    if inputs is not None:
        index = torch.as_tensor(np.maximum(inputs, 0))
        keep = torch.as_tensor(inputs >= 0)
        for name in FIRST_LAYERS:
            if name in tensors:
                tensors[name] = tensors[name][:, index] * keep.to(tensors[name].dtype)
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


def _log_time(run_dir: Path, *, steps: int, seconds: float) -> None:
    path = run_dir / "timing.json"
    sessions = json.loads(path.read_text()) if path.exists() else []
    sessions.append(
        {"env_steps": int(steps), "wall_seconds": round(seconds, 2), "steps_per_second": steps / max(seconds, 1e-9)}
    )
    _write_atomic(path, json.dumps(sessions, indent=1))
