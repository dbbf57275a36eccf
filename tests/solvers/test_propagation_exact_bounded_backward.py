"""exact-bounded's bidirectional sweep: the prefix bound is admissible, the sweep from both
ends finds exactly the optima of exact-dp and brute force, and every bound it proves stays
at most the optimum."""

from __future__ import annotations

import math

import numpy as np
import pytest

from orderbench.brute_force import brute_force
from orderbench.generate import generate
from orderbench.problems import make_problem
from orderbench.solvers.kit.deadline import Deadline
from orderbench.solvers.propagation.common import MeetingArrays, sequence_cost
from orderbench.solvers.propagation.exact_bounded_backward import (PrefixTables,
                                                                   bidirectional_dp,
                                                                   labels_of, prefix_bound)
from orderbench.solvers.propagation.exact_bounded_tables import Tables
from tests.conftest import FAMILY_NAMES, small_instance
from tests.solvers._propagation_helpers import solve_b as _solve_b

REL = 1e-9
GENERATED = tuple(f for f in FAMILY_NAMES if f != "paper")


def solve_b(instance, solver, time_limit_s: float = 60.0, **options):
    return _solve_b(instance, solver, time_limit_s=time_limit_s, **options)


def _arrays(instance) -> MeetingArrays:
    return MeetingArrays.from_problem(make_problem(instance, "propagation"))


def _tables(arrays, instance, groups: int, prefix_groups: int, splits: int = 1):
    tab = Tables.of(arrays, instance.positions, seed=1, groups=groups, splits=splits)
    pre = PrefixTables.of(arrays, tab, instance.positions, groups=prefix_groups, splits=splits,
                          seed=2)
    return tab, pre


class _ExpiresAfter:
    """A deadline that expires after ``calls`` checks."""

    def __init__(self, calls: int) -> None:
        self.calls = calls

    def expired(self) -> bool:
        self.calls -= 1
        return self.calls < 0


@pytest.mark.parametrize("family", GENERATED)
@pytest.mark.parametrize("prefix_groups", [0, 3, 5, "singletons"])
def test_prefix_bound_is_admissible_along_the_optimal_path(family, prefix_groups):
    """For every state of an optimal sequence, g <= the length of the prefix reaching it
    (with the cluster terms alone, a few groups, and singleton groups)."""
    inst = generate(family, 9, 7)
    rec = solve_b(inst, "exact-dp")
    arrays = _arrays(inst)
    n = arrays.n
    groups = n - 1 if prefix_groups == "singletons" else prefix_groups
    tab, pre = _tables(arrays, inst, 0, groups)
    assert pre.groups == groups
    pts = arrays.points
    length, here, mask = 0.0, np.zeros(2), 0
    for i, j in (tuple(m) for m in rec.meetings):
        length += math.hypot(*(pts[i, j] - here))
        here = pts[i, j]
        mask |= 1 << (j - 1)
        code = min(i, j) * n + max(i, j)
        g = prefix_bound(pre.Hf, pre.Pf, code, mask, n, math.inf, tab.col, pre.Wf,
                         pre.group_masks)
        assert g <= length * (1 + 1e-12), (i, j, g, length)
        assert g > 0.0


