"""The two re-insertion kernels of propagation ``local-search`` after their shared removal
block became one helper (``_take_out``/``_put_back``): the same moves as before, bit for bit."""

from __future__ import annotations

import hashlib

import numpy as np

from orderbench.generate import FAMILIES, generate
from orderbench.problems import make_problem
from orderbench.solvers.propagation.common import MeetingArrays, is_valid_sequence
from orderbench.solvers.propagation.greedy import greedy_sequence
from orderbench.solvers.propagation.gtsp_glns import candidate_table
from orderbench.solvers.propagation.gtsp_reduction import build_reduction
from orderbench.solvers.propagation.layered import best_informers, repair_order
from orderbench.solvers.propagation.local_search import (
    reinsert_descent,
    reinsert_descent_candidates,
)

#: SHA-256 of both kernels' outputs (returned counters, then order and informers) on the
#: inputs of :func:`_kernel_digest`, recorded with the kernels as they were before the
#: shared block was factored out (commit b289c5e).  The outputs are integers decided by
#: float comparisons of the same expressions, so the digest pins the moves, not the
#: rounding of a sum.
DIGEST_BEFORE_DEDUPE = "e341d1ec9d72d060fbc044547b24454819cbfbb6872b2d3c5cce5c2fe517250f"


def _kernel_digest() -> str:
    """Run both kernels from a greedy and a random start on every family (n = 35), with a
    budget that stops them early and one that lets them converge, two scan offsets and two
    candidate-table sizes; hash everything they return and leave in their arrays."""
    digest = hashlib.sha256()
    for family in FAMILIES:
        for seed in (0, 1):
            inst = generate(family, 4 if family == "paper" else 35, seed)
            arrays = MeetingArrays.from_problem(make_problem(inst, "propagation"))
            rng = np.random.default_rng(seed)
            start = greedy_sequence(arrays, 1)
            shuffled = best_informers(arrays,
                                      repair_order(arrays, rng.permutation(np.arange(1, arrays.n))))
            for seq in (start, shuffled):
                for budget in (7, 10**6):
                    for offset in (0, 3):
                        order, informers = seq.order.copy(), seq.informers.copy()
                        out = reinsert_descent(arrays.points, arrays.can_meet, order, informers,
                                               budget, offset)
                        assert is_valid_sequence(arrays, informers, order)
                        digest.update(np.array(out, dtype=np.int64).tobytes() + order.tobytes()
                                      + informers.tobytes())
                        for per_cluster in (3, 10):
                            cand, ncand = candidate_table(build_reduction(arrays, seq, per_cluster),
                                                          arrays.n)
                            order, informers = seq.order.copy(), seq.informers.copy()
                            out = reinsert_descent_candidates(arrays.points, order, informers,
                                                              cand, ncand, budget, offset)
                            assert is_valid_sequence(arrays, informers, order)
                            digest.update(np.array(out, dtype=np.int64).tobytes()
                                          + order.tobytes() + informers.tobytes())
    return digest.hexdigest()


def test_reinsertion_kernels_make_the_same_moves_as_before_the_dedupe():
    """Both kernels, on every family, early-stopped and converged: the recorded digest."""
    assert _kernel_digest() == DIGEST_BEFORE_DEDUPE
