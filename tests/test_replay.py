"""The interactive replay: one self-contained HTML file, checked in a real headless browser."""

import json
import re
import shutil
import subprocess

import numpy as np
import pytest

from tests.helpers import run_cli

BROWSERS = ("chromium", "chromium-browser", "google-chrome")
BROWSER = next((b for b in BROWSERS if shutil.which(b)), None)
needs_browser = pytest.mark.skipif(BROWSER is None, reason="no Chromium on this machine (apt-get install chromium)")


@pytest.fixture(scope="module")
def page(tmp_path_factory):
    """A replay comparing two slalom episodes and one of the flip (different pilots, one page each)."""
    folder = tmp_path_factory.mktemp("replay")
    run_cli("replay", "slalom", "--pilot", "slalom", "--episodes", 2, "--out", folder / "slalom.html", check=True)
    return folder / "slalom.html"


def _data(path):
    text = path.read_text()
    return json.loads(re.search(r"const DATA = (.*);\n", text).group(1).replace("<\\/", "</"))


def test_the_page_is_self_contained_and_holds_every_episode(page):
    text = page.read_text()
    assert not re.search(r"""(src|href)\s*=\s*["']?(https?:)?//""", text)  # nothing fetched from a network
    assert "import " not in text.split("<script>", 1)[1]  # no modules to load either
    data = _data(page)
    assert [e["label"] for e in data["episodes"]] == ["slalom seed 1000000", "slalom seed 1000001"]
    ep = data["episodes"][0]
    n = len(ep["time"])
    assert np.shape(ep["position"]) == (n, 3) and np.shape(ep["quaternion"]) == (n, 4)
    assert np.shape(ep["thrusts"]) == (n - 1, 4)
    assert [s["kind"] for s in ep["scenery"]] == ["gate"] * 5 and ep["success"]
    assert any(c["title"] == "slalom: gates over time" for c in ep["charts"])


def test_replay_refuses_bad_output_in_one_line(tmp_path):
    proc = run_cli("replay", "dive", "--out", tmp_path / "x.htm")
    assert (
        proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1 and "unsupported file type" in proc.stderr
    )


def _browse(args, url, tmp_path):
    cmd = [BROWSER, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars", "--window-size=1300,950",
           "--virtual-time-budget=3000", f"--user-data-dir={tmp_path / 'profile'}", *args, url]  # fmt: skip
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120)


@needs_browser
def test_the_page_loads_without_errors_and_draws(page, tmp_path):
    dom = _browse(["--dump-dom"], page.as_uri() + "#t=3", tmp_path).stdout
    body = re.search(r"<body[^>]*>", dom).group(0)
    assert 'data-status="drawn"' in body and 'data-time="3.000"' in body, body
    assert "data-errors" not in body, body  # no exception and no console.error while loading and drawing
    end = float(_data(page)["episodes"][0]["time"][-1])
    moved = re.search(r"<body[^>]*>", _browse(["--dump-dom"], page.as_uri() + "#slider=500", tmp_path).stdout).group(0)
    assert f'data-time="{0.5 * end:.3f}"' in moved, moved  # the slider's input event moved the clock


@needs_browser
def test_a_screenshot_is_not_blank_and_changes_with_the_slider(page, tmp_path):
    import matplotlib.image as mpimg

    shots = []
    for k, position in enumerate((30, 800)):  # the slider moved by an input event, as a user's drag
        out = tmp_path / f"shot{k}.png"
        _browse([f"--screenshot={out}"], page.as_uri() + f"#slider={position}", tmp_path)
        shots.append(mpimg.imread(out)[..., :3])
    scene = [s[100:690, 10:770] for s in shots]  # the 3D view
    for s in scene:
        assert s.std() > 0.02 and len(np.unique(s.reshape(-1, 3), axis=0)) > 50  # drawn, not one colour
    assert np.abs(scene[0] - scene[1]).mean() > 1e-3  # the drones moved


@needs_browser
def test_the_browser_check_catches_a_broken_page(page, tmp_path):
    # The same page with an episode that lacks its plots: the script throws, and the test sees it.
    from agilequad.figures.replay import replay_html

    data = _data(page)
    broken = [{k: v for k, v in data["episodes"][0].items() if k != "charts"}]
    (tmp_path / "broken.html").write_text(replay_html("broken", broken))
    body = re.search(r"<body[^>]*>", _browse(["--dump-dom"], (tmp_path / "broken.html").as_uri(), tmp_path).stdout)
    assert "data-errors" in body.group(0) and 'data-status="drawn"' not in body.group(0)
