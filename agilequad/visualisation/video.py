"""Videos of flown episodes: pybullet frames at real time (1/dt fps) with a small overlay."""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

from agilequad.visualisation.plots import Episode
from agilequad.visualisation.render import SceneRenderer


def progress_text(ep: Episode, k: int) -> str:
    name = ep.task.name
    if name == "flip":
        text = f"roll {math.degrees(ep.column('phi_cum')[k]):6.0f} / 360 deg"
        if ep.columns and ep.column("recovered")[k] == 1.0:
            text += "  recovered"
        return text
    if name == "dive":
        z = ep.states[k, 2]
        return f"altitude {z:5.1f} m  speed {np.linalg.norm(ep.states[k, 3:6]):4.1f} m/s"
    passed = int(ep.column("gates_passed")[k])
    return f"gates {passed}/{len(ep.task.gates)}  speed {np.linalg.norm(ep.states[k, 3:6]):4.1f} m/s"


def overlay(frame: np.ndarray, ep: Episode, k: int, dt: float) -> np.ndarray:
    img = Image.fromarray(frame)
    draw = ImageDraw.Draw(img, "RGBA")
    draw.rectangle([0, 0, img.width, 18], fill=(0, 0, 0, 140))
    draw.text((6, 3), f"{ep.task.name}  t = {k * dt:5.2f} s   {progress_text(ep, k)}", fill=(255, 255, 255, 255))
    if k > 0:  # thrust bars, bottom left, against the [0, 3 F_hover] range
        f = ep.thrusts[min(k - 1, len(ep.thrusts) - 1)]
        top, height, width = img.height - 52, 40, 10
        draw.rectangle([2, top - 14, 4 * (width + 4) + 6, img.height - 2], fill=(0, 0, 0, 110))
        for j, name in enumerate(("FR", "RL", "FL", "RR")):
            x0 = 6 + j * (width + 4)
            level = int(height * f[j] / ep.task.params.max_thrust_n)
            draw.rectangle([x0, top, x0 + width, top + height], outline=(255, 255, 255, 200))
            draw.rectangle([x0, top + height - level, x0 + width, top + height], fill=(255, 170, 0, 230))
            draw.text((x0 - 1, top - 13), name, fill=(255, 255, 255, 255))
    return np.asarray(img)


def episode_frames(
    ep: Episode, dt: float, width: int = 480, height: int = 360, with_overlay: bool = True
) -> Iterator[np.ndarray]:
    renderer = SceneRenderer(ep.task, width, height)
    try:
        for k in range(len(ep.states)):
            thrusts = ep.thrusts[k - 1] if k > 0 else None
            frame = renderer.draw(ep.states[k], thrusts)
            yield overlay(frame, ep, k, dt) if with_overlay else frame
    finally:
        renderer.close()


def write_video(frames, path: Path, fps: float) -> Path:
    """Write frames to ``path`` (.mp4 through imageio's ffmpeg plugin, or .gif)."""
    import imageio.v2 as imageio

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    suffix = path.suffix.lower()
    if suffix == ".gif":
        images = [Image.fromarray(f) for f in frames]
        images[0].save(path, save_all=True, append_images=images[1:], duration=round(1000 / fps), loop=0)
        return path
    if suffix not in (".mp4", ".mkv", ".webm", ".avi"):
        raise ValueError(f"unsupported video type {suffix!r}; use .mp4 or .gif")
    with imageio.get_writer(path, fps=fps, codec="libx264", quality=7, macro_block_size=8) as writer:
        for f in frames:
            writer.append_data(f)
    return path
