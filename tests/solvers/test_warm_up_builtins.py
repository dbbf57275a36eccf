"""Built-in solvers with large-n code paths leave nothing for a timed solve to compile.

The harness warms every worker up with untimed solves of n = 5 and 40 and the solver's
``warm_up`` hook.  Some code paths start only at larger n (propagation ``local-search``'s
engines above n = 30 and from n = 150, ``gtsp``'s reduced clusters above n = 150, the
threshold sweeps of ``lower-bound`` and ``exact-bounded``); a kernel first compiled inside
a timed solve spends its time on the compiler (on an empty numba cache a 5 s ``lower-bound``
solve ran 3 sweeps instead of 16, and a 3 s ``exact-bounded`` solve at n = 30 took 16 s).  Each case checks, after the hook, that a solve which does take those paths
(its stats say so) compiles no orderbench kernel.
"""

from __future__ import annotations

import pytest

from orderbench.generate import generate
from orderbench.registry import find_solver_class
from orderbench.solve import solve
from orderbench.solver_api import warm_up_once
from orderbench.testing.jit import compiled_signatures, new_compilations


def _reached_neighbour_lists(stats):
    return stats.get("engine") == "neighbour-lists"


def _polished(stats):
    return stats.get("polish_rounds", 0) > 0


def _swept(stats):
    return stats.get("threshold_sweeps", 0) > 0


CASES = [
    # solver, n, limit s, what the stats must show
    ("local-search", 160, 2.0, _reached_neighbour_lists),
    ("local-search", 60, 1.0, lambda stats: stats.get("engine") == "reinsertion"),
    # 31 <= n <= 41: the re-insertion engine with every informer a candidate (40 of them)
    ("local-search", 36, 1.0, lambda stats: stats.get("engine") == "reinsertion"),
    ("gtsp", 160, 3.0, _polished),
    ("lower-bound", 20, 3.0, _swept),
    # the upper bounds (local search, gtsp), the group and triple tables, the sweeps
    ("exact-bounded", 30, 3.0, lambda stats: stats.get("sweeps", 0) > 0 and "tables_s" in stats),
]


@pytest.mark.parametrize(("solver", "n", "limit_s", "reached"), CASES,
                         ids=[f"{c[0]}-n{c[1]}" for c in CASES])
def test_no_kernel_is_compiled_inside_a_timed_solve(solver, n, limit_s, reached):
    cls = find_solver_class(solver, "propagation").solver_class
    warm_up_once(cls)
    instance = generate("uniform", n, seed=0)
    before = compiled_signatures()
    rec = solve(instance, "propagation", cls(), time_limit_s=limit_s, seed=0)
    compiled = new_compilations(before, compiled_signatures())
    assert rec.status.value == "feasible", rec.message
    assert reached(rec.stats), rec.stats  # the large-n path ran
    ours = {name: k for name, k in compiled.items() if name.startswith("orderbench.")}
    assert ours == {}, f"{solver} compiled {sorted(ours)} inside a timed solve"


RESTART_CASES = [
    # ``gtsp``'s polish trials after a stall (n > 30); n = 60 because from n = 42 the
    # polish's descents use candidate informers, whose kernels ``local-search``'s hook compiles.
    ("gtsp", lambda stats: stats["polish_restarts"] >= 1),
    # ``local-search``'s re-insertion engine trials after a stall (31 <= n < 150).
    ("local-search", lambda stats: stats["engine"] == "reinsertion" and stats["restarts"] >= 1),
]


@pytest.mark.parametrize(("solver", "restarted"), RESTART_CASES, ids=[c[0] for c in RESTART_CASES])
def test_random_insertion_trial_starts_are_warmed_up(solver, restarted):
    """Trials that start from random-insertion paths compile nothing inside a timed solve:
    the hook calls their kernel, which its n = 12 solves never reach."""
    cls = find_solver_class(solver, "propagation").solver_class
    warm_up_once(cls)
    before = compiled_signatures()
    rec = solve(generate("uniform", 60, seed=0), "propagation", cls(stall_rounds=3),
                time_limit_s=2.0, seed=0)
    compiled = new_compilations(before, compiled_signatures())
    assert rec.status.value == "feasible", rec.message
    assert restarted(rec.stats), rec.stats
    ours = {name: k for name, k in compiled.items() if name.startswith("orderbench.")}
    assert ours == {}, f"{solver} compiled {sorted(ours)} inside a timed solve"
