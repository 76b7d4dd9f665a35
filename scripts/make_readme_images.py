"""Stills and small GIFs of the bundled pilots for the README (docs/img/), the slalom replay page
(docs/replay/slalom.html) and a screenshot of it (with Chromium, if installed).

python scripts/make_readme_images.py
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np
from PIL import Image

from agilequad.envs import make_batch
from agilequad.evaluation import EVAL_SEED, Pilot, evaluate
from agilequad.figures.replay import episode_record, write_replay
from agilequad.figures.video import episode_frames, write_video
from agilequad.pilots import pilot_path
from agilequad.tasks.presentation import Episode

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
        step = max(1, len(frames) // 45)  # at most ~45 frames per GIF: the README stays light
        write_video(frames[::step], OUT / f"{task}.gif", 20 / step)
        print(f"{task}: {len(frames)} frames")
    Image.fromarray(np.concatenate(stills, axis=1)).save(OUT / "manoeuvres.png", optimize=True)
    replay = write_replay(OUT.parent / "replay" / "slalom.html", "agilequad replay: slalom, two episodes",
                          [episode_record(f"slalom seed {s}", *_flown("slalom", s)) for s in (EVAL_SEED, EVAL_SEED + 1)])  # fmt: skip
    browser = shutil.which("chromium")
    if browser:
        with tempfile.TemporaryDirectory() as profile:
            subprocess.run([browser, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
                            "--window-size=1300,950", "--virtual-time-budget=3000", f"--user-data-dir={profile}",
                            f"--screenshot={OUT / 'replay.png'}", replay.as_uri() + "#t=7"],
                           check=True, capture_output=True)  # fmt: skip
        Image.open(OUT / "replay.png").convert("RGB").resize((975, 712)).save(OUT / "replay.png", optimize=True)


def _flown(task: str, seed: int):
    pilot = Pilot.load(pilot_path(task))
    result, traj = evaluate(task, pilot, 1, seed, pilot.env_kwargs, record=True)
    ep = Episode(make_batch(task, 1, **pilot.env_kwargs).task, traj)
    key, fmt = ep.task.presentation.key_metric
    return ep, bool(result.successes), fmt.format(result.metrics[key])


if __name__ == "__main__":
    argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter).parse_args()
    main()
