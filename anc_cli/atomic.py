"""Safe writes: atomic files, and one writer per output.

Atomic: write beside the target, then rename, so a reader (or an interrupted command) never
sees a half-written file under the real name and the old file survives a crash. A write that
fails (no space, a read-only filesystem, a quota, its folder removed under it) raises
:class:`WriteError`, one line naming the file and the cause; the temporary file is gone and
the target is as it was.

One writer: a run's artefact, a sweep's folder or a report's folder is written by one process
at a time. :func:`one_writer` holds an advisory ``flock`` on a lock file beside the output
(``.NAME.lock`` for a file, ``.anc.lock`` inside a folder) that names the holding process. The
kernel drops a ``flock`` when its process ends, however it ends, so a lock left by a killed
process blocks nothing: the next writer takes it, and removes the temporary files the killed
one could not (:func:`leftovers`).
"""

from __future__ import annotations

import errno
import fcntl
import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager, suppress
from pathlib import Path

TEMP_SUFFIX = ".tmp"


class WriteError(Exception):
    """A file that could not be written; ``str(error)`` is one line: ``PATH: cannot be
    written (cause)``, then ``note`` (what was kept) when there is one."""

    def __init__(self, path: os.PathLike | str, cause: str, note: str = "") -> None:
        self.path, self.cause, self.note = Path(path), " ".join(cause.split()), note
        text = f"{self.path}: cannot be written ({self.cause})"
        super().__init__(f"{text}; {note}" if note else text)

    def noted(self, note: str) -> WriteError:
        """The same failure, with ``note`` said after it."""
        return WriteError(self.path, self.cause, note)

    def __reduce__(self):  # raised in a worker process, it reaches the parent whole
        return type(self), (self.path, self.cause, self.note)


def cause_of(err: OSError) -> str:
    """An OSError's cause in a few words (``No space left on device``)."""
    if err.errno == errno.ENOENT:
        return "its folder is gone"
    if err.errno is not None and (text := os.strerror(err.errno)):
        return text
    return str(err).splitlines()[0] if str(err) else type(err).__name__


@contextmanager
def atomic_path(path: os.PathLike | str) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; when the block ends without an exception, the
    file written there is synced and renamed to ``path`` (permissions as the umask gives a new
    file). On an exception the temporary file is removed and ``path`` is left as it was; an
    OSError (the block's or the rename's) becomes :class:`WriteError` naming ``path``."""
    target = Path(path)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=TEMP_SUFFIX,
                                        dir=target.parent)
    except OSError as err:
        raise WriteError(target, cause_of(err)) from None
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        yield tmp
        _fsync(tmp)
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, target)
    except OSError as err:
        _remove(tmp)
        raise WriteError(target, cause_of(err)) from None
    except BaseException:
        _remove(tmp)
        raise


def write_bytes(path: os.PathLike | str, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (WriteError, one line, when it cannot be)."""
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        fh.write(data)
    return Path(path)


def write_text(path: os.PathLike | str, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    return write_bytes(path, text.encode("utf-8"))


def leftovers(path: os.PathLike | str) -> list[Path]:
    """The temporary files :func:`atomic_path` left beside ``path`` (a writer killed by
    SIGKILL cannot remove its own): safe to remove only by ``path``'s one writer."""
    target = Path(path)
    if not target.parent.is_dir():
        return []
    return sorted(target.parent.glob(f".{_glob_escaped(target.name)}.*{TEMP_SUFFIX}"))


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


FOLDER_LOCK = ".anc.lock"


class InUse(Exception):
    """An output another process is writing; ``str(error)`` is one line naming it and the
    process that holds it."""

    def __init__(self, path: os.PathLike | str, holder: str) -> None:
        self.path, self.holder = Path(path), holder
        super().__init__(f"{self.path}: in use by another anc process ({holder}); wait for it "
                         f"to end, or give another output")

    def __reduce__(self):
        return type(self), (self.path, self.holder)


def lock_path(output: os.PathLike | str, folder: bool = False) -> Path:
    """Where the lock of ``output`` (a file, or with ``folder`` a folder) is kept."""
    output = Path(output)
    return output / FOLDER_LOCK if folder else output.with_name(f".{output.name}.lock")


@contextmanager
def one_writer(output: os.PathLike | str, folder: bool = False) -> Iterator[Path]:
    """Hold ``output``'s lock for the block (InUse, at once, if another process holds it);
    the temporary files a killed writer of it left are removed first. Yields the lock's path.
    The lock file is removed at the end of the block, and the folders made for it, if the
    block left them empty (a run refused for bad input leaves nothing behind)."""
    where = lock_path(output, folder)
    made = _missing_folders(where.parent)
    fd = _locked(Path(output), where)
    try:
        os.ftruncate(fd, 0)
        os.write(fd, f"pid {os.getpid()}\n".encode())
        if not folder:
            for tmp in leftovers(output):
                with suppress(OSError):
                    tmp.unlink()
        yield where
    finally:
        with suppress(OSError):  # (the folder may be gone: nothing to remove)
            if _same_file(fd, where):
                where.unlink()
        os.close(fd)
        for folder_made in made:  # innermost first; one that holds anything stays
            with suppress(OSError):
                folder_made.rmdir()


def _missing_folders(folder: Path) -> list[Path]:
    """``folder`` and its ancestors that do not exist yet, innermost first."""
    missing = []
    while not folder.exists() and folder != folder.parent:
        missing.append(folder)
        folder = folder.parent
    return missing


def _locked(output: Path, where: Path) -> int:
    """An open descriptor of ``where`` holding its exclusive lock. A holder that ends between
    this process's open and lock removes the file it held: the lock is then taken again on the
    file now at ``where``."""
    while True:
        try:
            where.parent.mkdir(parents=True, exist_ok=True)
            fd = os.open(where, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o666)
        except OSError as err:
            raise WriteError(where, cause_of(err)) from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = _holder(fd)
            os.close(fd)
            raise InUse(output, holder) from None
        if _same_file(fd, where):
            return fd
        os.close(fd)


def _holder(fd: int) -> str:
    text = os.pread(fd, 64, 0).decode(errors="replace").strip()
    return text if text.startswith("pid ") else "its pid not yet written"


def _same_file(fd: int, where: Path) -> bool:
    try:
        here, there = os.fstat(fd), os.stat(where)
    except FileNotFoundError:
        return False
    return (here.st_dev, here.st_ino) == (there.st_dev, there.st_ino)


def _glob_escaped(name: str) -> str:
    return "".join(f"[{c}]" if c in "*?[]" else c for c in name)


def _remove(tmp: Path) -> None:
    with suppress(OSError):  # its folder may be gone with it
        tmp.unlink(missing_ok=True)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _fsync(path: Path) -> None:
    with open(path, "rb") as fh:
        os.fsync(fh.fileno())
