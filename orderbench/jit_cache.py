"""Where numba keeps the compiled kernels: one directory per state of the package's sources.

numba keys a cached kernel on its own source file's modification time and size only.  A
kernel that calls a jitted function of another module, or reads a module-level constant,
keeps its cached machine code when that other module changes; it then runs stale code,
with wrong results or a segmentation fault.  This was seen here: after a checkout, kernel
caches left from earlier sources made propagation ``local-search`` crash the interpreter
once the no-propagation solvers' modules had been imported, and it ran correctly again
once the caches were deleted.  A result that depends on which caches happen to be on disk
is not acceptable in a benchmark suite.

So :func:`configure` points numba's cache at a directory named by a digest of every Python
source file of ``orderbench`` (the solvers included): any edit, checkout or upgrade starts
from an empty cache, and unchanged sources reuse theirs.  Hashing the sources takes about
10 ms per process.  The directory is ``$XDG_CACHE_HOME/orderbench/numba/<digest>``
(``~/.cache`` without ``XDG_CACHE_HOME``); a ``NUMBA_CACHE_DIR`` the user set is left as it
is.  Directories of other source states are deleted after :data:`PRUNE_AFTER_DAYS` unused
(the latest :data:`KEEP_DIGESTS` are always kept).  If the directory cannot be created,
numba falls back to its own locations.
"""

from __future__ import annotations

import hashlib
import logging
import os
import shutil
import sys
import time
from pathlib import Path

log = logging.getLogger(__name__)

#: Source states whose kernels are always kept on disk (the current one and the latest
#: others, so that switching between two branches does not recompile every time).
KEEP_DIGESTS = 4

#: Older source states are deleted once unused for this long.  Never sooner: another
#: checkout of the package (a second worktree, a CI clone) may be running on its kernels.
PRUNE_AFTER_DAYS = 7.0

#: Set in the environment by :func:`configure`, so that child processes (the harness's
#: workers) know the cache directory is orderbench's and not the user's.
_MARKER = "ORDERBENCH_NUMBA_CACHE_DIR"


def source_digest(roots: list[Path]) -> str:
    """SHA-256 (first 16 hex digits) of every ``*.py`` file under ``roots``, in path order."""
    digest = hashlib.sha256()
    for root in roots:
        for path in sorted(root.rglob("*.py")):
            digest.update(str(path.relative_to(root)).encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def _package_roots() -> list[Path]:
    """The folders of ``orderbench`` and of its built-in solvers (``orderbench.solvers``)."""
    here = Path(__file__).resolve().parent
    if (here / "solvers").is_dir():  # an installed wheel: orderbench/solvers/ is inside
        return [here]
    # The editable layout of the repository: solvers/ beside orderbench/ (pyproject.toml).
    solvers = here.parent / "solvers"
    return [here, solvers] if solvers.is_dir() else [here]


def _cache_home() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "orderbench" / "numba"


def _prune(home: Path, keep: Path) -> None:
    """Delete the digest directories beyond the :data:`KEEP_DIGESTS` most recently used
    that have not been used for :data:`PRUNE_AFTER_DAYS`."""
    try:
        others = sorted(((p.stat().st_mtime, p) for p in home.iterdir()
                         if p.is_dir() and p != keep), reverse=True)
    except OSError:
        return
    stale_before = time.time() - PRUNE_AFTER_DAYS * 86400
    for used, old in others[KEEP_DIGESTS - 1:]:
        if used < stale_before:
            shutil.rmtree(old, ignore_errors=True)


def configure() -> Path | None:
    """Point numba's kernel cache at the directory of the current sources (see the module
    docstring); returns it, or None when the user chose one with ``NUMBA_CACHE_DIR``."""
    user_dir = os.environ.get("NUMBA_CACHE_DIR")
    if user_dir and os.environ.get(_MARKER) != user_dir:
        return None
    try:
        home = _cache_home()
        directory = home / source_digest(_package_roots())
        directory.mkdir(parents=True, exist_ok=True)
        os.utime(directory)  # marks it as recently used for _prune
    except OSError as exc:  # unwritable home: numba's own locations still work
        log.debug("numba cache directory not set: %s", exc)
        return None
    if user_dir != str(directory):
        _prune(home, directory)
    os.environ["NUMBA_CACHE_DIR"] = os.environ[_MARKER] = str(directory)
    numba = sys.modules.get("numba")
    if numba is not None:  # numba read its configuration when imported: set it there too
        numba.config.CACHE_DIR = str(directory)
    return directory
