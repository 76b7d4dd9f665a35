"""Writing files so that a crash never leaves half of one: every model, checkpoint, export, replay
page and run record the package writes goes through :func:`atomic_write`."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path

__all__ = ["atomic_write", "atomic_write_bytes", "with_section", "write_section"]


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write(path: str | Path, write: Callable[[str], None], suffix: str = ".tmp") -> Path:
    """Write ``path`` atomically: ``write(tmp)`` fills a hidden temporary file in the same folder,
    which is fsynced, given the permissions the user's umask gives new files (not mkstemp's
    0600) and renamed over ``path``. A failed write raises ``OSError`` naming ``path`` and leaves
    any older file there intact; a kill leaves at most the hidden temporary file."""
    path = Path(path)
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(suffix=suffix, prefix=f".{path.stem}-", dir=path.parent)
        os.close(fd)
        write(tmp)
        with open(tmp, "rb") as f:
            os.fsync(f.fileno())
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except OSError as exc:
        raise OSError(exc.errno, exc.strerror, str(path)) from exc
    finally:
        if tmp is not None and os.path.exists(tmp):
            os.unlink(tmp)
    return path


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    return atomic_write(path, lambda tmp: Path(tmp).write_bytes(data))


def with_section(text: str, name: str, body: str, *, append: bool = True) -> str:
    """``text`` with the part between ``<!-- name:start -->`` and ``<!-- name:end -->`` replaced by
    ``body``: how every generated table of the docs is written. A page without the markers gets the
    section appended (``append``), or raises ``ValueError``."""
    import re

    start, end = f"<!-- {name}:start -->", f"<!-- {name}:end -->"
    block = f"{start}\n{body.rstrip()}\n{end}"
    pattern = re.compile(re.escape(start) + ".*?" + re.escape(end), re.S)
    if pattern.search(text):
        return pattern.sub(lambda _: block, text)
    if not append:
        raise ValueError(f"no {start} ... {end} section")
    return (text.rstrip() + "\n\n" if text.strip() else "") + block + "\n"


def write_section(page: str | Path, name: str, body: str, *, append: bool = True) -> Path:
    """Write :func:`with_section` of ``page`` back to it (atomically)."""
    page = Path(page)
    text = page.read_text() if page.exists() else ""
    return atomic_write_bytes(page, with_section(text, name, body, append=append).encode())
