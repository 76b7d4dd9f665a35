"""Stills and small GIFs of the bundled pilots for the README (docs/img/).

python scripts/make_readme_images.py
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image

from agilequad.envs import make_batch
from agilequad.evaluation import EVAL_SEED, Pilot, evaluate
from agilequad.pilots import pilot_path
from agilequad.tasks.presentation import Episode
from agilequad.visualisation.video import episode_frames, write_video

OUT = Path(__file__).resolve().parents[1] / "docs" / "img"
STILL_AT = {"flip": 0.33, "dive": 0.45, "slalom": 0.3}  # fraction of the episode shown in the still


def main() -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    stills = []
    for task in ("flip", "dive", "slalom"):
        pilot = Pilot.load(pilot_path(task))
        _, traj = evaluate(task, pilot, 1, EVAL_SEED, pilot.env_kwargs, record=True)
        ep = Episode(make_batch(task, 1, **pilot.env_kwargs).task, traj)
        frames = list(episode_frames(ep, 0.05, 320, 240))
        stills.append(frames[int(STILL_AT[task] * (len(frames) - 1))])
        step = max(1, len(frames) // 80)  # at most ~80 frames per GIF
        write_video(frames[::step], OUT / f"{task}.gif", 20 / step)
        print(f"{task}: {len(frames)} frames")
    Image.fromarray(np.concatenate(stills, axis=1)).save(OUT / "manoeuvres.png", optimize=True)


if __name__ == "__main__":
    main()
