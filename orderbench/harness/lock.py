"""One live run per results directory: an advisory lock held for the whole run.

The lock is ``flock`` on ``RESULTS/orderbench.lock``.  The kernel drops it when the holding
process ends, however it ends (``kill -9`` included), so a killed run never leaves it stuck;
the file itself stays behind and is harmless.  The holder's pid and start time are written
into it only to make the refusal message useful.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import time
from collections.abc import Iterator
from pathlib import Path

from orderbench.harness.jobs import HarnessError

#: File name of the lock inside the results directory.
LOCK_FILENAME = "orderbench.lock"


class StoreBusyError(HarnessError):
    """Another live ``orderbench run`` holds the results directory."""


def _open_lock_file(path: Path) -> int:
    flags = os.O_RDWR | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_CLOEXEC", 0)
    try:
        return os.open(path, flags, 0o644)
    except OSError:
        # A planted symlink (O_NOFOLLOW refuses it) is replaced by a plain file of our own.
        if path.is_symlink():
            path.unlink()
            return os.open(path, flags, 0o644)
        raise


@contextlib.contextmanager
def run_lock(results_dir: str | os.PathLike[str]) -> Iterator[Path]:
    """Hold the results directory's run lock for the ``with`` block.

    Raises
    ------
    StoreBusyError
        Another live process holds it (the message names its pid and start time).
    """
    folder = Path(results_dir)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / LOCK_FILENAME
    fd = _open_lock_file(path)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 200, 0).decode("utf-8", "replace").strip() or "unknown"
            raise StoreBusyError(
                f"{folder}: another orderbench run is using this results directory ({holder}); "
                "wait for it to finish, or give this run another --results directory") from None
        os.ftruncate(fd, 0)
        holder = f"pid {os.getpid()}, started {time.strftime('%Y-%m-%d %H:%M:%S')}"
        os.pwrite(fd, holder.encode(), 0)
        yield path
    finally:
        os.close(fd)  # closing the descriptor releases the lock
