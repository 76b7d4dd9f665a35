"""pybullet scene for drawing episodes: ground, the drone, gates, target zone and a trail.

pybullet only draws here; the project's own simulator is the physics. Headless rendering uses
``pybullet.DIRECT`` with the TinyRenderer; ``gui=True`` opens the pybullet GUI if a display exists.
"""

from __future__ import annotations

import os

import numpy as np

from agilequad.tasks.base import Task

TRAIL_EVERY = 2  # add a trail marker every this many frames
TRAIL_MAX = 300


class NoDisplayError(RuntimeError):
    pass


def import_pybullet():
    """Import pybullet without the build-time banner it prints to stderr."""
    import ctypes
    import sys

    if "pybullet" in sys.modules:
        return sys.modules["pybullet"]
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
    """Draws one drone of ``task`` with a chase camera; ``draw(state, thrusts)`` returns an RGB frame."""

    def __init__(self, task: Task, width: int = 480, height: int = 360, gui: bool = False) -> None:
        import pybullet_data

        pb = import_pybullet()

        self.pb = pb
        self.task = task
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
        from agilequad.visualisation.urdf import write_quadrotor_urdf

        self.drone = pb.loadURDF(str(write_quadrotor_urdf(task.params)), [0, 0, 1], physicsClientId=c)
        self._build_task_scenery()
        self._trail_shape = pb.createVisualShape(
            pb.GEOM_SPHERE, radius=0.03, rgbaColor=[1.0, 0.55, 0.0, 0.9], physicsClientId=c
        )
        self._trail: list[int] = []
        self._frames = 0
        self._last_pos: np.ndarray | None = None

    # -------------------------------------------------------------------------------- scenery

    def _box(self, centre, half_extents, colour) -> int:
        pb, c = self.pb, self.client
        shape = pb.createVisualShape(pb.GEOM_BOX, halfExtents=half_extents, rgbaColor=colour, physicsClientId=c)
        return pb.createMultiBody(baseVisualShapeIndex=shape, basePosition=centre, physicsClientId=c)

    def _build_task_scenery(self) -> None:
        pb, c = self.pb, self.client
        if self.task.name == "slalom":
            for g in self.task.gates:
                cx, cy, cz, nx, ny, hw, hh, fr = g
                lat = np.array([-ny, nx, 0.0])
                yaw = np.arctan2(ny, nx) - np.pi / 2
                orn = pb.getQuaternionFromEuler([0, 0, yaw])
                colour = [0.95, 0.75, 0.1, 1.0]
                centre = np.array([cx, cy, cz])
                bars = [
                    (centre + lat * (hw + fr / 2), [fr / 2, fr / 2, hh + fr]),
                    (centre - lat * (hw + fr / 2), [fr / 2, fr / 2, hh + fr]),
                    (centre + [0, 0, hh + fr / 2], [hw + fr, fr / 2, fr / 2]),
                    (centre - [0, 0, hh + fr / 2], [hw + fr, fr / 2, fr / 2]),
                ]
                for pos, half in bars:
                    shape = pb.createVisualShape(pb.GEOM_BOX, halfExtents=half, rgbaColor=colour, physicsClientId=c)
                    pb.createMultiBody(
                        baseVisualShapeIndex=shape, basePosition=pos.tolist(), baseOrientation=orn, physicsClientId=c
                    )
                # posts down to the ground so the gate's height reads at a glance
                post_h = (cz - hh - fr) / 2
                if post_h > 0:
                    for s in (1, -1):
                        self._box((centre + s * lat * (hw + fr / 2)).tolist()[:2] + [post_h], [0.03, 0.03, post_h],
                                  [0.5, 0.5, 0.5, 1])  # fmt: skip
        elif self.task.name == "dive":
            tx, ty, tz = self.task.target
            zone = pb.createVisualShape(
                pb.GEOM_CYLINDER, radius=1.5, length=1.0, rgbaColor=[0.1, 0.8, 0.2, 0.35], physicsClientId=c
            )
            pb.createMultiBody(baseVisualShapeIndex=zone, basePosition=[tx, ty, tz], physicsClientId=c)
            pad = pb.createVisualShape(
                pb.GEOM_CYLINDER, radius=1.5, length=0.02, rgbaColor=[0.1, 0.6, 0.2, 1.0], physicsClientId=c
            )
            pb.createMultiBody(baseVisualShapeIndex=pad, basePosition=[tx, ty, 0.01], physicsClientId=c)
        elif self.task.name == "flip":
            # a thin marker at the 2 m target altitude
            self._box([0.0, 1.0, 2.0], [0.02, 0.02, 0.02], [0.2, 0.4, 1.0, 1.0])

    # -------------------------------------------------------------------------------- drawing

    def reset_trail(self) -> None:
        for body in self._trail:
            self.pb.removeBody(body, physicsClientId=self.client)
        self._trail.clear()
        self._frames = 0
        self._last_pos = None

    def _camera(self, pos: np.ndarray, vel: np.ndarray):
        pb = self.pb
        if self.task.name == "slalom":
            eye = pos + np.array([0.0, -4.0, 1.8])
            target = pos + np.array([0.0, 2.0, 0.0])
        elif self.task.name == "dive":
            eye = pos + np.array([-1.6, -1.6, 0.9])
            target = pos - np.array([0.0, 0.0, 0.2])
        else:
            eye = pos + np.array([0.0, -1.1, 0.25])  # beside the roll axis: the flip is seen face-on
            target = pos
        view = pb.computeViewMatrix(eye.tolist(), target.tolist(), [0, 0, 1])
        proj = pb.computeProjectionMatrixFOV(60.0, self.width / self.height, 0.05, 200.0)
        return view, proj

    def draw(self, state: np.ndarray, thrusts: np.ndarray | None = None) -> np.ndarray:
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
        view, proj = self._camera(pos, np.asarray(state[3:6]))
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
