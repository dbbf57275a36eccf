"""The half-leg completion term of exact-bounded: admissible at every state, exact with it on."""

from __future__ import annotations

import math

import numpy as np
import pytest

from orderbench.brute_force import brute_force
from orderbench.generate import generate
from orderbench.problems import make_problem
from orderbench.solvers.kit.deadline import Deadline
from orderbench.solvers.propagation.common import MeetingArrays
from orderbench.solvers.propagation.exact_bounded import sparse_dp
from orderbench.solvers.propagation.exact_bounded_halfleg import HalfLeg, half_leg
from orderbench.solvers.propagation.exact_bounded_tables import Tables
from tests.conftest import FAMILY_NAMES
from tests.solvers._propagation_helpers import solve_b

GENERATED = tuple(f for f in FAMILY_NAMES if f != "paper")
REL = 1e-9


def _arrays(instance) -> MeetingArrays:
    return MeetingArrays.from_problem(make_problem(instance, "propagation"))


def _states(n: int, rng: np.random.Generator, count: int):
    """Random states (informed mask, unordered point code of an informed pair) with at
    least two uninformed agents: every set holds agent 0, the pair is inside the set."""
    for _ in range(count):
        size = int(rng.integers(1, n - 2))
        informed = rng.choice(np.arange(1, n), size=size, replace=False)
        mask = int(sum(1 << (int(k) - 1) for k in informed))
        pair = rng.choice(np.concatenate([[0], informed]), size=2, replace=False)
        yield mask, int(min(pair)) * n + int(max(pair))


@pytest.mark.parametrize("family", GENERATED)
@pytest.mark.parametrize("n", [5, 7, 9, 12])
@pytest.mark.parametrize("neighbours", [2, 5, 24])
def test_half_leg_never_exceeds_the_exact_cost_to_go(family, n, neighbours):
    """At random states (every family, n = 5..12, truncated and full neighbour lists) the
    term is at most the exact cost to go, which the group table with singleton groups is
    (up to its float32 rounding down, a few 1e-7)."""
    rng = np.random.default_rng(n * 31 + neighbours)
    for seed in range(3):
        inst = generate(family, n, seed)
        arrays = _arrays(inst)
        exact = Tables.of(arrays, inst.positions, groups=n - 1)
        hl = HalfLeg.of(exact.D, arrays.can_meet, neighbours).arrays
        singles = exact.group_masks[0]
        for mask, code in _states(n, rng, 150):
            R = sum(1 << g for g in range(singles.shape[0]) if not mask & singles[g])
            to_go = float(exact.W[0, R, exact.col[code]])
            if not math.isfinite(to_go):
                continue  # no completion from here (the pair cannot have been met)
            h = half_leg(exact.H, code, mask, n, hl)
            assert 0.0 <= h <= to_go * (1 + 1e-5) + 1e-12, (seed, mask, code, h, to_go)


@pytest.mark.parametrize("family", GENERATED)
def test_half_leg_is_positive_and_bites(family):
    """The term is not vacuous: at the root of n = 12 it is positive for every first state."""
    inst = generate(family, 12, 1)
    arrays = _arrays(inst)
    tab = Tables.of(arrays, half_leg=24)
    n = arrays.n
    for k in range(1, n):
        if arrays.can_meet[0, k]:
            assert half_leg(tab.H, k, 1 << (k - 1), n, tab.half_leg_arrays) > 0.0


@pytest.mark.parametrize("family", FAMILY_NAMES)
@pytest.mark.parametrize("n", [3, 4, 5, 6])
def test_sweep_with_half_leg_matches_brute_force(family, n):
    """The exact sweep with the half-leg term finds the brute-force optimum (n = 3..6)."""
    inst = generate(family, 4 if family == "paper" else n, n + 11)
    truth = brute_force(inst, "propagation")
    arrays = _arrays(inst)
    tab = Tables.of(arrays, inst.positions, groups=2, half_leg=24)
    res = sparse_dp(arrays, truth.cost, deadline=Deadline(60.0), max_bytes=math.inf, tables=tab)
    assert res.status == "optimal"
    assert res.best == pytest.approx(truth.cost, rel=REL)


@pytest.mark.parametrize("family", GENERATED)
@pytest.mark.parametrize("n,seed", [(8, 0), (10, 1), (12, 2)])
def test_solver_with_half_leg_matches_exact_dp(family, n, seed):
    """exact-bounded with the half-leg term (alone, and with groups and a truncated list)
    proves exact-dp's optimum, and a sweep below the optimum proves a bound at most it."""
    inst = generate(family, n, seed)
    opt = solve_b(inst, "exact-dp", time_limit_s=60.0)
    assert opt.status == "optimal"
    for options in ({"half_leg_neighbours": 24, "beam_width": 0},
                    {"half_leg_neighbours": 3, "beam_width": 0, "max_groups": 0},
                    {"half_leg_neighbours": 24}):
        rec = solve_b(inst, "exact-bounded", time_limit_s=60.0, **options)
        assert rec.status == "optimal", options
        assert rec.cost == pytest.approx(opt.cost, rel=REL), options
    arrays = _arrays(inst)
    tab = Tables.of(arrays, inst.positions, groups=3, half_leg=24)
    for share in (0.5, 0.9, 0.99):
        res = sparse_dp(arrays, share * opt.cost, deadline=Deadline(60.0), max_bytes=math.inf,
                        tables=tab)
        assert res.status == "exhausted"
        assert share * opt.cost < res.bound <= opt.cost * (1 + 1e-12)
