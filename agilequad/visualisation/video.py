"""Videos of flown episodes: pybullet frames at real time (1/dt fps) with a small overlay."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

from agilequad.dynamics.params import MOTOR_NAMES
from agilequad.rendering import SceneRenderer
from agilequad.tasks.presentation import Episode

VIDEO_SUFFIXES = (".mp4", ".gif")


def overlay(frame: np.ndarray, ep: Episode, k: int, dt: float) -> np.ndarray:
    """Time and the task's progress text on top; the four thrusts (bars) bottom left."""
    img = Image.fromarray(frame)
    draw = ImageDraw.Draw(img, "RGBA")
    draw.rectangle([0, 0, img.width, 18], fill=(0, 0, 0, 140))
    text = ep.task.presentation.overlay(ep, k)
    draw.text((6, 3), f"{ep.task.name}  t = {k * dt:5.2f} s   {text}", fill=(255, 255, 255, 255))
    # Frame k shows the state after k steps; the thrusts are those that led there (at k = 0, the first ones).
    f = ep.thrusts[min(max(k - 1, 0), len(ep.thrusts) - 1)] if len(ep.thrusts) else np.zeros(4)
    top, height, width = img.height - 52, 40, 10
    draw.rectangle([2, top - 14, 4 * (width + 4) + 6, img.height - 2], fill=(0, 0, 0, 110))
    for j, name in enumerate(MOTOR_NAMES):
        x0 = 6 + j * (width + 4)
        level = int(height * f[j] / ep.params.max_thrust_n)
        draw.rectangle([x0, top, x0 + width, top + height], outline=(255, 255, 255, 200))
        draw.rectangle([x0, top + height - level, x0 + width, top + height], fill=(255, 170, 0, 230))
        draw.text((x0 - 1, top - 13), name, fill=(255, 255, 255, 255))
    return np.asarray(img)


def episode_frames(
    ep: Episode, dt: float, width: int = 480, height: int = 360, with_overlay: bool = True
) -> Iterator[np.ndarray]:
    renderer = SceneRenderer(ep.task, ep.params, width, height)
    try:
        renderer.start_episode(ep.data)
        for k in range(len(ep.states)):
            frame = renderer.draw(ep.states[k])
            yield overlay(frame, ep, k, dt) if with_overlay else frame
    finally:
        renderer.close()


def check_video_path(path: Path) -> None:
    """Refuse an output file type we do not write (before any work is done)."""
    if Path(path).suffix.lower() not in VIDEO_SUFFIXES:
        raise ValueError(f"unsupported video type {Path(path).suffix!r} for {path}; use .mp4 or .gif")


def write_video(frames, path: Path, fps: float) -> Path:
    """Write frames to ``path`` (.mp4 through imageio's ffmpeg plugin, or .gif)."""
    import imageio.v2 as imageio

    path = Path(path)
    check_video_path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.suffix.lower() == ".gif":
        images = [Image.fromarray(f) for f in frames]
        images[0].save(path, save_all=True, append_images=images[1:], duration=round(1000 / fps), loop=0)
        return path
    with imageio.get_writer(path, fps=fps, codec="libx264", quality=7, macro_block_size=8) as writer:
        for f in frames:
            writer.append_data(f)
    return path
