"""What the flip pilot is up against: the time-optimal flip on the vehicles it was trained on.

    python benchmarks/flip_limits.py [--no-write]

Solves (agilequad.evaluation.optimal) the flip to level at rest at 360° on the nominal vehicle
with commands free in time, then held over the pilot's 50 ms control period
(``held_flip_time``), then with motors lagging by the ``realistic`` spread's slowest rise (40 ms;
the program lags rising and falling alike), then on the weakest vehicle of that spread (mass
+20 %, inertia +40 %, motor gain 0.85: thrust-to-weight 2.1). The command latency (up to 25 ms)
is not in the program: it delays the whole manoeuvre. Writes the table into docs/agility.md.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import write_table  # noqa: E402

from agilequad.dynamics.params import VehicleParams  # noqa: E402
from agilequad.envs.realism import PRESETS  # noqa: E402
from agilequad.evaluation import optimal  # noqa: E402

AGILITY = Path(__file__).resolve().parents[1] / "docs" / "agility.md"
PERIOD_S = 0.05


def weakest_vehicle() -> VehicleParams:
    """The heaviest, most inert, weakest-motored vehicle of the ``realistic`` spread."""
    spread = PRESETS["realistic"]
    nominal = VehicleParams()
    mass, inertia, gain = spread.mass_scale[1], spread.inertia_scale[1], spread.motor_gain[0]
    return VehicleParams(
        mass_kg=nominal.mass_kg * mass,
        ixx=nominal.ixx * inertia,
        iyy=nominal.iyy * inertia,
        izz=nominal.izz * inertia,
        max_thrust_factor=nominal.max_thrust_factor * gain / mass,
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--no-write", action="store_true")
    args = parser.parse_args()
    lag = PRESETS["realistic"].motor_tau_up_s[1]
    weak = weakest_vehicle()
    cases = [
        ("nominal vehicle, thrusts free in time", lambda: optimal.solve_flip()),
        ("nominal, thrusts held over 50 ms (20 Hz)", lambda: optimal.held_flip_time(PERIOD_S)),
        (f"nominal, 20 Hz, motors lagging {lag * 1000:.0f} ms",
         lambda: optimal.held_flip_time(PERIOD_S, motor_tau_s=lag)),
        (f"weakest trained vehicle (T/W {weak.max_thrust_factor:.2f}), free in time",
         lambda: optimal.solve_flip(weak)),
        (f"weakest trained vehicle, 20 Hz, motors lagging {lag * 1000:.0f} ms",
         lambda: optimal.held_flip_time(PERIOD_S, weak, motor_tau_s=lag, first_steps=12)),
    ]  # fmt: skip
    rows = ["| flip, level at rest at 360° | minimum time | 360° reached at | solver |", "| --- | --- | --- | --- |"]
    for what, solve in cases:
        s = solve()
        rows.append(f"| {what} | {s.time_s:.3f} s | {s.details['turn_360_s']:.3f} s | {s.status} |")
        print(rows[-1], flush=True)
    if not args.no_write:
        write_table("flip-limits", rows, "flip_limits.py", "the table holds no timings", pages=(AGILITY,))


if __name__ == "__main__":
    main()
