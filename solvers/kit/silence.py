"""Keep C libraries from writing to standard output.

HiGHS prints a banner from C++ once per process when its first model is created, whatever
its output options; anything on file descriptor 1 would corrupt the CLI's ``--json``
output.  Python's ``sys.stdout`` redirection does not reach C code, so the descriptor itself
is pointed at ``/dev/null`` for the duration.
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator


@contextlib.contextmanager
def stdout_silenced() -> Iterator[None]:
    """Discard everything written to file descriptor 1 inside the block."""
    sys.stdout.flush()
    saved = os.dup(1)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)
