"""Matplotlib figures of one flown episode and of a run's learning curves.

The figures of an episode are the ones its task declares (``task.presentation.plots``) plus the
motor thrusts; nothing here knows a task by name. Figures are ``matplotlib.figure.Figure``
objects saved straight to files, so importing this module leaves pyplot's backend alone.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml
from matplotlib.figure import Figure
from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # noqa: F401  (registers the 3d projection)

from agilequad.dynamics.params import MOTOR_NAMES
from agilequad.tasks.presentation import Episode, GateShape, MarkerShape, PathPlot, TimePlot, ZoneShape

__all__ = [
    "Episode",
    "plot_episode",
    "plot_robustness",
    "plot_training",
    "plot_versus_optimal",
    "read_scalars",
    "read_wall_times",
]


def _save(fig: Figure, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return path


def plot_thrusts(ep: Episode, path: Path) -> Path:
    p = ep.params
    fig = Figure(figsize=(8, 3.6))
    ax = fig.subplots()
    t = ep.time[1:]
    for k, name in enumerate(MOTOR_NAMES):
        ax.step(t, ep.thrusts[:, k], where="pre", label=f"F_{name}", lw=1.3)
    ax.axhline(0.0, color="k", ls="--", lw=0.8)
    ax.axhline(p.max_thrust_n, color="k", ls="--", lw=0.8, label=f"limits [0, {p.max_thrust_n:.2f}] N")
    ax.axhline(p.hover_thrust_n, color="grey", ls=":", lw=0.8, label="hover thrust")
    ax.set(xlabel="time [s]", ylabel="thrust [N]", title=f"{ep.task.name}: motor thrusts")
    ax.legend(ncol=3, fontsize=8, loc="upper right")
    return _save(fig, path)


def _references(ax, refs, colour="k") -> None:
    for i, ref in enumerate(refs):
        if ref.value is not None:
            ax.axhline(ref.value, color=colour, ls="--", lw=1, label=ref.label)
        else:
            ax.axhspan(ref.low, ref.high, color=("green", "grey", "tab:blue")[i % 3], alpha=0.12, label=ref.label)


def _draw_lines(ax, ep: Episode, lines, colours) -> None:
    for line, colour in zip(lines, colours):
        values = line.values(ep)
        if line.step:
            ax.step(ep.time, values, where="post", label=line.label, color=colour)
        else:
            ax.plot(ep.time, values, label=line.label, color=colour)


def time_plot(ep: Episode, spec: TimePlot, path: Path) -> Path:
    fig = Figure(figsize=(8, 3.6))
    ax = fig.subplots()
    palette = [f"C{i}" for i in range(10)]
    _draw_lines(ax, ep, spec.lines, palette)
    refs = spec.references(ep) if callable(spec.references) else spec.references
    _references(ax, refs)
    ax.set(xlabel="time [s]", ylabel=spec.ylabel, title=spec.title)
    handles, labels = ax.get_legend_handles_labels()
    if spec.right:
        ax2 = ax.twinx()
        colours = palette[len(spec.lines) :]
        _draw_lines(ax2, ep, spec.right, colours)
        _references(ax2, spec.right_references, colour=colours[0])
        ax2.set_ylabel(spec.right_ylabel)
        more = ax2.get_legend_handles_labels()
        handles, labels = handles + more[0], labels + more[1]
    ax.legend(handles, labels, fontsize=8)
    return _save(fig, path)


def _gate_outline(g: GateShape):
    lat = np.array([-g.normal[1], g.normal[0], 0.0])
    c, up = np.array(g.centre), np.array([0.0, 0.0, 1.0])
    return [c + a * lat * g.half_width + b * up * g.half_height for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1))]


def _path_3d(ep: Episode, spec: PathPlot, shapes, path: Path) -> Path:
    s = ep.states
    fig = Figure(figsize=(7, 7))
    ax = fig.add_subplot(projection="3d")
    ax.plot(s[:, 0], s[:, 1], s[:, 2], color="tab:blue", label="path")
    ax.scatter(*s[0, :3], color="tab:blue", label="start")
    ax.scatter(*s[-1, :3], color="tab:red", label="end")
    points = [s[:, :3]]
    labelled: set[str] = set()

    def once(label: str) -> str | None:
        if label in labelled:
            return None
        labelled.add(label)
        return label

    theta = np.linspace(0, 2 * np.pi, 60)
    for shape in shapes:
        if isinstance(shape, GateShape):
            corners = _gate_outline(shape)
            loop = np.array([*corners, corners[0]])
            ax.plot(loop[:, 0], loop[:, 1], loop[:, 2], color="green", lw=1.5, label=once("gate openings"))
            points.append(loop)
        elif isinstance(shape, ZoneShape):
            cx, cy, cz = shape.centre
            for z, style in ((cz - shape.half_height, "-"), (cz + shape.half_height, "--")):
                ring = np.c_[cx + shape.radius * np.cos(theta), cy + shape.radius * np.sin(theta), np.full(60, z)]
                ax.plot(ring[:, 0], ring[:, 1], ring[:, 2], color="green", ls=style, lw=1.2,
                        label=once(f"{shape.label}: bottom and top rings"))  # fmt: skip
                points.append(ring)
        elif isinstance(shape, MarkerShape):
            ax.scatter(*shape.position, color="tab:purple", marker="x", s=50, label=once(shape.label))
            points.append(np.array([shape.position]))
    cloud = np.vstack(points)
    lo, hi = cloud.min(axis=0), cloud.max(axis=0)
    centre, half = (lo + hi) / 2, max(float((hi - lo).max()) / 2, 0.5) * 1.05
    ax.set(xlim=(centre[0] - half, centre[0] + half), ylim=(centre[1] - half, centre[1] + half),
           zlim=(max(0.0, centre[2] - half), max(0.0, centre[2] - half) + 2 * half))  # fmt: skip
    ax.set_box_aspect((1, 1, 1))  # equal axes: the same metre in every direction
    ax.set(xlabel="x [m]", ylabel="y [m]", zlabel="z [m]", title=spec.title)
    ax.legend(fontsize=8, loc="upper left")
    return _save(fig, path)


def _path_top(ep: Episode, spec: PathPlot, shapes, path: Path) -> Path:
    """Top view with equal axes; a course longer in y than in x is turned a quarter (y to the
    right, x down, still a true top view) so that it fills a wide figure instead of a thin strip."""
    s = ep.states
    pts = np.vstack([s[:, :2], *[np.array([sh.centre[:2]]) for sh in shapes if hasattr(sh, "centre")]])
    span = np.ptp(pts, axis=0) + 2.0
    turned = span[1] > span[0]
    h, v = (1, 0) if turned else (0, 1)  # world axes on the horizontal and vertical of the figure
    ratio = span[v] / span[h]
    fig = Figure(figsize=(11, float(np.clip(11 * ratio + 1.5, 3.5, 9))))
    ax = fig.subplots()
    ax.plot(s[:, h], s[:, v], label="path", color="tab:blue")
    ax.scatter(s[0, h], s[0, v], color="tab:blue", s=20, label="start", zorder=3)
    first_gate = True
    for shape in shapes:
        if isinstance(shape, GateShape):
            c = np.array(shape.centre)
            lat = np.array([-shape.normal[1], shape.normal[0], 0.0])
            a, b = c - lat * shape.half_width, c + lat * shape.half_width
            ax.plot([a[h], b[h]], [a[v], b[v]], color="green", lw=2.5, label="gate opening" if first_gate else None)
            for sgn in (1, -1):
                p, q = c + sgn * lat * shape.half_width, c + sgn * lat * (shape.half_width + shape.frame)
                ax.plot(
                    [p[h], q[h]], [p[v], q[v]], color="k", lw=4, label="gate frame" if first_gate and sgn == 1 else None
                )
            ax.annotate(f"gate {shape.label}", (c[h], c[v]), xytext=(6, 6), textcoords="offset points", fontsize=9)
            first_gate = False
        elif isinstance(shape, ZoneShape):
            t = np.linspace(0, 2 * np.pi, 60)
            ring = np.c_[shape.centre[0] + shape.radius * np.cos(t), shape.centre[1] + shape.radius * np.sin(t)]
            ax.plot(ring[:, h], ring[:, v], color="green", label=shape.label)
        elif isinstance(shape, MarkerShape):
            ax.scatter(shape.position[h], shape.position[v], color="tab:purple", marker="x", label=shape.label)
    names = "xy"
    ax.set(xlabel=f"{names[h]} [m]", ylabel=f"{names[v]} [m]", title=spec.title + (" (x down)" if turned else ""),
           aspect="equal")  # fmt: skip
    if turned:
        ax.invert_yaxis()  # y right, x down: the top view turned a quarter, not mirrored
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    return _save(fig, path)


def plot_versus_optimal(ep: Episode, optimal: dict[str, np.ndarray], path: Path, pilot_time_s=None) -> Path:
    """The pilot's flight beside the time-optimal one (``t``, ``states``, ``thrusts`` of an
    ``optimal.npz``): the path (top view, or side view for a flight that stays near one vertical
    line), altitude, speed and collective thrust against time."""
    t_opt, s_opt, u_opt = optimal["t"], optimal["states"], optimal["thrusts"]
    s, t = ep.states, ep.time
    fig = Figure(figsize=(11, 7.5))
    (path_ax, alt_ax), (speed_ax, thrust_ax) = fig.subplots(2, 2)
    horizontal = np.ptp(np.vstack([s[:, :2], s_opt[:, :2]]), axis=0).max() > 3.0
    h, v = (0, 1) if horizontal else (1, 2)
    names = "xyz"
    for states, style, label in ((s, "-", "pilot"), (s_opt, "--", "time-optimal")):
        path_ax.plot(states[:, h], states[:, v], style, label=label)
    path_ax.set(xlabel=f"{names[h]} [m]", ylabel=f"{names[v]} [m]", aspect="equal",
                title=f"{ep.task.name}: path ({'top' if horizontal else 'side'} view)")  # fmt: skip
    for ax, values, values_opt, ylabel in (
        (alt_ax, s[:, 2], s_opt[:, 2], "altitude z [m]"),
        (speed_ax, np.linalg.norm(s[:, 3:6], axis=1), np.linalg.norm(s_opt[:, 3:6], axis=1), "speed [m/s]"),
    ):
        ax.plot(t, values, label="pilot")
        ax.plot(t_opt, values_opt, "--", label="time-optimal")
        ax.set(xlabel="time [s]", ylabel=ylabel)
    thrust_ax.step(t[1:], ep.thrusts.sum(axis=1), where="pre", label="pilot")
    thrust_ax.step(t_opt[1:], u_opt.sum(axis=1), "--", where="pre", label="time-optimal")
    thrust_ax.axhline(4 * ep.params.max_thrust_n, color="k", ls=":", lw=0.8, label="limit")
    thrust_ax.set(xlabel="time [s]", ylabel="collective thrust [N]")
    end = float(t_opt[-1])
    for ax in (alt_ax, speed_ax, thrust_ax):
        ax.axvline(end, color="k", ls="--", lw=0.8, label=f"optimum {end:.2f} s")
        if pilot_time_s is not None and np.isfinite(pilot_time_s):
            ax.axvline(pilot_time_s, color="tab:blue", ls=":", lw=0.8, label=f"pilot {pilot_time_s:.2f} s")
    for ax in (path_ax, alt_ax, speed_ax, thrust_ax):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    return _save(fig, path)


def plot_episode(ep: Episode, folder: Path) -> list[Path]:
    """The task's declared figures of ``ep`` and its motor thrusts, as PNGs in ``folder``."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    shapes = ep.task.scenery(ep.data)
    paths = []
    for spec in ep.task.presentation.plots:
        path = folder / f"{spec.name}.png"
        if isinstance(spec, TimePlot):
            paths.append(time_plot(ep, spec, path))
        elif spec.view == "top":
            paths.append(_path_top(ep, spec, shapes, path))
        else:
            paths.append(_path_3d(ep, spec, shapes, path))
    paths.append(plot_thrusts(ep, folder / f"{ep.task.name}_thrusts.png"))
    return paths


