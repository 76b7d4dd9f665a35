"""pybullet scene for drawing episodes: ground, the drone, the task's scenery and a trail.

pybullet only draws here; the project's own simulator is the physics. Headless rendering uses
``pybullet.DIRECT`` with the TinyRenderer; ``gui=True`` opens the pybullet GUI if a display
exists. What to draw and where the camera looks come from the task's declarations
(``task.scenery`` and ``task.presentation.camera``); no task is known here by name.
"""

from __future__ import annotations

import os

import numpy as np

from agilequad.dynamics.params import VehicleParams
from agilequad.scene.urdf import load_quadrotor
from agilequad.tasks.base import Task
from agilequad.tasks.presentation import GateShape, MarkerShape, Shape, ZoneShape

TRAIL_EVERY = 2  # add a trail marker every this many frames
TRAIL_MAX = 300
GATE_COLOUR = [0.95, 0.75, 0.1, 1.0]
POST_COLOUR = [0.5, 0.5, 0.5, 1.0]
ZONE_COLOUR = [0.1, 0.8, 0.2, 1.0]
PAD_COLOUR = [0.1, 0.6, 0.2, 1.0]
MARKER_COLOUR = [0.2, 0.4, 1.0, 1.0]


class NoDisplayError(RuntimeError):
    pass


def import_pybullet(quiet: bool = True):
    """Import pybullet without the build-time banner it prints (a line nobody asked for).

    A quiet import points file descriptor 2 at /dev/null for the moment of the import (the
    banner is written from C, past Python's ``sys.stderr``); ``quiet=False`` imports it plainly.
    """
    import sys

    if "pybullet" in sys.modules or not quiet:
        import pybullet

        return pybullet
    import ctypes

    sys.stderr.flush()
    saved, devnull = os.dup(2), os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 2)
    try:
        import pybullet

        ctypes.CDLL(None).fflush(None)  # push any buffered C-level output into /dev/null
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(devnull)
    return pybullet


