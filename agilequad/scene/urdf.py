"""The project's quadrotor model for drawing: an X frame with four rotors, to scale."""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

from agilequad.dynamics.params import VehicleParams

FRONT_COLOUR = "0.85 0.15 0.1 1"  # front arms and rotors: red
REAR_COLOUR = "0.15 0.15 0.2 1"  # rear: dark grey
BODY_COLOUR = "0.9 0.9 0.9 1"
ROTOR_COLOUR = "0.6 0.8 1.0 0.7"


def quadrotor_urdf(params: VehicleParams | None = None) -> str:
    """URDF text: arms from the centre to rotors at (±L/2, ±L/2), rotors of radius L/3."""
    p = params or VehicleParams()
    h = p.rotor_spacing_m / 2.0
    arm = math.hypot(h, h)
    rotor_r = p.rotor_spacing_m / 3.0
    parts = [
        f'<visual><geometry><box size="{0.6 * h:.4f} {0.6 * h:.4f} 0.025"/></geometry>'
        f'<material name="body"><color rgba="{BODY_COLOUR}"/></material></visual>'
    ]
    for x, y in ((h, h), (h, -h), (-h, -h), (-h, h)):
        colour = FRONT_COLOUR if x > 0 else REAR_COLOUR
        yaw = math.atan2(y, x)
        parts.append(
            f'<visual><origin xyz="{x / 2:.4f} {y / 2:.4f} 0" rpy="0 0 {yaw:.4f}"/>'
            f'<geometry><box size="{arm:.4f} 0.012 0.012"/></geometry>'
            f'<material name="arm{x}{y}"><color rgba="{colour}"/></material></visual>'
        )
        parts.append(
            f'<visual><origin xyz="{x:.4f} {y:.4f} 0.015"/>'
            f'<geometry><cylinder radius="{rotor_r:.4f}" length="0.006"/></geometry>'
            f'<material name="rotor{x}{y}"><color rgba="{colour if x > 0 else ROTOR_COLOUR}"/></material></visual>'
        )
    return (
        '<?xml version="1.0"?>\n<robot name="agilequad_x">\n  <link name="base">\n'
        f'    <inertial><mass value="{p.mass_kg}"/>'
        f'<inertia ixx="{p.ixx}" iyy="{p.iyy}" izz="{p.izz}" ixy="0" ixz="0" iyz="0"/></inertial>\n    '
        + "\n    ".join(parts)
        + "\n  </link>\n</robot>\n"
    )


def load_quadrotor(pb, client: int, params: VehicleParams | None = None) -> int:
    """Load the quadrotor into pybullet ``client``; the URDF lives in a temporary folder that is
    removed once pybullet has read it."""
    with tempfile.TemporaryDirectory(prefix="agilequad-") as folder:
        path = Path(folder) / "quadrotor.urdf"
        path.write_text(quadrotor_urdf(params))
        return pb.loadURDF(str(path), [0, 0, 1], physicsClientId=client)