def _scalar_events(run_dir: Path):
    """(tag, TensorBoard scalar event) of every event file under a run folder."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    files = sorted(Path(run_dir).rglob("events.out.tfevents.*"))
    if not files:
        raise FileNotFoundError(f"no TensorBoard logs under {run_dir}; is it a run folder from `agilequad train`?")
    for f in files:
        acc = EventAccumulator(str(f), size_guidance={"scalars": 0})
        acc.Reload()
        for tag in acc.Tags()["scalars"]:
            for event in acc.Scalars(tag):
                yield tag, event


def read_scalars(run_dir: Path) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """All TensorBoard scalars of a run folder: tag -> (steps, values)."""
    series: dict[str, list[tuple[int, float]]] = {}
    for tag, e in _scalar_events(run_dir):
        series.setdefault(tag, []).append((e.step, e.value))
    out = {}
    for tag, points in series.items():
        points.sort()
        out[tag] = (np.array([p[0] for p in points]), np.array([p[1] for p in points]))
    return out


def read_wall_times(run_dir: Path, tag: str) -> list[tuple[int, float, float]]:
    """One scalar of a run folder with its wall-clock times: sorted (step, wall time s, value)."""
    return sorted((e.step, e.wall_time, e.value) for t, e in _scalar_events(run_dir) if t == tag)


def _curriculum_ends(run_dir: Path) -> list[int]:
    """Env-steps at which the run's curriculum stages end (from its config.yaml)."""
    from agilequad.training.config import stages

    config_file = run_dir / "config.yaml"
    if not config_file.exists():
        return []
    hp = yaml.safe_load(config_file.read_text()).get("hyperparams", {})
    return [stage["until"] for stage in stages(hp)[:-1]] if "n_timesteps" in hp else []


