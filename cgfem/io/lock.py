"""An exclusive lock on an output folder (a run folder, a study folder), held for a process's life.

The lock is an OS advisory lock (``fcntl.flock``; ``msvcrt.locking`` on Windows) on the file
``<folder>/.cgfem.lock``. The operating system drops it when the holding process ends in any way
(exit, exception, ``kill -9``), so a stale lock file left by a killed process never blocks a later
``--resume``: only a *live* holder does. The file records who holds the lock (pid, host, command,
start time) so that the refusal can name it.

Usage (also for a study folder)::

    from cgfem.io.lock import FolderLock

    with FolderLock(folder, what="study folder"):     # InputError (exit 2) if another process holds it
        ...                                             # write into folder

    lock = FolderLock(folder).acquire()                 # or explicitly, e.g. kept on an object
    ...
    lock.release()

    hold_lock(folder, "study folder")                   # held until the process ends (or release_lock);
                                                        # a second call in the same process is a no-op

    with wait_lock(path):                               # waits while another process holds the lock
        ...                                             # file `path` (e.g. one case of a study)

The folder must exist (create it first; creating an empty folder writes nothing a second process
could trip over). The lock file is left in place on release; it is empty of meaning once no process
holds the lock. Deleting the folder's *contents* while holding the lock must spare ``LOCK_NAME``
(see ``cgfem.io.rundir``): another process locking a new file of the same name would not be
excluded.
"""

from __future__ import annotations

import json
import os
import socket
import sys
import time
from contextlib import contextmanager
from pathlib import Path

from cgfem.errors import InputError

__all__ = ["LOCK_NAME", "FolderLock", "hold_lock", "lock_holder", "release_lock", "wait_lock"]

LOCK_NAME = ".cgfem.lock"

try:
    import fcntl
except ImportError:  # pragma: no cover  (Windows)
    fcntl = None
    import msvcrt


def _try_lock(fd: int) -> bool:
    if fcntl is not None:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except (BlockingIOError, PermissionError):
            return False
        return True
    try:  # pragma: no cover
        os.lseek(fd, 0, os.SEEK_SET)
        msvcrt.locking(fd, msvcrt.LK_NBLCK, 1)
    except OSError:  # pragma: no cover
        return False
    return True  # pragma: no cover


def _lock_waiting(fd: int) -> None:
    if fcntl is not None:
        fcntl.flock(fd, fcntl.LOCK_EX)
        return
    while not _try_lock(fd):  # pragma: no cover
        time.sleep(0.2)


def _unlock(fd: int) -> None:
    if fcntl is not None:
        fcntl.flock(fd, fcntl.LOCK_UN)
    else:  # pragma: no cover
        os.lseek(fd, 0, os.SEEK_SET)
        msvcrt.locking(fd, msvcrt.LK_UNLCK, 1)


def lock_holder(folder: str | Path) -> dict | None:
    """What the lock file of `folder` says about its (last) holder, or None."""
    try:
        return json.loads((Path(folder) / LOCK_NAME).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


class FolderLock:
    """Exclusive, non-blocking lock on `folder` (see the module docstring).

    `what` names the folder in the refusal: ``"run folder"``, ``"study folder"``.
    """

    def __init__(self, folder: str | Path, what: str = "run folder"):
        self.folder = Path(folder)
        self.what = what
        self.path = self.folder / LOCK_NAME
        self._fd: int | None = None

    @property
    def held(self) -> bool:
        return self._fd is not None

    def acquire(self) -> FolderLock:
        """Take the lock or raise InputError naming the process that holds it."""
        if self._fd is not None:
            return self
        if not self.folder.is_dir():
            raise InputError(f"{self.folder}: cannot lock the {self.what}: no such folder")
        try:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise InputError(f"{self.path}: cannot create the lock file ({exc.strerror})") from None
        if not _try_lock(fd):
            os.close(fd)
            raise InputError(self._busy_message())
        self._fd = fd
        info = {"pid": os.getpid(), "host": socket.gethostname(), "command": " ".join(sys.argv),
                "started_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}
        data = (json.dumps(info) + "\n").encode()
        os.ftruncate(fd, 0)
        os.pwrite(fd, data, 0) if hasattr(os, "pwrite") else os.write(fd, data)
        return self

    def release(self) -> None:
        if self._fd is None:
            return
        fd, self._fd = self._fd, None
        try:
            _unlock(fd)
        finally:
            os.close(fd)

    def _busy_message(self) -> str:
        holder = lock_holder(self.folder) or {}
        who = f"pid {holder['pid']}" if "pid" in holder else "another process"
        if holder.get("host") and holder.get("host") != socket.gethostname():
            who += f" on {holder['host']}"
        since = f", since {holder['started_utc']}" if holder.get("started_utc") else ""
        return (f"{self.folder}: the {self.what} is in use by another cgfem process ({who}{since}); "
                f"wait for it to finish or choose another --out")

    def __enter__(self) -> FolderLock:
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()

    def __del__(self):
        try:
            self.release()
        except Exception:
            pass


_HELD: dict[Path, FolderLock] = {}


def hold_lock(folder: str | Path, what: str = "run folder") -> FolderLock:
    """Lock `folder` for the rest of this process (the OS drops it at exit); idempotent per process,
    so the same process may prepare the same folder twice (e.g. a run, then its postgrowth)."""
    key = Path(folder).resolve()
    lock = _HELD.get(key)
    if lock is None or not lock.held:
        lock = FolderLock(folder, what).acquire()
        _HELD[key] = lock
    return lock


def release_lock(folder: str | Path) -> None:
    """Release a lock taken with :func:`hold_lock` (nothing if this process does not hold it)."""
    lock = _HELD.pop(Path(folder).resolve(), None)
    if lock is not None:
        lock.release()


@contextmanager
def wait_lock(path: str | Path):
    """Hold an exclusive lock on the file `path` (created if missing, left in place) for the block,
    waiting as long as another process holds it. As for :class:`FolderLock`, the OS drops the lock
    when its holder ends in any way, so a killed holder never makes the next one wait."""
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        _lock_waiting(fd)
        try:
            yield
        finally:
            _unlock(fd)
    finally:
        os.close(fd)
