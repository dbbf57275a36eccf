"""One way to turn a solve's ``seed`` into randomness.

The solver contract passes an integer ``seed``; the same seed must give the same answer
(for solvers not stopped by the clock).  Python code draws from the
``numpy.random.Generator`` of :func:`rng_from_seed` (PCG64 on the seed's ``SeedSequence``,
the same stream as ``numpy.random.default_rng(seed)``), passed explicitly, never a global
state.  A third-party library with its own generator gets :func:`library_seed`, a value in
the range such libraries accept (CBC, HiGHS and LKH take a positive 31-bit integer, and
some of them treat 0 as "seed from the clock").
"""

from __future__ import annotations

import numbers

import numpy as np

#: Largest seed a library is handed: the positive range of a signed 32-bit integer.
LIBRARY_SEED_MAX = 2**31 - 1


def _check_seed(seed: object) -> int:
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or int(seed) < 0:
        raise ValueError(f"seed must be an integer >= 0, got {seed!r}")
    return int(seed)


def rng_from_seed(seed: int) -> np.random.Generator:
    """The solvers' random source for ``seed``: PCG64 seeded with ``seed``.

    Raises
    ------
    ValueError
        If ``seed`` is not an integer >= 0.
    """
    return np.random.Generator(np.random.PCG64(_check_seed(seed)))


def library_seed(seed: int) -> int:
    """The seed handed to a library's own generator: ``1 + seed mod LIBRARY_SEED_MAX``.

    Always in ``1 .. LIBRARY_SEED_MAX`` (never 0), a different value for every seed below
    ``LIBRARY_SEED_MAX``, and a pure function of ``seed``.
    """
    return 1 + _check_seed(seed) % LIBRARY_SEED_MAX