def plot_training(run_dir: Path, path: Path | None = None, title: str | None = None) -> Path:
    run_dir = Path(run_dir)
    scalars = read_scalars(run_dir)
    fig = Figure(figsize=(11, 3.8))
    axes = fig.subplots(1, 2, sharex=True)
    if "rollout/ep_rew_mean" in scalars:
        x, y = scalars["rollout/ep_rew_mean"]
        axes[0].plot(x / 1e6, y, label="training episodes (mean of last 100)")
    if "eval/mean_return" in scalars:
        x, y = scalars["eval/mean_return"]
        axes[0].plot(x / 1e6, y, "o-", ms=3, label="evaluation (deterministic)")
    axes[0].set(xlabel="env-steps [millions]", ylabel="episode return", title="return")
    if "eval/success_rate" in scalars:
        x, y = scalars["eval/success_rate"]
        axes[1].plot(x / 1e6, 100 * y, "o-", ms=3, color="tab:green", label="evaluations during training")
    else:
        axes[1].text(0.5, 0.55, "no evaluation during training\n(the run was shorter than eval_freq)",
                     transform=axes[1].transAxes, ha="center", va="center", fontsize=9, color="grey")  # fmt: skip
    final = run_dir / "eval.json"
    if final.exists():
        import json

        report = json.loads(final.read_text())
        steps = report.get("num_timesteps", 0) / 1e6
        axes[1].plot([steps], [100 * report["success_rate"]], "*", ms=12, color="tab:red",
                     label=f"final evaluation ({report['episodes']} fresh episodes)")  # fmt: skip
        axes[0].plot([steps], [report["mean_return"]], "*", ms=12, color="tab:red", label="final evaluation")
    axes[1].axhline(95, color="k", ls="--", lw=0.8, label="95 % target")
    for i, until in enumerate(_curriculum_ends(run_dir)):
        for ax in axes:
            ax.axvline(until / 1e6, color="tab:gray", ls=":", lw=1.0, label="curriculum stage ends" if i == 0 else None)
    axes[1].set(xlabel="env-steps [millions]", ylabel="success [%]", title="evaluation success rate", ylim=(-2, 102))
    for ax in axes:
        ax.legend(fontsize=8)
    fig.suptitle(title or run_dir.name)
    return _save(fig, Path(path) if path else run_dir / "learning_curves.png")


