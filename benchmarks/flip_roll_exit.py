"""Where does a flip pilot's roll leave the drone? Height and sink rate at the moment of 360°.

    python benchmarks/flip_roll_exit.py MODEL.zip [MODEL.zip ...]

Flies 100 evaluation episodes of each model with ``recover=True`` and reports, at the step the
cumulative roll first reaches 360°: mean height z, vertical speed v_z, and the stopping altitude
z_stop = z - v_z^2 / (2 g) (where the drone would come to rest braking at 1 g), plus the highest
point before the roll and the lowest point of the episode. A roll that exits low and sinking
cannot be braked inside the 1-3 m band: this is the evidence behind the flip's default reward
(docs/notebook/results.md). Without a model it uses the bundled flip pilot.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from agilequad.evaluation import Pilot, evaluate
from agilequad.pilots import pilot_path
from agilequad.tasks.flip import COLUMNS, FlipOptions, stopping_altitude

EPISODES = 100


def roll_exit(model: Path) -> dict[str, float]:
    pilot = Pilot.load(model, expect_task="flip")
    kwargs = {**pilot.env_kwargs, "recover": True}
    result, traj = evaluate("flip", pilot, EPISODES, env_kwargs=kwargs, record=True)
    states, flipped = traj["states"], traj["task_states"][:, :, COLUMNS.index("flipped")]
    rows = []
    for i, length in enumerate(traj["lengths"]):
        z = states[: length + 1, i, 2]
        hits = np.flatnonzero(flipped[: length + 1, i] == 1.0)
        if hits.size == 0:
            continue
        k = hits[0]
        vz = states[k, i, 5]
        decel = FlipOptions().stop_decel_mps2
        rows.append((z[k], vz, stopping_altitude(z[k], vz, decel), z[:k].max(), z.min()))
    out = {"model": str(model), "success": result.success_rate, "rolled": len(rows) / EPISODES}
    if rows:
        z_exit, vz_exit, z_stop, z_peak, z_min = np.mean(rows, axis=0)
        out.update(z_exit=z_exit, vz_exit=vz_exit, z_stop=z_stop, z_peak_before=z_peak, z_min=z_min)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("models", type=Path, nargs="*")
    args = parser.parse_args()
    print("| model | recovering-flip success | rolled 360° | z at 360° | v_z at 360° | z_stop at 360° "
          "| highest z before | lowest z |")  # fmt: skip
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for model in args.models or [pilot_path("flip")]:
        r = roll_exit(model)
        if "z_exit" not in r:
            print(f"| {r['model']} | {100 * r['success']:.0f} % | 0 % | – | – | – | – | – |")
            continue
        print(f"| {r['model']} | {100 * r['success']:.0f} % | {100 * r['rolled']:.0f} % | {r['z_exit']:.2f} m "
              f"| {r['vz_exit']:+.2f} m/s | {r['z_stop']:.2f} m | {r['z_peak_before']:.2f} m | {r['z_min']:.2f} m |")  # fmt: skip


if __name__ == "__main__":
    main()
