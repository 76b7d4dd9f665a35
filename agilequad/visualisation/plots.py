"""Matplotlib figures of one flown episode and of a run's learning curves."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import yaml  # noqa: E402
from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # noqa: E402

from agilequad.dynamics.params import MOTOR_NAMES, VehicleParams  # noqa: E402
from agilequad.dynamics.rotations import quaternion_to_euler  # noqa: E402


class Episode:
    """One drone's recorded episode: time (T+1,), states (T+1, 13), thrusts (T, 4), task state."""

    def __init__(self, task, traj: dict, index: int = 0) -> None:
        n = int(traj["lengths"][index])
        self.task = task
        self.time = traj["time"][: n + 1]
        self.states = traj["states"][: n + 1, index]
        self.thrusts = traj["thrusts"][:n, index]
        self.task_state = traj["task_states"][: n + 1, index]
        self.columns = list(traj["task_columns"])

    def column(self, name: str) -> np.ndarray:
        return self.task_state[:, self.columns.index(name)]


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_thrusts(ep: Episode, path: Path, params: VehicleParams | None = None) -> Path:
    p = params or VehicleParams()
    fig, ax = plt.subplots(figsize=(8, 3.6))
    t = ep.time[1:]
    for k, name in enumerate(MOTOR_NAMES):
        ax.step(t, ep.thrusts[:, k], where="pre", label=f"F_{name}", lw=1.3)
    ax.axhline(0.0, color="k", ls="--", lw=0.8)
    ax.axhline(p.max_thrust_n, color="k", ls="--", lw=0.8, label=f"limits [0, {p.max_thrust_n:.2f}] N")
    ax.axhline(p.hover_thrust_n, color="grey", ls=":", lw=0.8, label="hover thrust")
    ax.set(xlabel="time [s]", ylabel="thrust [N]", title=f"{ep.task.name}: motor thrusts")
    ax.legend(ncol=3, fontsize=8, loc="upper right")
    return _save(fig, path)


def plot_flip(ep: Episode, folder: Path) -> list[Path]:
    euler = np.degrees(quaternion_to_euler(ep.states[:, 6:10]))
    roll_cum = np.degrees(ep.column("phi_cum"))
    fig, ax = plt.subplots(figsize=(8, 3.6))
    ax.plot(ep.time, roll_cum, label="roll (cumulative)")
    ax.plot(ep.time, euler[:, 1], label="pitch")
    ax.plot(ep.time, euler[:, 2], label="yaw")
    ax.axhline(360.0, color="k", ls="--", lw=1, label="360° target")
    ax.set(xlabel="time [s]", ylabel="angle [deg]", title="flip: attitude (Z-Y-X angles)")
    ax.legend(fontsize=8)
    angles = _save(fig, folder / "flip_attitude.png")

    fig, ax = plt.subplots(figsize=(8, 3.6))
    ax.plot(ep.time, ep.states[:, 2], label="altitude z")
    ax.axhline(2.0, color="k", ls="--", lw=1, label="2 m target")
    ax.axhspan(1.75, 2.25, color="green", alpha=0.15, label="±0.25 m band")
    ax.axhspan(1.0, 3.0, color="grey", alpha=0.07, label="success band 1-3 m")
    ax.set(xlabel="time [s]", ylabel="altitude [m]", title="flip: altitude")
    ax.legend(fontsize=8)
    return [angles, _save(fig, folder / "flip_altitude.png")]


def _cylinder(ax, centre, radius, half_height, colour):
    theta = np.linspace(0, 2 * np.pi, 40)
    for z in (centre[2] - half_height, centre[2] + half_height):
        ax.plot(centre[0] + radius * np.cos(theta), centre[1] + radius * np.sin(theta), z, color=colour, lw=1)


