"""RAPTOR (and a pilot of ours) on every airframe: position hold, the same starts, 100 Hz.

    python benchmarks/raptor.py [--pilot NAME|ZIP] [--episodes 100] [--no-write]

Flies the RAPTOR foundation policy (PyPI foundation-policy, agilequad.evaluation.raptor), and
beside it a pilot of ours (``--pilot NAME|ZIP``, e.g. a generalist), on the hover task of
docs/conventions.md, at 100 Hz,
on the three presets and the five held-out airframes of docs/vehicles.md. Each flies the same
episodes: seeds 1,000,000 onwards, the hover's starts (1 m from the setpoint, 1 m/s, 30° tilt,
1 rad/s), on the nominal airframe and under ``realistic``. Per row:

- success: the hover criterion (within 0.1 m and 0.2 m/s, tilt < 10°, for the last 2 s);
- the time the drone first came within 0.1 m of the setpoint, median over the episodes that did;
- the RMS position error over the last 2 s, median over the episodes that flew the full 5 s;
- the peak tilt over the episode, median over the same.

Writes docs/raptor.json and the table of docs/vehicles.md.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import write_table  # noqa: E402

from agilequad.dynamics.vehicles import HELD_OUT, VEHICLES  # noqa: E402
from agilequad.evaluation import EVAL_SEED, evaluate, load_pilot  # noqa: E402
from agilequad.evaluation.raptor import RaptorPilot, policy_version  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "vehicles.md"
OUT = ROOT / "docs" / "raptor.json"
CONDITIONS = ("nominal", "realistic")


def flight_figures(result, traj, dt: float) -> dict[str, float]:
    """The precision figures of one batch of hover flights (see the module docstring)."""
    states, lengths = traj["states"], traj["lengths"]
    setpoint = traj["episode_data"]["setpoint"]
    distance = np.linalg.norm(states[:, :, 0:3] - setpoint[None], axis=2)  # (T+1, N)
    x, y = states[:, :, 7], states[:, :, 8]
    tilt = np.degrees(np.arccos(np.clip(1.0 - 2.0 * (x * x + y * y), -1.0, 1.0)))  # body z from world z
    steps = states.shape[0] - 1
    full = lengths == steps
    hold = round(2.0 / dt)
    reached, rms, peak = [], [], []
    for i in range(states.shape[1]):
        flown = distance[: lengths[i] + 1, i]
        inside = np.flatnonzero(flown < 0.1)
        if inside.size:
            reached.append(inside[0] * dt)
        if full[i]:
            rms.append(float(np.sqrt(np.mean(flown[-hold:] ** 2))))
            peak.append(float(tilt[: lengths[i] + 1, i].max()))

    def median(values):
        return float(np.median(values)) if values else float("nan")

    return {
        "success_rate": result.success_rate,
        "success_ci95": list(result.success_ci95),
        "time_to_0_1_m_s": median(reached),
        "reached_0_1_m": len(reached) / len(lengths),
        "rms_last_2_s_m": median(rms),
        "peak_tilt_deg": median(peak),
        "full_flights": int(full.sum()),
    }


def fly(pilot, vehicle: str, condition: str, episodes: int, env_kwargs: dict) -> dict[str, float]:
    kwargs = {**env_kwargs, "vehicle": vehicle, **({"realism": condition} if condition != "nominal" else {})}
    result, traj = evaluate("hover", pilot, episodes, EVAL_SEED, kwargs, record=True)
    return flight_figures(result, traj, float(traj["time"][1]))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pilot", help="our pilot beside it: a bundled name or a model zip (default: RAPTOR alone)")
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--no-write", action="store_true")
    args = parser.parse_args()
    raptor = RaptorPilot()
    fliers = [("RAPTOR", raptor, dict(raptor.env_kwargs))]
    if args.pilot is not None:
        ours = load_pilot(args.pilot)
        fliers.append((f"ours ({args.pilot})", ours, {k: v for k, v in ours.env_kwargs.items() if k != "vehicle"}))
    rows = []
    for vehicle in (*VEHICLES, *HELD_OUT):
        for condition in CONDITIONS:
            for label, pilot, kwargs in fliers:
                figures = fly(pilot, vehicle, condition, args.episodes, kwargs)
                rows.append({"vehicle": vehicle, "condition": condition, "pilot": label, **figures})
                print(f"{vehicle:22s} {condition:9s} {label:24s} success {100 * figures['success_rate']:5.1f} %  "
                      f"to 0.1 m {figures['time_to_0_1_m_s']:.2f} s  RMS {100 * figures['rms_last_2_s_m']:.1f} cm  "
                      f"peak tilt {figures['peak_tilt_deg']:.0f}°", flush=True)  # fmt: skip
    if args.no_write:
        return
    OUT.write_text(json.dumps({"policy": policy_version(), "pilot": args.pilot, "episodes": args.episodes,
                               "seed": EVAL_SEED, "rows": rows}, indent=1) + "\n")  # fmt: skip
    lines = [
        "| airframe | condition | pilot | success | first within 0.1 m, s | RMS error, last 2 s, cm | peak tilt, ° |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in rows:
        lo, hi = r["success_ci95"]
        lines.append(
            f"| {r['vehicle']} | {r['condition']} | {r['pilot']} | {100 * r['success_rate']:.0f} % "
            f"[{100 * lo:.0f}-{100 * hi:.0f}] | {r['time_to_0_1_m_s']:.2f} | {100 * r['rms_last_2_s_m']:.1f} | "
            f"{r['peak_tilt_deg']:.0f} |"
        )
    write_table(
        "raptor", lines, "raptor.py" + (f" --pilot {args.pilot}" if args.pilot else ""),
        f"{policy_version()}; {args.episodes} episodes per row from seed {EVAL_SEED:,}"
        + (f"; our pilot `{args.pilot}`" if args.pilot else "; RAPTOR alone"),
        pages=(PAGE,),
    )  # fmt: skip


if __name__ == "__main__":
    main()
