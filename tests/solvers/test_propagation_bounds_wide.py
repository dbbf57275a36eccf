"""The wide threshold sweep (two-word sets, n up to 127) is exact on small instances.

Every check runs with the first word holding all agents (``lo_bits`` = 63) and with it
holding only three, so that instances of n = 5..12 exercise the second word, the
lexicographic order and the search that n = 64..127 relies on.
"""

from __future__ import annotations

import math

import pytest

from orderbench.brute_force import brute_force
from orderbench.generate import generate
from orderbench.problems import make_problem
from orderbench.solvers.kit.deadline import Deadline
from orderbench.solvers.propagation.bounds.wide_sweep import WideTables, wide_sweep
from orderbench.solvers.propagation.common import MeetingArrays
from tests.conftest import FAMILY_NAMES, small_instance
from tests.solvers._propagation_helpers import solve_b

REL_TOL = 1e-12
GENERATED = tuple(f for f in FAMILY_NAMES if f != "paper")


def _arrays(instance) -> MeetingArrays:
    return MeetingArrays.from_problem(make_problem(instance, "propagation"))


def _check(arrays, tab, opt):
    """Below the optimum: exhausted, with a bound in (threshold, optimum]; at or above
    it: the optimum itself."""
    for share in (0.5, 0.8, 0.97):
        res = wide_sweep(arrays, share * opt, deadline=Deadline(60.0), max_bytes=math.inf,
                         tables=tab)
        assert res.status == "exhausted", share
        assert share * opt < res.bound <= opt * (1 + REL_TOL), (share, res.bound, opt)
    for share in (1.0, 1.3):
        res = wide_sweep(arrays, share * opt, deadline=Deadline(60.0), max_bytes=math.inf,
                         tables=tab)
        assert res.status == "optimal"
        assert res.best == pytest.approx(opt, rel=1e-9)


@pytest.mark.parametrize("family", GENERATED)
@pytest.mark.parametrize("n, seed", [(5, 0), (7, 1), (9, 2), (11, 0), (12, 3)])
@pytest.mark.parametrize("lo_bits", [63, 3])
def test_wide_sweep_matches_exact_dp(family, n, seed, lo_bits):
    inst = generate(family, n, seed)
    opt = solve_b(inst, "exact-dp").cost
    arrays = _arrays(inst)
    groups = 0 if n == 5 else (3 if n < 11 else 5)
    tab = WideTables(arrays, inst.positions, groups=groups, splits=2, seed=seed,
                     lo_bits=lo_bits)
    _check(arrays, tab, opt)


@pytest.mark.parametrize("family", FAMILY_NAMES)
@pytest.mark.parametrize("n", [3, 4, 5, 6])
def test_wide_sweep_matches_brute_force(family, n):
    inst = small_instance(family, n, 2)
    opt = brute_force(inst, "propagation").cost
    arrays = _arrays(inst)
    for lo_bits in (63, 2):
        _check(arrays, WideTables(arrays, inst.positions, groups=2, lo_bits=lo_bits), opt)


@pytest.mark.parametrize("family", GENERATED)
def test_stopped_wide_sweep_stays_below_the_optimum(family):
    """Stopped by memory after the first layer or by a deadline that has passed, the
    sweep proves at most the optimum whatever threshold it was given."""
    inst = generate(family, 11, 5)
    opt = solve_b(inst, "exact-dp").cost
    arrays = _arrays(inst)
    tab = WideTables(arrays, inst.positions, groups=4, splits=2, lo_bits=4)
    for t in (opt, 2.0 * opt):
        res = wide_sweep(arrays, t, deadline=Deadline(60.0), max_bytes=1.0, tables=tab)
        assert res.status == "memory" and res.bound <= opt * (1 + REL_TOL)
        res = wide_sweep(arrays, t, deadline=Deadline(0.0), max_bytes=math.inf, tables=tab)
        assert res.status == "time" and res.bound <= opt * (1 + REL_TOL)


def test_wide_tables_refuse_what_two_words_cannot_hold():
    inst = generate("uniform", 10, 0)
    with pytest.raises(ValueError):
        WideTables(_arrays(inst), None, lo_bits=0)


@pytest.mark.parametrize("family", GENERATED)
def test_far_pairs_with_every_cluster_are_the_pair_term(family):
    """With K = n - 1 the restricted pair term holds every pair, with the values of
    ``exact-bounded``'s pair table, sorted by decreasing value."""
    from orderbench.solvers.propagation.exact_bounded_tables import Tables

    inst = generate(family, 8, 4)
    arrays = _arrays(inst)
    n = arrays.n
    full = Tables.of(arrays).P
    tab = WideTables(arrays, None, far_clusters=n - 1)
    assert tab.PV.shape[1] == (n - 1) * (n - 2) // 2
    for i in range(n):
        for j in range(i + 1, n):
            a = i * n + j
            assert (tab.PV[a][:-1] >= tab.PV[a][1:]).all()
            for v, (k1, k2) in zip(tab.PV[a], tab.PK[a]):
                assert v == pytest.approx(full[a, k1, k2], rel=1e-12)
