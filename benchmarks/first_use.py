"""The first use of the simulator on a machine: compiling numba's kernels, and what a user waits.

    python benchmarks/first_use.py [--before REV] [--no-write]

Each measurement runs in a fresh process with its own empty numba cache (``NUMBA_CACHE_DIR``):

- the set-up's warm-up (what ``make`` runs): every kernel compiled and cached;
- the first ``gym.make("agilequad/Dive-v0", realism="realistic")``, reset and step after it;
- with ``--before REV``, the same first ``gym.make`` on a cold cache at commit REV (a git worktree),
  which compiled only what it needed, in silence.

Writes the table into docs/benchmarks.md.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import git_rev, machine, write_section  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
FIRST_MAKE = (
    "import gymnasium as gym, agilequad\n"
    "env = gym.make('agilequad/Dive-v0', realism='realistic')\n"
    "env.reset(seed=0)\n"
    "env.step(env.action_space.sample())\n"
)
WARM_UP = "from agilequad.cli import main; main(['compile'])"


def timed_run(code: str, cache: Path, cwd: Path) -> tuple[float, str]:
    """Seconds a fresh interpreter takes to run ``code`` with numba's cache in ``cache``, and its stderr."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache), "PYTHONPATH": str(cwd)}
    start = time.perf_counter()
    proc = subprocess.run([sys.executable, "-c", code], cwd=cwd, env=env, capture_output=True, text=True, check=True)
    return time.perf_counter() - start, proc.stderr.strip()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--before", help="also time the first gym.make on a cold cache at this commit")
    parser.add_argument("--no-write", action="store_true")
    args = parser.parse_args()
    rows = ["| what | seconds | printed on stderr |", "| --- | --- | --- |"]
    with tempfile.TemporaryDirectory() as tmp:
        cache = Path(tmp) / "cache"
        seconds, _ = timed_run(WARM_UP, cache, ROOT)
        rows.append(f"| the set-up's warm-up (`make`), cold cache | {seconds:.0f} | - |")
        seconds, err = timed_run(FIRST_MAKE, cache, ROOT)
        rows.append(f"| first `gym.make(\"agilequad/Dive-v0\", realism=\"realistic\")`, reset, step, after it | "
                    f"{seconds:.1f} | {err or 'nothing'} |")  # fmt: skip
        seconds, err = timed_run(FIRST_MAKE, Path(tmp) / "cold", ROOT)
        rows.append(f"| the same on a cold cache, without the set-up's warm-up | {seconds:.0f} | "
                    f"{err.splitlines()[0] if err else 'nothing'} |")  # fmt: skip
        if args.before:
            tree = Path(tmp) / "before"
            subprocess.run(["git", "worktree", "add", "--detach", str(tree), args.before], cwd=ROOT, check=True,
                           capture_output=True)  # fmt: skip
            try:
                seconds, err = timed_run(FIRST_MAKE, Path(tmp) / "cold-before", tree)
                rows.append(f"| the same on a cold cache at commit {args.before} (before) | {seconds:.0f} | "
                            f"{err.splitlines()[0] if err else 'nothing'} |")  # fmt: skip
            finally:
                subprocess.run(["git", "worktree", "remove", "--force", str(tree)], cwd=ROOT, capture_output=True)
    body = "\n".join(
        [
            "## First use: compiling the kernels",
            "",
            "numba compiles the simulator's kernels on first use and caches them on disk. Each row is a fresh",
            "process with its own numba cache. Target: no silent wait over 5 s.",
            "",
            *rows,
            "",
            f"Machine: {machine()}; nothing else running. Commit {git_rev()}.",
            "Reproduce: `.venv/bin/python benchmarks/first_use.py --before 342750a`",
        ]
    )
    print(body)
    if not args.no_write:
        write_section("first-use", body)


if __name__ == "__main__":
    main()
