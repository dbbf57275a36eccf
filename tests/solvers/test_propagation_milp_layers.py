"""The time-indexed rows of ``branch-and-cut`` (``formulation="layered"``): validity and exactness."""

from __future__ import annotations

import itertools

import pytest

pytest.importorskip("pyscipopt")

from orderbench.problems import make_problem  # noqa: E402
from orderbench.solution import Solution  # noqa: E402
from orderbench.solvers.propagation.common import MeetingArrays  # noqa: E402
from orderbench.solvers.propagation.milp_reduction import layer_bounds, reduce_by_bound  # noqa: E402
from orderbench.solvers.propagation.milp_scip_layers import add_layer_rows, start_values  # noqa: E402
from orderbench.solvers.propagation.milp_scip_model import ScipFormulation, ScipModel  # noqa: E402
from tests.conftest import FAMILY_NAMES, small_instance  # noqa: E402
from tests.solvers._propagation_helpers import solve_b  # noqa: E402


def _valid_sequences(arrays: MeetingArrays):
    n = arrays.n
    for order in itertools.permutations(range(1, n)):
        choices = [[i for i in (0, *order[:k]) if arrays.can_meet[i, j]] for k, j in enumerate(order)]
        for informers in itertools.product(*choices):
            yield tuple(zip(informers, order))


def _layered(inst):
    arrays = MeetingArrays.from_problem(make_problem(inst, "propagation"))
    reduction = reduce_by_bound(arrays, None)
    sm = ScipModel(arrays, reduction, 1.0, ScipFormulation.LAYERED)
    rows = add_layer_rows(sm, layer_bounds(arrays, reduction), float("inf"), None)
    sm.model.hideOutput()
    return arrays, sm, rows


def _check(sm, rows, seq) -> bool:
    """SCIP's check (every linear row, integrality) of the point of ``seq`` read as a path."""
    m = sm.model
    idx = sm.index
    sol = m.createSol()
    for v in [*sm.y, *sm.z0, *sm.z]:
        m.setSolVal(sol, v, 0.0)
    pos = {a: q for q, a in enumerate(idx.nodes)}
    chosen = [pos[a] for a in seq]
    for q in chosen:
        m.setSolVal(sol, sm.y[q], 1.0)
    m.setSolVal(sol, sm.z0[list(idx.first_nodes).index(chosen[0])], 1.0)
    arc = {(int(f), int(t)): e for e, (f, t) in enumerate(zip(idx.arc_from, idx.arc_to))}
    for a, b in itertools.pairwise(chosen):
        m.setSolVal(sol, sm.z[arc[a, b]], 1.0)
    for v, value in start_values(rows, sm, Solution(tuple(seq))):
        m.setSolVal(sol, v, value)
    ok = bool(m.checkSol(sol))
    m.freeSol(sol)
    return ok


@pytest.mark.parametrize("family", FAMILY_NAMES)
def test_every_valid_sequence_satisfies_the_layer_rows(family):
    """With nothing pruned, every valid sequence (n = 5) is a feasible point of the model
    with the layer rows (SCIP's check of every linear row and integrality)."""
    arrays, sm, rows = _layered(small_instance(family, 5, seed=7))
    # Without an upper bound only the rule "step 0 is a meeting of agent 0" prunes.
    assert rows.n_pruned_steps == int((sm.index.node_informer != 0).sum())
    sequences = list(_valid_sequences(arrays))
    assert sequences
    for seq in sequences:
        assert _check(sm, rows, seq), seq


def test_a_late_informer_violates_the_layer_rows():
    """The layer rows alone (no lazy cut is in this model) reject a path whose informer
    comes after its informee: agent 4 informs 2 at step 1 but is informed at step 3."""
    _, sm, rows = _layered(small_instance("uniform", 5, seed=7))
    assert _check(sm, rows, [(0, 1), (1, 2), (0, 3), (0, 4)])
    assert not _check(sm, rows, [(0, 1), (4, 2), (1, 3), (0, 4)])


@pytest.mark.parametrize("family", FAMILY_NAMES)
def test_layered_agrees_with_exact_dp(family):
    """The layered formulation proves exact-dp's optimum on small instances of every family."""
    sizes = (4,) if family == "paper" else (5, 7)
    for n in sizes:
        inst = small_instance(family, n, seed=40 + n)
        exact = solve_b(inst, "exact-dp")
        rec = solve_b(inst, "branch-and-cut", time_limit_s=60.0, formulation="layered")
        assert rec.status == "optimal", (n, rec.message, rec.stats)
        assert rec.cost == pytest.approx(exact.cost, rel=1e-7)
        assert rec.bound <= exact.cost * (1 + 1e-9)


def test_layered_honours_a_short_limit_with_a_valid_bound():
    """At n = 12 with 3 s the layers are left out or built within the limit (loose wall-clock
    margin: a shared machine), and the bound stays below the optimum."""
    import time

    from orderbench.generate import generate

    inst = generate("clustered", 12, seed=1)
    exact = solve_b(inst, "exact-dp")
    solve_b(generate("uniform", 5, seed=0), "branch-and-cut", time_limit_s=5.0,
            formulation="layered")  # loads the numba kernels
    t0 = time.perf_counter()
    rec = solve_b(inst, "branch-and-cut", time_limit_s=3.0, formulation="layered")
    assert time.perf_counter() - t0 <= 2 * 3.0 + 2.0
    assert rec.bound is not None and rec.bound <= exact.cost * (1 + 1e-9)
    assert rec.cost >= exact.cost * (1 - 1e-9)