def plot_dive(ep: Episode, folder: Path) -> list[Path]:
    s, t = ep.states, ep.time
    target = ep.task.target
    fig, ax = plt.subplots(figsize=(8, 3.6))
    ax.plot(t, s[:, 2], label="altitude z")
    ax.axhline(target[2], color="k", ls="--", lw=1, label="target 1 m")
    ax.axhspan(target[2] - 0.5, target[2] + 0.5, color="green", alpha=0.15, label="success zone ±0.5 m")
    ax.set(xlabel="time [s]", ylabel="altitude [m]", title="dive: altitude")
    ax.legend(fontsize=8)
    alt = _save(fig, folder / "dive_altitude.png")

    fig = plt.figure(figsize=(6, 6))
    ax = fig.add_subplot(projection="3d")
    ax.plot(s[:, 0], s[:, 1], s[:, 2], label="path")
    ax.scatter(*s[0, :3], color="tab:blue", label="start")
    ax.scatter(*s[-1, :3], color="tab:red", label="end")
    _cylinder(ax, target, 1.5, 0.5, "green")
    ax.set(xlabel="x [m]", ylabel="y [m]", zlabel="z [m]", title="dive: trajectory and target zone")
    ax.legend(fontsize=8)
    traj = _save(fig, folder / "dive_trajectory.png")

    speed = np.linalg.norm(s[:, 3:6], axis=1)
    tilt = np.degrees(np.arccos(np.clip(1 - 2 * (s[:, 7] ** 2 + s[:, 8] ** 2), -1, 1)))
    fig, ax = plt.subplots(figsize=(8, 3.6))
    ax.plot(t, speed, label="speed [m/s]", color="tab:blue")
    ax.set(xlabel="time [s]", ylabel="speed [m/s]", title="dive: speed and tilt")
    ax2 = ax.twinx()
    ax2.plot(t, tilt, label="tilt [deg]", color="tab:orange")
    ax2.axhline(60, color="tab:orange", ls="--", lw=0.8, label="60° tilt limit")
    ax2.set_ylabel("tilt [deg]")
    lines = ax.get_legend_handles_labels()[0] + ax2.get_legend_handles_labels()[0]
    labels = ax.get_legend_handles_labels()[1] + ax2.get_legend_handles_labels()[1]
    ax.legend(lines, labels, fontsize=8)
    return [alt, traj, _save(fig, folder / "dive_speed_tilt.png")]


def _gate_corners(g):
    cx, cy, cz, nx, ny, hw, hh, fr = g
    lat = np.array([-ny, nx, 0.0])
    c = np.array([cx, cy, cz])
    up = np.array([0.0, 0.0, 1.0])
    return c, lat, up, hw, hh, fr


