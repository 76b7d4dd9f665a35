"""Where a dial pilot's time goes, beside the time-optimal flight: docs/agility.md's per-task figures.

    python benchmarks/agility_report.py [--tasks dive flip slalom] [--no-write]

For each bundled dial pilot, one evaluation episode (seed 1,000,000) at aggressiveness 0 and 1 on
the nominal vehicle, and the full-dynamics optimum of the same start: time, peak speed, the share
of the time some motor is at its limit (thrust saturation), the dive's braking (the altitude where
the collective thrust first exceeds hover after the fall), and the slalom's speed at the gates.
Draws docs/img/agility_<task>.png (the flown paths over the optimal one) and, from the dial
pilots' cards, and writes the table into docs/agility.md (the Pareto tables and plots: scripts/pareto_tables.py).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import write_table  # noqa: E402

from agilequad.evaluation import (  # noqa: E402
    EVAL_SEED,
    evaluate,
    load_pilot,
    optimal,  # noqa: E402
)
from agilequad.evaluation.agility import AGILITY_METRIC  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
AGILITY = ROOT / "docs" / "agility.md"
IMG = ROOT / "docs" / "img"


def reference(task: str, pilot, start: np.ndarray, data: dict) -> optimal.Solution:
    if task == "dive":
        return optimal.solve_dive(float(start[2]), start_xy=tuple(start[:2]), inverted=False)  # the ratios' reference
    if task == "flip":
        return optimal.solve_flip()
    n = int(data["n_gates"])
    return optimal.solve_course(data["gates"][:n], np.array(pilot_start(pilot), float))


def pilot_start(pilot):
    from agilequad.envs import make_batch

    return make_batch("slalom", 1, **{k: v for k, v in pilot.env_kwargs.items() if k != "aggressiveness"}).task.start


def flight_figures(task, t, states, thrusts, max_thrust, hover, end_s, gate_steps=()):
    """Time, peak speed, saturated share, braking altitude and gate speeds of one flight up to ``end_s``."""
    k_end = int(np.searchsorted(t, end_s - 1e-9))
    speed = np.linalg.norm(states[:, 3:6], axis=1)
    held = thrusts[:k_end]
    dts = np.diff(t)[:k_end]
    saturated = float(dts[(held >= 0.98 * max_thrust).any(axis=1)].sum() / max(dts.sum(), 1e-9))
    out = {"time": end_s, "peak_speed": float(speed[: k_end + 1].max()), "saturated": saturated}
    if task == "dive":
        falling = np.flatnonzero(held.sum(axis=1) < 4 * hover)
        braking = [k for k in range(1, k_end) if held[k].sum() > 4 * hover and k - 1 in set(falling)]
        out["braking_z"] = float(states[braking[0], 2]) if braking else float("nan")
    if gate_steps:
        out["gate_speeds"] = [float(speed[k]) for k in gate_steps]
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", nargs="+", default=["dive", "flip", "slalom"])
    parser.add_argument("--no-write", action="store_true")
    args = parser.parse_args()
    from matplotlib.figure import Figure

    lines = [
        "| task | flight | time, s | ratio | peak speed, m/s | some motor at its limit | braking starts at | speed at the gates, m/s |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for task in args.tasks:
        pilot = load_pilot(task)
        metric = AGILITY_METRIC[task]
        flights = {}
        for dial in (0.0, 1.0) if pilot.dial else (None,):  # a pilot without the dial flies as it is
            kwargs = pilot.env_kwargs if dial is None else {**pilot.env_kwargs, "aggressiveness": dial}
            result, traj = evaluate(task, pilot, 1, EVAL_SEED, kwargs, record=True)
            n = int(traj["lengths"][0])
            flights[dial] = (result, traj, n)
        _, traj0, _ = next(iter(flights.values()))
        start = traj0["states"][0, 0]
        data = {k: v[0] for k, v in traj0["episode_data"].items()}
        solution = reference(task, pilot, start, data)
        vehicle = optimal.VehicleParams()
        rows = []
        gate_nodes = tuple(solution.phase_ends) if task == "slalom" else ()
        opt = flight_figures(task, solution.t, solution.states, solution.thrusts, vehicle.max_thrust_n,
                             vehicle.hover_thrust_n, solution.time_s, gate_nodes)  # fmt: skip
        rows.append(("time-optimal (full dynamics)", opt, 1.0))
        for dial, (result, traj, n) in flights.items():
            t = traj["time"][: n + 1]
            value = result.metrics.get(metric, float("nan"))
            gates = ()
            if task == "slalom":
                passed = traj["task_states"][: n + 1, 0, list(traj["task_columns"]).index("gates_passed")]
                gates = tuple(int(k) for k in np.flatnonzero(np.diff(passed) > 0) + 1)
            fig = flight_figures(task, t, traj["states"][: n + 1, 0], traj["thrusts"][:n, 0], vehicle.max_thrust_n,
                                 vehicle.hover_thrust_n, value if np.isfinite(value) else t[-1], gates)  # fmt: skip
            label = "pilot (no dial)" if dial is None else f"pilot at aggressiveness {dial:g}"
            rows.append((label + ("" if result.successes else " (failed)"), fig, value / solution.time_s))
        for label, f, ratio in rows:
            braking = f"{f['braking_z']:.1f} m" if "braking_z" in f and np.isfinite(f["braking_z"]) else "-"
            gates = ", ".join(f"{v:.1f}" for v in f.get("gate_speeds", [])) or "-"
            lines.append(f"| {task} | {label} | {f['time']:.2f} | {ratio:.2f}× | {f['peak_speed']:.1f} "
                         f"| {100 * f['saturated']:.0f} % | {braking} | {gates} |")  # fmt: skip
            print(lines[-1], flush=True)
        fig = Figure(figsize=(10, 4.2))
        path_ax, alt_ax = fig.subplots(1, 2)
        h, v = (1, 0) if task == "slalom" else (1, 2)
        path_ax.plot(solution.states[:, h], solution.states[:, v], "k--", label=f"time-optimal {solution.time_s:.2f} s")
        alt_ax.plot(solution.t, solution.states[:, 2], "k--", label="time-optimal")
        for dial, (result, traj, n) in flights.items():
            s = traj["states"][: n + 1, 0]
            value = result.metrics.get(metric, float("nan"))
            label = "pilot" if dial is None else f"aggressiveness {dial:g}"
            path_ax.plot(s[:, h], s[:, v], label=f"{label}: {value:.2f} s")
            alt_ax.plot(traj["time"][: n + 1], s[:, 2], label=label)
        if task == "slalom":
            for g in data["gates"][: int(data["n_gates"])]:
                lat = np.array([-g[4], g[3]])
                a, b = g[:2] - lat * g[5], g[:2] + lat * g[5]
                path_ax.plot([a[1], b[1]], [a[0], b[0]], color="green", lw=2.5)
            path_ax.invert_yaxis()
        names = "xyz"
        path_ax.set(
            xlabel=f"{names[h]} [m]", ylabel=f"{names[v]} [m]", title=f"{task}: flown paths over the optimal one"
        )
        alt_ax.set(xlabel="time [s]", ylabel="altitude z [m]", title=f"{task}: altitude")
        for ax in (path_ax, alt_ax):
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8)
        fig.tight_layout()
        if not args.no_write:
            fig.savefig(IMG / f"agility_{task}.png", dpi=100)
    if not args.no_write:
        write_table("where-the-time-goes", lines, "agility_report.py",
                    "episode seed 1,000,000, nominal vehicle; the table holds no timings", (AGILITY,))  # fmt: skip


if __name__ == "__main__":
    main()
