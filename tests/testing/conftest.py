"""Fixtures of the conformance-kit tests: the example plug-in, installed for real."""

from __future__ import annotations

import importlib
import importlib.metadata
import shutil
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
EXAMPLE_PACKAGE = REPO / "examples" / "orderbench-example-solver"
EXAMPLE_DIST = "orderbench-example-solver"
BROKEN_SPEC = f"{REPO / 'examples' / 'broken_solver.py'}:BrokenSolver"


def _installed() -> bool:
    try:
        importlib.metadata.distribution(EXAMPLE_DIST)
    except importlib.metadata.PackageNotFoundError:
        return False
    return True


@pytest.fixture(scope="session")
def example_plugin_path(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str | None]:
    """Make the example plug-in discoverable through its entry point.

    If the distribution is not installed already, pip builds and installs it (without
    dependencies or network: setuptools and wheel come with the test extra) into a
    session directory that is put on ``sys.path``, so the developer's environment is left
    as it was (and the directory leaves ``sys.path`` when the session ends).  Yields that
    directory (for the ``PYTHONPATH`` of subprocesses), or None when the package was
    installed beforehand.
    """
    if _installed():
        yield None
        return
    root = tmp_path_factory.mktemp("example-plugin")
    # Build from a copy: setuptools writes build/ and *.egg-info next to the sources.
    source = shutil.copytree(EXAMPLE_PACKAGE, root / "source")
    target = root / "site"
    cmd = [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps",
           "--no-build-isolation", "--no-index", "--target", str(target), str(source)]
    done = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        pytest.fail(f"pip could not install the example plug-in:\n{done.stdout}\n{done.stderr}")
    sys.path.insert(0, str(target))
    importlib.invalidate_caches()
    assert _installed(), "the installed example plug-in is not visible to importlib.metadata"
    yield str(target)
    sys.path.remove(str(target))
    importlib.invalidate_caches()