class SceneRenderer:
    """Draws one drone flying ``task`` with the task's chase camera.

    ``start_episode(data)`` lays out the scenery of one episode (its course, target, ...);
    ``draw(state)`` returns an RGB frame.
    """

    def __init__(
        self, task: Task, params: VehicleParams | None = None, width: int = 480, height: int = 360, gui: bool = False
    ) -> None:
        import pybullet_data

        pb = import_pybullet()
        self.pb = pb
        self.task = task
        self.camera = task.presentation.camera
        self.width, self.height = width, height
        if gui:
            if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
                raise NoDisplayError(
                    "render_mode='human' needs a display (none found: DISPLAY is not set); "
                    "use render_mode='rgb_array' or `agilequad video` instead"
                )
            self.client = pb.connect(pb.GUI)
        else:
            self.client = pb.connect(pb.DIRECT)
        self.gui = gui
        c = self.client
        pb.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=c)
        pb.loadURDF("plane.urdf", physicsClientId=c)
        self.drone = load_quadrotor(pb, c, params)
        self._trail_shape = pb.createVisualShape(
            pb.GEOM_SPHERE, radius=0.03, rgbaColor=[1.0, 0.55, 0.0, 0.9], physicsClientId=c
        )
        self._scenery: list[int] = []
        self._trail: list[int] = []
        self._frames = 0
        self._last_pos: np.ndarray | None = None

    # -------------------------------------------------------------------------------- scenery

    def start_episode(self, data: dict[str, np.ndarray]) -> None:
        """Clear the trail and lay out the scenery for an episode with episode data ``data``."""
        pb, c = self.pb, self.client
        for body in self._scenery:
            pb.removeBody(body, physicsClientId=c)
        self._scenery = [body for shape in self.task.scenery(data) for body in self._build(shape)]
        self.reset_trail()

    def _body(self, geom: int, position, orientation=(0, 0, 0, 1), colour=MARKER_COLOUR, **size) -> int:
        pb, c = self.pb, self.client
        shape = pb.createVisualShape(geom, rgbaColor=colour, physicsClientId=c, **size)
        return pb.createMultiBody(
            baseVisualShapeIndex=shape, basePosition=list(position), baseOrientation=list(orientation),
            physicsClientId=c,
        )  # fmt: skip

    def _build(self, shape: Shape) -> list[int]:
        pb = self.pb
        if isinstance(shape, GateShape):
            nx, ny = shape.normal
            lat = np.array([-ny, nx, 0.0])
            orn = pb.getQuaternionFromEuler([0, 0, np.arctan2(ny, nx) - np.pi / 2])
            hw, hh, fr = shape.half_width, shape.half_height, shape.frame
            centre = np.array(shape.centre)
            bars = [
                (centre + lat * (hw + fr / 2), [fr / 2, fr / 2, hh + fr]),
                (centre - lat * (hw + fr / 2), [fr / 2, fr / 2, hh + fr]),
                (centre + [0, 0, hh + fr / 2], [hw + fr, fr / 2, fr / 2]),
                (centre - [0, 0, hh + fr / 2], [hw + fr, fr / 2, fr / 2]),
            ]
            bodies = [self._body(pb.GEOM_BOX, pos, orn, GATE_COLOUR, halfExtents=half) for pos, half in bars]
            post_h = (centre[2] - hh - fr) / 2  # posts down to the ground: the gate's height reads at a glance
            if post_h > 0:
                for s in (1, -1):
                    foot = centre + s * lat * (hw + fr / 2)
                    bodies.append(self._body(pb.GEOM_BOX, [foot[0], foot[1], post_h], colour=POST_COLOUR,
                                             halfExtents=[0.03, 0.03, post_h]))  # fmt: skip
            return bodies
        if isinstance(shape, ZoneShape):
            # A ring on the ground, a small centre pad and thin posts on the rim up to the zone's top:
            # the TinyRenderer draws no transparency, and a solid cylinder (or a full pad seen from a
            # close camera) would hide the drone and the ground for the whole landing.
            x, y, z = shape.centre
            top = z + shape.half_height
            bodies = [self._body(pb.GEOM_CYLINDER, [x, y, 0.01], colour=PAD_COLOUR, radius=0.25, length=0.02)]
            segments = 32
            for k in range(segments):
                a = 2 * np.pi * (k + 0.5) / segments
                orn = pb.getQuaternionFromEuler([0, 0, a + np.pi / 2])
                bodies.append(self._body(pb.GEOM_BOX, [x + shape.radius * np.cos(a), y + shape.radius * np.sin(a), 0.01],
                                         orn, PAD_COLOUR,
                                         halfExtents=[np.pi * shape.radius / segments, 0.05, 0.01]))  # fmt: skip
            for k in range(8):
                a = 2 * np.pi * k / 8
                px, py = x + shape.radius * np.cos(a), y + shape.radius * np.sin(a)
                bodies.append(self._body(pb.GEOM_BOX, [px, py, top / 2], colour=ZONE_COLOUR,
                                         halfExtents=[0.015, 0.015, top / 2]))  # fmt: skip
            return bodies
        if isinstance(shape, MarkerShape):
            return [self._body(pb.GEOM_SPHERE, shape.position, radius=shape.radius)]
        raise TypeError(f"cannot draw {type(shape).__name__}")

    # -------------------------------------------------------------------------------- drawing

    def reset_trail(self) -> None:
        for body in self._trail:
            self.pb.removeBody(body, physicsClientId=self.client)
        self._trail.clear()
        self._frames = 0
        self._last_pos = None

    def _view(self, pos: np.ndarray):
        pb, cam = self.pb, self.camera
        eye = pos + np.asarray(cam.eye_offset)
        target = pos + np.asarray(cam.target_offset)
        view = pb.computeViewMatrix(eye.tolist(), target.tolist(), [0, 0, 1])
        proj = pb.computeProjectionMatrixFOV(cam.fov_deg, self.width / self.height, 0.05, 200.0)
        return view, proj

    def draw(self, state: np.ndarray) -> np.ndarray:
        """RGB frame (height, width, 3) uint8 of the drone in ``state`` (13,)."""
        pb, c = self.pb, self.client
        pos = np.asarray(state[0:3], float)
        w, x, y, z = state[6:10]
        pb.resetBasePositionAndOrientation(self.drone, pos.tolist(), [x, y, z, w], physicsClientId=c)
        # The trail marks where the drone was, one frame behind, so it never hides the drone.
        if self._frames % TRAIL_EVERY == 0 and self._last_pos is not None:
            self._trail.append(
                pb.createMultiBody(
                    baseVisualShapeIndex=self._trail_shape, basePosition=self._last_pos.tolist(), physicsClientId=c
                )
            )
            if len(self._trail) > TRAIL_MAX:
                pb.removeBody(self._trail.pop(0), physicsClientId=c)
        self._frames += 1
        self._last_pos = pos
        view, proj = self._view(pos)
        _, _, rgba, _, _ = pb.getCameraImage(
            self.width, self.height, view, proj, renderer=pb.ER_TINY_RENDERER, shadow=0, physicsClientId=c
        )
        return np.asarray(rgba, dtype=np.uint8).reshape(self.height, self.width, 4)[:, :, :3].copy()

    def hide_drone(self) -> None:
        """Move the drone far away (for tests comparing a frame with and without it)."""
        self.pb.resetBasePositionAndOrientation(self.drone, [0, 0, -100], [0, 0, 0, 1], physicsClientId=self.client)

    def close(self) -> None:
        try:
            self.pb.disconnect(physicsClientId=self.client)
        except Exception:  # already disconnected
            pass
