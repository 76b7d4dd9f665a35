"""Videos of flown episodes: pybullet frames at real time (1/dt fps) with a small overlay."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

from agilequad.dynamics.params import MOTOR_NAMES
from agilequad.scene import SceneRenderer
from agilequad.tasks.presentation import Episode, GateShape, MarkerShape, ZoneShape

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


def _minimap_items(ep: Episode, view: str):
    """The path (T+1, 2) and scenery as 2D drawing items in the minimap's plane, metres."""
    axes = (0, 1) if view == "top" else (0, 2)
    path = ep.states[:, axes]
    items = []  # ("line", (x0, y0, x1, y1)) | ("ellipse"/"rect", (x0, y0, x1, y1)) | ("dot", (x, y))
    for shape in ep.task.scenery(ep.data):
        if isinstance(shape, GateShape):
            c, (nx, ny) = np.asarray(shape.centre), shape.normal
            if view == "top":
                lx, ly = -ny * shape.half_width, nx * shape.half_width
                items.append(("line", (c[0] - lx, c[1] - ly, c[0] + lx, c[1] + ly)))
            else:
                items.append(("line", (c[0], c[2] - shape.half_height, c[0], c[2] + shape.half_height)))
        elif isinstance(shape, ZoneShape):
            c, r, hh = shape.centre, shape.radius, shape.half_height
            box = (
                (c[0] - r, c[1] - r, c[0] + r, c[1] + r)
                if view == "top"
                else (c[0] - r, c[2] - hh, c[0] + r, c[2] + hh)
            )
            items.append(("ellipse" if view == "top" else "rect", box))
        elif isinstance(shape, MarkerShape):
            items.append(("dot", tuple(np.asarray(shape.position)[list(axes)])))
    return path, items


def minimap(frame: np.ndarray, ep: Episode, k: int, view: str) -> np.ndarray:
    """A wide view in the top-right corner: the whole scenery, the path so far and the drone, to
    scale (equal axes) with a scale bar, so that a close chase camera keeps the overview."""
    path, items = _minimap_items(ep, view)
    pts = [path] + [np.reshape(v, (-1, 2)) for _, v in items]
    lo, hi = np.min([p.min(axis=0) for p in pts], axis=0) - 1.0, np.max([p.max(axis=0) for p in pts], axis=0) + 1.0
    if view == "side":
        lo[1] = min(lo[1], 0.0)
    img = Image.fromarray(frame)
    box_w, box_h = int(img.width * 0.3), int(img.height * 0.42)
    scale = min((box_w - 12) / (hi[0] - lo[0]), (box_h - 24) / (hi[1] - lo[1]))
    x0, y0 = img.width - box_w - 4, 22
    ox = x0 + 6 + (box_w - 12 - scale * (hi[0] - lo[0])) / 2

    def at(x, y):
        return ox + scale * (x - lo[0]), y0 + box_h - 6 - scale * (y - lo[1])

    draw = ImageDraw.Draw(img, "RGBA")
    draw.rectangle([x0, y0, x0 + box_w, y0 + box_h], fill=(255, 255, 255, 200), outline=(60, 60, 60, 255))
    if view == "side":
        draw.line([at(lo[0], 0.0), at(hi[0], 0.0)], fill=(120, 120, 120, 255), width=1)
    for kind, v in items:
        if kind == "line":
            draw.line([at(v[0], v[1]), at(v[2], v[3])], fill=(200, 140, 0, 255), width=3)
        elif kind == "dot":
            x, y = at(*v)
            draw.ellipse([x - 2, y - 2, x + 2, y + 2], fill=(40, 70, 220, 255))
        else:
            (ax, ay), (bx, by) = at(v[0], v[1]), at(v[2], v[3])
            shape = [min(ax, bx), min(ay, by), max(ax, bx), max(ay, by)]
            (draw.ellipse if kind == "ellipse" else draw.rectangle)(
                shape, fill=(40, 170, 70, 90), outline=(30, 130, 50, 255)
            )
    flown = [at(x, y) for x, y in path[: k + 1]]
    if len(flown) > 1:
        draw.line(flown, fill=(230, 110, 0, 255), width=2)
    x, y = flown[-1]
    draw.ellipse([x - 3, y - 3, x + 3, y + 3], fill=(220, 30, 30, 255))
    bar = 10.0 if (hi - lo).max() > 25 else 5.0 if (hi - lo).max() > 8 else 1.0
    bx, by = x0 + 6, y0 + 4
    draw.line([(bx, by + 8), (bx + scale * bar, by + 8)], fill=(0, 0, 0, 255), width=2)
    draw.text(
        (bx + scale * bar + 4, by + 1), f"{bar:.0f} m  {'top' if view == 'top' else 'side'} view", fill=(0, 0, 0, 255)
    )
    return np.asarray(img)


def episode_frames(
    ep: Episode, dt: float, width: int = 480, height: int = 360, with_overlay: bool = True
) -> Iterator[np.ndarray]:
    renderer = SceneRenderer(ep.task, ep.params, width, height)
    try:
        renderer.start_episode(ep.data)
        view = ep.task.presentation.camera.minimap
        for k in range(len(ep.states)):
            frame = renderer.draw(ep.states[k])
            if with_overlay:
                frame = overlay(frame, ep, k, dt)
                if view is not None:
                    frame = minimap(frame, ep, k, view)
            yield frame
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
