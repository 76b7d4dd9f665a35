"""Fly the ``airframe-hover`` teacher (agilequad.training.teachers) on the judged airframes.

    python scripts/fly_teacher.py [--realism realistic] [--set attitude=0.5 --set heading=start]

The hover's 100 evaluation episodes (seeds from EVAL_SEED) per airframe: the three presets, the
five held-out airframes and drawn ones (``any``), at 100 Hz in action mode ``command`` with the
error integral, as the generalist flies. Prints one success rate per airframe; ``--set`` changes
one of the teacher's settings (a YAML value).
"""

from __future__ import annotations

import argparse

import yaml

from agilequad.dynamics.vehicles import HELD_OUT, VEHICLES
from agilequad.evaluation import EVAL_SEED, evaluate
from agilequad.training.teachers import make_teacher

ENV = {"action_mode": "command", "control_rate_hz": 100, "error_integral": True}


class TeacherPilot:
    """The teacher as `evaluate` flies a controller: made for each batch it resets."""

    name, dial, clips, action_mode, env_kwargs = "airframe-hover", None, True, "command", ENV

    def __init__(self, settings: dict) -> None:
        self.settings = settings

    def bind(self, sim):
        return make_teacher("airframe-hover", sim, **self.settings)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--realism", default=None, help="a realism preset, e.g. realistic (default: nominal)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="a teacher setting")
    parser.add_argument("--episodes", type=int, default=100)
    args = parser.parse_args()
    settings = {}
    for item in args.set:
        key, sep, value = item.partition("=")
        if not sep:
            parser.error(f"--set wants KEY=VALUE, got {item!r}")
        settings[key] = yaml.safe_load(value)
    pilot = TeacherPilot(settings)
    for name in (*VEHICLES, *HELD_OUT, "any"):
        result = evaluate("hover", pilot, args.episodes, EVAL_SEED, {**ENV, "vehicle": name, "realism": args.realism})
        print(f"{name:22s} {100 * result.success_rate:5.1f} %", flush=True)


if __name__ == "__main__":
    main()
