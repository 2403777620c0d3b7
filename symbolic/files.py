"""Writing files so that no reader ever sees part of one, and taking turns at a file's work."""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path


@contextlib.contextmanager
def atomic_target(path: Path) -> Iterator[str]:
    """A temporary name in ``path``'s folder to write to; on leaving, it is fsynced and renamed
    to ``path`` (or removed, if the block raised): a reader, or a resume after a crash, sees
    the old file or the whole new one, never a part."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        yield tmp
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def write_atomic(path: Path, data: bytes | str) -> None:
    """Write ``data`` to ``path`` atomically (`atomic_target`)."""
    if isinstance(data, str):
        data = data.encode()
    with atomic_target(path) as tmp, open(tmp, "wb") as fh:
        fh.write(data)


@contextlib.contextmanager
def exclusive(lock: Path) -> Iterator[None]:
    """Hold an exclusive POSIX lock on the file ``lock`` (made if missing) for the block:
    threads and processes that take the same lock wait their turn, and the kernel releases it
    when a process dies. Without POSIX locks (no fcntl) the block runs unguarded."""
    try:
        import fcntl
    except ImportError:
        yield
        return
    with open(lock, "a") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        yield
