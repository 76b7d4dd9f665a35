"""The pybullet scene behind ``render_mode`` and the videos: below the envs, above the tasks."""

from agilequad.scene.renderer import NoDisplayError, SceneRenderer, import_pybullet
from agilequad.scene.urdf import quadrotor_urdf

__all__ = ["NoDisplayError", "SceneRenderer", "import_pybullet", "quadrotor_urdf"]
