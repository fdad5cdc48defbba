"""Writing output files safely: to a temporary file in the same folder, then renamed over the target, so
that a failed or interrupted write leaves nothing half-written.

A new file gets the mode the umask gives (as ``open`` would); a replaced file keeps its mode. A symlink
is written through, to its target.
"""

from __future__ import annotations

import os
import stat
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path

#: how long a writer waits for another writer of the same file [s] before it gives up with a clear error
LOCK_TIMEOUT_S = 10.0


def read_user_text(path: Path, kind: str, language: str, error=None) -> str:
    """The text of a file a user gave (UTF-8; a byte-order mark, as spreadsheets write, is dropped), or the
    one-line ``error`` (default ConfigError) naming it: ``kind`` what it should be ("config file"),
    ``language`` what it is written in ("TOML")."""
    from .errors import ConfigError

    error = error or ConfigError
    try:
        return Path(path).read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise error(f"{path}: no such file") from None
    except IsADirectoryError:
        raise error(f"{path}: is a folder, not a {kind}") from None
    except UnicodeDecodeError:
        raise error(f"{path}: not a text file ({language} must be UTF-8)") from None
    except OSError as exc:
        raise error(f"{path}: cannot read it ({exc.strerror or 'input/output error'})") from None


class LockTimeout(Exception):
    """Another process held the lock of a file for longer than the wait allowed."""


@contextmanager
def locked(path: Path, timeout_s: float | None = None):
    """Hold an advisory lock on the folder of ``path`` (the target of a symlink): writers that read, merge
    and replace one file take turns, so that none loses another's update. The folder is locked, not the
    file, because the file is replaced (a new inode) by every write; no lock file is left behind. Raises
    :class:`LockTimeout` after ``timeout_s`` (default :data:`LOCK_TIMEOUT_S`); where the platform has no
    ``fcntl``, no lock is taken."""
    timeout_s = LOCK_TIMEOUT_S if timeout_s is None else timeout_s
    try:
        import fcntl
    except ImportError:  # not a POSIX system: no advisory locks
        yield
        return
    path = Path(path)
    folder = (path.resolve() if path.is_symlink() else path).parent
    folder.mkdir(parents=True, exist_ok=True)
    fd = os.open(folder, os.O_RDONLY)
    try:
        deadline = time.monotonic() + timeout_s
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                if time.monotonic() > deadline:
                    raise LockTimeout(f"another deg is writing into {folder} (waited {timeout_s:g} s)") from None
                time.sleep(0.02)
        try:
            yield
        finally:
            fcntl.flock(fd, fcntl.LOCK_UN)
    finally:
        os.close(fd)


def umask() -> int:
    """The process's umask (read by setting it and setting it back)."""
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _mode_for(path: Path) -> int:
    if path.exists():
        return stat.S_IMODE(path.stat().st_mode)
    return 0o666 & ~umask()


@contextmanager
def atomic_path(path: Path):
    """Yield a temporary path next to ``path``; on success it replaces ``path`` (mode kept or from the
    umask); on any error it is removed and ``path`` is untouched."""
    path = Path(path)
    if path.is_symlink():
        path = path.resolve()
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}-", suffix=path.suffix, dir=path.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        os.chmod(tmp, _mode_for(path))
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def write_text(path: Path, text: str) -> None:
    """Write a text file atomically (UTF-8)."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