def plot_slalom(ep: Episode, folder: Path) -> list[Path]:
    s, t = ep.states, ep.time
    gates = ep.task.gates
    fig, ax = plt.subplots(figsize=(5, 8))
    ax.plot(s[:, 0], s[:, 1], label="path", color="tab:blue")
    for k, g in enumerate(gates):
        c, lat, _, hw, _, fr = _gate_corners(g)
        inner = [c - lat * hw, c + lat * hw]
        ax.plot([inner[0][0], inner[1][0]], [inner[0][1], inner[1][1]], color="green", lw=2,
                label="gate opening" if k == 0 else None)  # fmt: skip
        for sgn in (1, -1):
            a, b = c + sgn * lat * hw, c + sgn * lat * (hw + fr)
            ax.plot([a[0], b[0]], [a[1], b[1]], color="k", lw=4, label="frame" if k == 0 and sgn == 1 else None)
        ax.annotate(f"{k + 1}", (c[0] + 1.4, c[1]), fontsize=9)
    ax.set(xlabel="x [m]", ylabel="y (forward) [m]", title="slalom: top-down path", aspect="equal")
    ax.legend(fontsize=8, loc="lower right")
    top = _save(fig, folder / "slalom_topdown.png")

    fig = plt.figure(figsize=(7, 7))
    ax = fig.add_subplot(projection="3d")
    ax.plot(s[:, 0], s[:, 1], s[:, 2], color="tab:blue", label="path")
    for g in gates:
        c, lat, up, hw, hh, _ = _gate_corners(g)
        corners = [c + a * lat * hw + b * up * hh for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
        ax.add_collection3d(Poly3DCollection([corners], facecolor=(0, 0.7, 0, 0.15), edgecolor="k"))
    ax.set(xlabel="x [m]", ylabel="y [m]", zlabel="z [m]", title="slalom: 3D trajectory and gates")
    ax.set_zlim(0, 5)
    ax.legend(fontsize=8)
    three = _save(fig, folder / "slalom_trajectory.png")

    fig, ax = plt.subplots(figsize=(8, 3.2))
    ax.step(t, ep.column("gates_passed"), where="post", label="gates passed")
    ax.step(t, ep.column("gates_missed"), where="post", label="gates missed")
    ax.axhline(len(gates), color="k", ls="--", lw=1, label=f"all {len(gates)} gates")
    ax.set(xlabel="time [s]", ylabel="gates", title="slalom: gates over time", ylim=(-0.2, len(gates) + 0.5))
    ax.legend(fontsize=8)
    return [top, three, _save(fig, folder / "slalom_gates.png")]


TASK_PLOTS = {"flip": plot_flip, "dive": plot_dive, "slalom": plot_slalom}


def plot_episode(ep: Episode, folder: Path) -> list[Path]:
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    paths = TASK_PLOTS[ep.task.name](ep, folder)
    paths.append(plot_thrusts(ep, folder / f"{ep.task.name}_thrusts.png", ep.task.params))
    return paths


def read_scalars(run_dir: Path) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """All TensorBoard scalars of a run folder: tag -> (steps, values)."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    files = sorted(Path(run_dir).rglob("events.out.tfevents.*"))
    if not files:
        raise FileNotFoundError(f"no TensorBoard logs under {run_dir}; is it a run folder from `agilequad train`?")
    series: dict[str, list[tuple[int, float]]] = {}
    for f in files:
        acc = EventAccumulator(str(f), size_guidance={"scalars": 0})
        acc.Reload()
        for tag in acc.Tags()["scalars"]:
            series.setdefault(tag, []).extend((e.step, e.value) for e in acc.Scalars(tag))
    out = {}
    for tag, points in series.items():
        points.sort()
        out[tag] = (np.array([p[0] for p in points]), np.array([p[1] for p in points]))
    return out


def _curriculum_ends(run_dir: Path) -> list[int]:
    """Env-steps at which the run's curriculum stages end (from its config.yaml)."""
    from agilequad.training.config import stages  # training pulls in SB3; only this plot needs it

    config_file = run_dir / "config.yaml"
    if not config_file.exists():
        return []
    hp = yaml.safe_load(config_file.read_text()).get("hyperparams", {})
    return [stage["until"] for stage in stages(hp)[:-1]] if "n_timesteps" in hp else []


def plot_training(run_dir: Path, path: Path | None = None, title: str | None = None) -> Path:
    run_dir = Path(run_dir)
    scalars = read_scalars(run_dir)
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8))
    if "rollout/ep_rew_mean" in scalars:
        x, y = scalars["rollout/ep_rew_mean"]
        axes[0].plot(x / 1e6, y, label="training episodes (mean of last 100)")
    if "eval/mean_return" in scalars:
        x, y = scalars["eval/mean_return"]
        axes[0].plot(x / 1e6, y, "o-", ms=3, label="evaluation (deterministic)")
    axes[0].set(xlabel="env-steps [millions]", ylabel="episode return", title="return")
    if "eval/success_rate" in scalars:
        x, y = scalars["eval/success_rate"]
        axes[1].plot(x / 1e6, 100 * y, "o-", ms=3, color="tab:green")
    axes[1].axhline(95, color="k", ls="--", lw=0.8, label="95 % target")
    for i, until in enumerate(_curriculum_ends(run_dir)):
        for ax in axes:
            ax.axvline(until / 1e6, color="tab:gray", ls=":", lw=1.0, label="curriculum stage ends" if i == 0 else None)
    axes[1].set(xlabel="env-steps [millions]", ylabel="success [%]", title="evaluation success rate", ylim=(-2, 102))
    for ax in axes:
        ax.legend(fontsize=8)
    fig.suptitle(title or run_dir.name)
    return _save(fig, Path(path) if path else run_dir / "learning_curves.png")
