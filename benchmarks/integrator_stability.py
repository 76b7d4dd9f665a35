"""Where RK4 at the control rate stops being trustworthy: torque-free spins of growing body rate.

    python benchmarks/integrator_stability.py

A drone spinning at |ω| about the generic axis (1, 2, 3)/|(1, 2, 3)| with no thrust, for 2 s, is
integrated by the package's RK4 at one substep (h = 0.05 s) and by DOP853 (rtol 1e-10). The table
gives |ω| h, the worst relative error in ω, the worst attitude error, and the drift of rotational
energy, so docs/benchmarks.md can state the stable range next to the accuracy figure.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

from agilequad.dynamics import VehicleParams, state_derivative, step

P = VehicleParams()
DT = 0.05
SECONDS = 2.0
RATES = (5.0, 10.0, 20.0, 35.0, 50.0, 75.0, 100.0, 150.0, 200.0)


def attitude_error_deg(q, r) -> float:
    return float(np.degrees(2 * np.arccos(min(1.0, abs(float(np.dot(q, r)))))))


def energy(x) -> float:
    return 0.5 * float(np.sum(P.inertia * x[10:13] ** 2))


def row(rate: float) -> tuple[float, float, float, float]:
    x0 = np.zeros(13)
    x0[2], x0[6] = 100.0, 1.0
    axis = np.array([1.0, 2.0, 3.0]) / np.sqrt(14.0)
    x0[10:13] = rate * axis
    x, ref = x0[None].copy(), x0.copy()
    zero = np.zeros(4)
    worst_w, worst_q = 0.0, 0.0
    for _ in range(round(SECONDS / DT)):
        x = step(x, zero, P, DT)
        sol = solve_ivp(
            lambda t, s: state_derivative(s, zero, P), (0, DT), ref, method="DOP853", rtol=1e-10, atol=1e-12
        )
        ref = sol.y[:, -1]
        ref[6:10] /= np.linalg.norm(ref[6:10])
        if not np.isfinite(x).all():
            return rate * DT, math.inf, math.inf, math.inf
        worst_w = max(worst_w, float(np.linalg.norm(x[0, 10:13] - ref[10:13]) / rate))
        worst_q = max(worst_q, attitude_error_deg(x[0, 6:10], ref[6:10]))
    return rate * DT, worst_w, worst_q, abs(energy(x[0]) / energy(x0) - 1.0)


LOG = Path(__file__).resolve().parents[1] / "docs" / "integrator_stability.json"


def main(write: bool) -> None:
    rows = []
    for rate in RATES:
        wh, ew, eq, de = row(rate)
        diverged = not math.isfinite(ew)  # stored as null
        rows.append({"rate_radps": rate, "omega_h": wh, "rel_error_omega": None if diverged else ew,
                     "attitude_error_deg": None if diverged else eq, "energy_drift": None if diverged else de})  # fmt: skip
        print(rows[-1], flush=True)
    if write:  # scripts/doc_figures.py writes the table into docs/reliability.md
        LOG.write_text(json.dumps({"dt_s": DT, "seconds": SECONDS, "rows": rows}, indent=1) + "\n")
        print(f"wrote {LOG}")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument(
        "--no-write", action="store_true", help="print only; do not update docs/integrator_stability.json"
    )
    main(not parser.parse_args().no_write)
