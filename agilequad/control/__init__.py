"""Classical controllers that fly the tasks as pilots do (docs/baselines.md): ``cascade`` (the
PX4/Crazyflie cascade), ``geometric`` (Lee, Leok and McClamroch's SE(3) tracking controller) and
``mpc`` (a nonlinear model-predictive controller with the full model)."""

from __future__ import annotations

from pathlib import Path

from agilequad.control.base import Controller, ControllerError, ControllerPilot
from agilequad.control.cascade import Cascade
from agilequad.control.geometric import Geometric
from agilequad.control.mpc import MPC

CONTROLLERS: dict[str, type[Controller]] = {c.name: c for c in (Cascade, Geometric, MPC)}


def controller_pilot(name: str, task: str, gains: str | Path | None = None) -> ControllerPilot:
    """The controller ``name`` as a pilot of ``task`` (``gains``: a YAML/JSON file of gains)."""
    if name not in CONTROLLERS:
        raise ControllerError(f"unknown controller {name!r}; choose one of {', '.join(CONTROLLERS)}")
    return ControllerPilot(CONTROLLERS[name], task, gains)


__all__ = ["CONTROLLERS", "Controller", "ControllerError", "ControllerPilot", "controller_pilot"]
