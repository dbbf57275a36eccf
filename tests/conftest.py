"""Shared fixtures: small instances of every generator family."""

from __future__ import annotations

import pytest

from orderbench.calibration import REUSE_ENV
from orderbench.generate import FAMILIES, generate


@pytest.fixture(autouse=True, scope="session")
def _reuse_calibration():
    """Runs in tests reuse the machine's stored calibration (the first one measures it):
    a second of calibration per tiny test run would add minutes to the suite."""
    mp = pytest.MonkeyPatch()
    mp.setenv(REUSE_ENV, "1")
    yield
    mp.undo()


@pytest.fixture(autouse=True, scope="session")
def _watchdog_cannot_end_the_test_process():
    """In-process CLI tests (``main(["solve", ...])``) arm the command's watchdog, which ends
    the *process* with ``os._exit`` at limit + grace.  On a clean clone (CI) a numba kernel
    may compile inside such a timed solve, and under load that outlasts a 1 s limit's 2.1 s
    grace: the watchdog would then end pytest itself, every later test unrun.  Here its
    grace is ten minutes; what the watchdog does when it fires is tested in subprocesses
    (tests/test_watchdog.py), which this does not reach, and time limits are checked on the
    records' runtimes, not by the watchdog."""
    import orderbench.watchdog

    mp = pytest.MonkeyPatch()
    mp.setattr(orderbench.watchdog, "default_grace_s", lambda time_limit_s: 600.0)
    yield
    mp.undo()


FAMILY_NAMES = tuple(FAMILIES)


def small_instance(family: str, n: int, seed: int):
    """An instance of ``family`` (the paper family is always n = 4)."""
    return generate(family, 4 if family == "paper" else n, seed)


@pytest.fixture(params=FAMILY_NAMES)
def family(request) -> str:
    return request.param