@pytest.mark.parametrize("family", GENERATED)
def test_prefix_bound_is_admissible_at_random_states(family):
    """g <= the cheapest prefix reaching random states (n = 6, all prefixes enumerated)."""
    inst = generate(family, 6, 3)
    arrays = _arrays(inst)
    n = arrays.n
    tab, pre = _tables(arrays, inst, 0, 3, splits=2)
    best: dict[tuple[int, int], float] = {}

    def walk(mask, here_code, length):
        key = (mask, here_code)
        if key in best and best[key] <= length:
            return
        best[key] = length
        here = arrays.points[here_code // n, here_code % n]
        for l in range(n):
            if l and not (mask >> (l - 1)) & 1:
                continue
            for k in range(1, n):
                if (mask >> (k - 1)) & 1 or not arrays.can_meet[l, k]:
                    continue
                leg = math.hypot(*(arrays.points[l, k] - here))
                walk(mask | 1 << (k - 1), min(l, k) * n + max(l, k), length + leg)

    for k in range(1, n):
        if arrays.can_meet[0, k]:
            walk(1 << (k - 1), k, math.hypot(*arrays.points[0, k]))
    assert len(best) > 20
    for (mask, code), length in best.items():
        g = prefix_bound(pre.Hf, pre.Pf, code, mask, n, math.inf, tab.col, pre.Wf,
                         pre.group_masks)
        assert g <= length * (1 + 1e-12)


@pytest.mark.parametrize("family", FAMILY_NAMES)
@pytest.mark.parametrize("n", [3, 4, 5, 6])
def test_bidirectional_sweep_matches_brute_force(family, n):
    """The sweep from both ends at a threshold above the optimum finds it (n <= 6, every
    family), and its path costs what it reports."""
    inst = small_instance(family, n, seed=n + 11)
    truth = brute_force(inst, "propagation")
    arrays = _arrays(inst)
    tab, pre = _tables(arrays, inst, 2, 2)
    res = bidirectional_dp(arrays, 1.5 * truth.cost + 1e-9, deadline=Deadline(60.0),
                           max_bytes=math.inf, tables=tab, prefix=pre)
    assert res.status == "optimal"
    assert res.best == pytest.approx(truth.cost, rel=REL)
    informers, informees = (np.array(x) for x in zip(*res.meetings))
    assert sequence_cost(arrays, informers, informees) == pytest.approx(res.best, rel=REL)


@pytest.mark.parametrize("family", GENERATED)
@pytest.mark.parametrize("n,seed", [(7, 1), (10, 3), (12, 5)])
def test_bidirectional_sweep_matches_exact_dp(family, n, seed):
    """The optimum equals exact-dp's (n = 7, 10, 12, every generated family), without group
    terms, with groups on both sides, and with the forward side's splits mirrored; below
    the optimum a sweep finds nothing and proves a bound in (threshold, optimum]."""
    inst = generate(family, n, seed)
    opt = solve_b(inst, "exact-dp").cost
    arrays = _arrays(inst)
    tab4 = Tables.of(arrays, inst.positions, seed=0, groups=4, splits=2)
    setups = [_tables(arrays, inst, 0, 0), _tables(arrays, inst, 5, 4, splits=2),
              (tab4, PrefixTables.of(arrays, tab4, labels=labels_of(tab4)))]
    for tab, pre in setups:
        for share in (1.0, 1.3):
            res = bidirectional_dp(arrays, share * opt, deadline=Deadline(60.0),
                                   max_bytes=math.inf, tables=tab, prefix=pre)
            assert res.status == "optimal", share
            assert res.best == pytest.approx(opt, rel=REL)
            informers, informees = (np.array(x) for x in zip(*res.meetings))
            assert sequence_cost(arrays, informers, informees) == pytest.approx(opt, rel=REL)
        for share in (0.5, 0.9, 0.99):
            res = bidirectional_dp(arrays, share * opt, deadline=Deadline(60.0),
                                   max_bytes=math.inf, tables=tab, prefix=pre)
            assert res.status == "exhausted" and res.meetings is None, share
            assert share * opt < res.bound <= opt * (1 + 1e-12), share


@pytest.mark.parametrize("family", GENERATED)
@pytest.mark.parametrize("checks", [0, 1, 2, 3, 5])
def test_stopped_bidirectional_sweep_bound_stays_below_the_optimum(family, checks):
    """A sweep stopped by time after a few chunks, or by memory, proves at most the optimum,
    whatever threshold it was given."""
    inst = generate(family, 11, 5)
    opt = solve_b(inst, "exact-dp").cost
    arrays = _arrays(inst)
    tab, pre = _tables(arrays, inst, 4, 4)
    for ub in (opt, 2.0 * opt):
        res = bidirectional_dp(arrays, ub, deadline=_ExpiresAfter(checks), max_bytes=math.inf,
                               tables=tab, prefix=pre, upper_bound=ub)
        assert res.status == "time"
        assert res.bound <= opt * (1 + 1e-12)
    mem = bidirectional_dp(arrays, 2.0 * opt, deadline=Deadline(60.0), max_bytes=1.0,
                           tables=tab, prefix=pre)
    assert mem.status == "memory" and mem.bound <= opt * (1 + 1e-12)


@pytest.mark.parametrize("family", GENERATED)
def test_solver_bidirectional_and_forward_agree_with_exact_dp(family):
    """The solver with and without the bidirectional sweep proves exact-dp's optimum."""
    inst = generate(family, 12, 9)
    opt = solve_b(inst, "exact-dp").cost
    for options in ({}, {"bidirectional": True},
                    {"bidirectional": True, "beam_width": 0, "max_groups": 3},
                    {"bidirectional": True, "beam_width": 0, "thresholds": False}):
        rec = solve_b(inst, "exact-bounded", **options)
        assert rec.status == "optimal", options
        assert rec.cost == pytest.approx(opt, rel=REL), options
        assert rec.bound <= opt * (1 + 1e-12)
