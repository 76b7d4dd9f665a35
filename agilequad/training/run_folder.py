"""A run folder that survives the faults real runs meet: kill -9, full disks, corrupt files,
two trainings at once.

- **Lock:** a training holds an exclusive ``flock`` on ``RUN/.lock`` while it runs. The kernel
  drops it when the process dies, however it dies, so a killed run never leaves it stuck.
- **Checkpoints** are written atomically (see :mod:`agilequad.models.files`); a kill during a
  write leaves at most a hidden temporary file, removed on the next resume. Resuming picks the
  newest checkpoint that reads back whole and says in one line which newer ones it skipped.
- **Pruning:** only the newest ``keep`` step checkpoints stay (``latest.zip`` and ``model.zip``
  are never removed), so a long run cannot fill a small disk.
- **Write failures** (full disk, quota, read-only folder) become one :class:`RunWriteError` line
  naming the file and the last good checkpoint, with the command that resumes.
"""

from __future__ import annotations

import errno
import fcntl
import os
import re
import sys
import zipfile
from dataclasses import dataclass
from pathlib import Path

from agilequad.errors import ModelFileError, UserError
from agilequad.models.files import read_meta

DEFAULT_KEEP_CHECKPOINTS = 5
STEP_FILE = re.compile(r"^step-(\d+)\.zip$")
WRITE_ERRNOS = {errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EROFS, errno.EACCES, errno.EPERM, errno.EIO}


class RunWriteError(UserError):
    """A file of the run could not be written (full disk, quota, permissions)."""


class RunLockedError(UserError):
    """Another training is writing into the same run folder."""


class RunLock:
    """Exclusive lock of a run folder for the lifetime of one training process."""

    def __init__(self, run_dir: Path) -> None:
        self.path = Path(run_dir) / ".lock"
        self._fd: int | None = None

    def acquire(self) -> RunLock:
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.read(fd, 200).decode(errors="replace").strip() or "unknown"
            os.close(fd)
            raise RunLockedError(
                f"run folder {self.path.parent} is in use by another training ({holder}); "
                "wait for it to finish or choose another --out"
            ) from None
        os.ftruncate(fd, 0)
        os.write(fd, f"pid {os.getpid()}".encode())
        self._fd = fd
        return self

    def release(self) -> None:
        if self._fd is not None:
            fcntl.flock(self._fd, fcntl.LOCK_UN)
            os.close(self._fd)
            self._fd = None

    def __enter__(self) -> RunLock:
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()


@dataclass
class Checkpoint:
    path: Path
    num_timesteps: int


def readable(path: Path) -> str | None:
    """Why the model zip at ``path`` cannot be used, or None when it reads back whole."""
    try:
        with zipfile.ZipFile(path) as archive:
            bad = archive.testzip()
        if bad is not None:
            return f"entry {bad} is corrupt"
        read_meta(path)
    except ModelFileError as exc:
        return str(exc)
    except (zipfile.BadZipFile, OSError, ValueError, EOFError) as exc:
        return f"{type(exc).__name__}: {exc}"
    return None


def checkpoint_files(run_dir: Path) -> list[Path]:
    """Step checkpoints, latest.zip and model.zip of a run folder (those that exist)."""
    folder = Path(run_dir) / "checkpoints"
    files = sorted(folder.glob("step-*.zip")) if folder.is_dir() else []
    return files + [p for p in (folder / "latest.zip", Path(run_dir) / "model.zip") if p.exists()]


def newest_checkpoint(run_dir: Path, warn: bool = True) -> Checkpoint | None:
    """The readable checkpoint with the most env-steps; each unreadable one is named in one
    warning line on stderr (with ``warn``) and skipped."""
    best: Checkpoint | None = None
    for path in checkpoint_files(run_dir):
        problem = readable(path)
        if problem is not None:
            if warn:
                print(f"agilequad: warning: skipping unreadable checkpoint {path} ({problem})", file=sys.stderr)
            continue
        steps = int(read_meta(path)["num_timesteps"])
        if best is None or steps > best.num_timesteps:
            best = Checkpoint(path, steps)
    return best


def remove_partial_writes(run_dir: Path) -> list[Path]:
    """Delete temporary files an interrupted atomic write left behind (hidden ``.*`` files)."""
    removed = []
    for folder in (Path(run_dir), Path(run_dir) / "checkpoints"):
        if folder.is_dir():
            for path in folder.glob(".*"):
                if path.is_file() and path.name != ".lock" and (path.suffix in (".zip", ".tmp")):
                    path.unlink()
                    removed.append(path)
    return removed


def prune_checkpoints(run_dir: Path, keep: int) -> list[Path]:
    """Remove all but the ``keep`` newest step checkpoints; returns the removed files."""
    folder = Path(run_dir) / "checkpoints"
    steps = sorted(
        ((int(m.group(1)), p) for p in folder.glob("step-*.zip") if (m := STEP_FILE.match(p.name))),
        key=lambda item: item[0],
    )
    removed = [p for _, p in steps[: max(0, len(steps) - keep)]]
    for p in removed:
        p.unlink(missing_ok=True)
    return removed


def write_failure(exc: OSError, run_dir: Path) -> RunWriteError | None:
    """The one-line error for a failed write of the run, or None if ``exc`` is not one."""
    if exc.errno not in WRITE_ERRNOS:
        return None
    target = exc.filename or "a file of the run"
    last = newest_checkpoint(run_dir, warn=False)
    saved = f"last good checkpoint: {last.path} ({last.num_timesteps} env-steps)" if last else "no checkpoint was saved"
    return RunWriteError(
        f"could not write {target}: {exc.strerror or exc}; {saved}; "
        f"free some space and continue with: agilequad train --resume {run_dir}"
    )
