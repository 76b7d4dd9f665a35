"""The figure-eight at 1 and 2 m/s: RMS and largest position error of the bundled track pilot and
the classical controllers, the numbers to set beside learning-to-fly's and crazyflow's tracking
results.

    python benchmarks/track_figure8.py [--episodes 100] [--model ZIP] [--no-write]

Each method flies the track task with ``trajectory="figure8"`` and the speed fixed (1.5 m wide,
10 s), on the nominal vehicle and under ``realistic``, the evaluation seeds (1,000,000+). Writes
docs/track_figure8.json; scripts/doc_figures.py puts the table into docs/track.md.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import git_rev, machine  # noqa: E402

from agilequad.control import CONTROLLERS, controller_pilot  # noqa: E402
from agilequad.evaluation import evaluate  # noqa: E402
from agilequad.evaluation.leaderboard import FEWER  # noqa: E402
from agilequad.evaluation.pilot import load_pilot  # noqa: E402

LOG = Path(__file__).resolve().parents[1] / "docs" / "track_figure8.json"
SPEEDS = (1.0, 2.0)


def flights(method: str, pilot, env_kwargs: dict, episodes: int) -> list[dict]:
    rows = []
    for speed in SPEEDS:
        for realism in ("none", "realistic"):
            kw = {
                **env_kwargs,
                "trajectory": "figure8",
                "speed_mps": speed,
                "speed_spread_mps": 0.0,
                "realism": realism,
            }
            r = evaluate("track", pilot, episodes, env_kwargs=kw)
            rows.append({"method": method, "episodes": episodes, "speed_mps": speed, "realism": realism, "success": r.success_rate,
                         "rms_error_m": r.metrics["rms_error_m"], "max_error_m": r.metrics["max_error_m"]})  # fmt: skip
            print(rows[-1], flush=True)
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--model", help="a track model zip (default: the bundled track pilot)")
    parser.add_argument("--no-write", action="store_true", help="print only")
    args = parser.parse_args()
    pilot = load_pilot(args.model or "track")
    options = {k: v for k, v in pilot.env_kwargs.items() if k not in ("speed_mps", "speed_spread_mps")}
    rows = flights("pilot `track`", pilot, options, args.episodes)
    for name in CONTROLLERS:
        controller = controller_pilot(name, "track")
        episodes = min(args.episodes, FEWER.get(name, args.episodes))  # the MPC's: a program per drone and step
        rows += flights(f"controller `{name}`", controller, controller.env_kwargs, episodes)
    record = {"rows": rows, "episodes": args.episodes, "date": time.strftime("%Y-%m-%d"), "machine": machine(),
              "commit": git_rev(), "command": "python benchmarks/track_figure8.py"}  # fmt: skip
    if not args.no_write:
        LOG.write_text(json.dumps(record, indent=1) + "\n")
        print(f"wrote {LOG}")


if __name__ == "__main__":
    main()