def plot_robustness(rows: list[dict], path: Path, title: str) -> Path:
    """Bar chart of success per condition with 95 % intervals; ``rows`` as in the robustness JSON
    (``label``, ``success_rate``, ``success_ci95``); a second set of rows may be compared with
    ``rows[i]["compare"]`` (the same keys)."""
    labels = [r["label"] for r in rows][::-1]
    fig = Figure(figsize=(9, 0.45 * len(rows) + 1.4))
    ax = fig.subplots()
    y = np.arange(len(rows))
    rates = np.array([100 * r["success_rate"] for r in rows][::-1])
    lo = np.array([100 * r["success_ci95"][0] for r in rows][::-1])
    hi = np.array([100 * r["success_ci95"][1] for r in rows][::-1])
    ax.barh(y, rates, xerr=[rates - lo, hi - rates], color="tab:blue", capsize=3, label="success (95 % CI)")
    for yi, rate in zip(y, rates):
        inside = rate > 80  # on the bar, in white, clear of the interval's whisker
        ax.text(rate - 12 if inside else rate + 3, yi + 0.25, f"{rate:.0f} %", va="center", fontsize=8,
                color="white" if inside else "black")  # fmt: skip
    ax.axvline(90, color="k", ls="--", lw=0.8, label="90 % bar (perturbed)")
    ax.set_yticks(y, labels, fontsize=8)
    ax.set(xlim=(0, 100), xlabel="success [%]", title=title)
    ax.legend(fontsize=8, loc="lower right")
    return _save(fig, Path(path))
