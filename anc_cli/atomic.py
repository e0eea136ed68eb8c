"""Atomic file writes: write beside the target, then rename, so a reader (or an interrupted
command) never sees a half-written file under the real name and the old file survives a crash."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


@contextmanager
def atomic_path(path: os.PathLike | str) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; when the block ends without an exception, the
    file written there is synced and renamed to ``path`` (permissions as the umask gives a new
    file). On an exception the temporary file is removed and ``path`` is left as it was."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        yield tmp
        _fsync(tmp)
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, target)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def unwritable(path: os.PathLike | str, folder: bool = False) -> str | None:
    """Why a file (or, with ``folder``, a folder of files) cannot be written at ``path``, or
    None if it can: checked before the work that makes it, by making and removing a file in
    the nearest folder that exists (what :func:`atomic_path` will do, parents made)."""
    target = Path(path)
    if not folder and target.is_dir():
        return "is a folder (give a file name)"
    if folder and target.exists() and not target.is_dir():
        return "is a file (give a folder)"
    existing = target if folder and target.is_dir() else target.parent
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir():
        return f"{existing} is not a folder"
    try:
        fd, probe = tempfile.mkstemp(prefix=".anc-probe.", dir=existing)
    except OSError as err:
        return f"cannot be written ({err.strerror or err})"
    os.close(fd)
    os.unlink(probe)
    return None


def write_text(path: os.PathLike | str, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _fsync(path: Path) -> None:
    with open(path, "rb") as fh:
        os.fsync(fh.fileno())
