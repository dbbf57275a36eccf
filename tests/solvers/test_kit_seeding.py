"""The kit's seeding: one generator per seed, library seeds, and seeded solvers that repeat."""

from __future__ import annotations

import numpy as np
import pytest

from orderbench.generate import generate
from orderbench.solve import solve
from orderbench.solvers.kit.seeding import LIBRARY_SEED_MAX, library_seed, rng_from_seed


def test_same_seed_same_stream_other_seed_other_stream():
    """rng_from_seed(s) repeats its draws; another seed draws differently."""
    a = rng_from_seed(7).random(20)
    assert np.array_equal(a, rng_from_seed(7).random(20))
    assert not np.array_equal(a, rng_from_seed(8).random(20))


def test_stream_is_numpys_default_for_the_seed():
    """The kit's generator is the one every solver used before it (default_rng(seed)), so
    seeded results are unchanged."""
    assert np.array_equal(rng_from_seed(12345).integers(0, 1 << 30, 50),
                          np.random.default_rng(12345).integers(0, 1 << 30, 50))


def test_library_seed_is_positive_31_bit_and_distinct():
    """Library seeds are in 1 .. 2^31 - 1, a pure function of the seed, distinct below the
    wrap-around, and in range for huge seeds too."""
    seeds = [library_seed(s) for s in range(1000)]
    assert seeds == [library_seed(s) for s in range(1000)]
    assert len(set(seeds)) == 1000 and min(seeds) >= 1
    assert library_seed(0) == 1  # what CBC got before the kit (seed + 1)
    for big in (LIBRARY_SEED_MAX - 1, LIBRARY_SEED_MAX, 2**64 + 5):
        assert 1 <= library_seed(big) <= LIBRARY_SEED_MAX


@pytest.mark.parametrize("bad", [-1, 1.5, True, "3", None])
def test_bad_seeds_are_refused(bad):
    """A seed that is not an integer >= 0 is a ValueError naming the seed."""
    with pytest.raises(ValueError, match="seed must be an integer >= 0"):
        rng_from_seed(bad)
    with pytest.raises(ValueError, match="seed must be an integer >= 0"):
        library_seed(bad)


# n = 12 keeps problem B on its exact-scoring engine, whose kernel budgets do not depend on
# the measured speed.
@pytest.mark.parametrize("problem,n,options", [("no-propagation", 40, {"max_kicks": 50}),
                                               ("propagation", 12, {"max_kicks": 3})])
def test_seeded_local_search_repeats_on_both_problems(problem, n, options):
    """local-search with a kick budget returns the same solution for the same seed."""
    inst = generate("uniform", n, 2)
    runs = [solve(inst, problem, "local-search", time_limit_s=30, seed=s, options=options)
            for s in (5, 5)]
    assert runs[0].status == runs[1].status == "feasible"
    assert runs[0].meetings == runs[1].meetings and runs[0].cost == runs[1].cost
