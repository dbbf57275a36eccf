"""Exhaustive enumeration: the ground truth other solvers are checked against."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from orderbench.brute_force import MAX_BRUTE_FORCE_N, brute_force
from orderbench.generate import FAMILIES, generate
from orderbench.instance import Instance
from orderbench.verify import verify

A, B = "no-propagation", "propagation"


@st.composite
def small_instances(draw, max_n: int = 5):
    family = draw(st.sampled_from(sorted(FAMILIES)))
    n = 4 if family == "paper" else draw(st.integers(2, max_n))
    return generate(family, n, draw(st.integers(0, 10_000)))


@settings(max_examples=40, deadline=None)
@given(small_instances())
def test_propagation_never_worse_than_no_propagation(inst):
    """opt(B) <= opt(A) on every instance (A's solutions are B's with informer 0)."""
    a, b = brute_force(inst, A), brute_force(inst, B)
    assert b.cost <= a.cost * (1 + 1e-12)


@pytest.mark.parametrize("family", sorted(FAMILIES))
def test_propagation_never_worse_at_n6(family):
    """opt(B) <= opt(A) at n = 6 for every family (the paper family at its n = 4)."""
    inst = generate(family, 4 if family == "paper" else 6, 11)
    assert brute_force(inst, B).cost <= brute_force(inst, A).cost * (1 + 1e-12)


@settings(max_examples=25, deadline=None)
@given(small_instances(max_n=5), st.sampled_from([A, B]))
def test_optimum_is_a_verified_solution_of_that_cost(inst, problem):
    """The returned solution passes the verifier with the returned cost."""
    opt = brute_force(inst, problem)
    verdict = verify(inst, problem, opt.solution)
    assert verdict.ok
    assert verdict.cost == pytest.approx(opt.cost, rel=1e-12)


def test_enumerates_every_sequence():
    """A enumerates (n-1)! orders, B ((n-1)!)^2 sequences when every pair can meet."""
    inst = generate("uniform", 5, 2)
    assert brute_force(inst, A).sequences_enumerated == math.factorial(4)
    assert brute_force(inst, B).sequences_enumerated == math.factorial(4) ** 2


def test_no_better_sequence_exists_by_random_sampling():
    """No random valid B sequence beats the enumerated optimum."""
    inst = generate("clustered", 6, 5)
    best = brute_force(inst, B).cost
    rng = np.random.default_rng(0)
    for _ in range(300):
        order = rng.permutation(np.arange(1, 6)).tolist()
        informed, seq = [0], []
        for j in order:
            i = int(rng.choice(informed))
            seq.append((i, j))
            informed.append(j)
        assert verify(inst, B, seq).cost >= best * (1 - 1e-12)


def test_single_agent_costs_zero_for_both_problems():
    """n = 1: both optima are 0 with the empty solution."""
    one = Instance([[0.4, 0.1]], [2.0])
    for kind in (A, B):
        opt = brute_force(one, kind)
        assert opt.feasible and opt.cost == 0.0 and len(opt.solution) == 0


def test_infeasible_instances_and_skipped_pairs():
    """Infeasible problems report feasible=False; pairs that cannot meet are never used."""
    inst = Instance([[0, 0], [1, 0], [0, 1], [1, 1]], [0.5, 0.5, 2.0, -1.0])
    a = brute_force(inst, A)
    assert not a.feasible and a.cost is None and a.solution is None
    b = brute_force(inst, B)
    assert b.feasible and (0, 1) not in b.solution.meetings
    assert verify(inst, B, b.solution).ok


def test_refuses_large_n():
    """Above MAX_BRUTE_FORCE_N the enumeration is refused with a ValueError."""
    with pytest.raises(ValueError, match="n <= 7"):
        brute_force(generate("uniform", MAX_BRUTE_FORCE_N + 1, 0), A)
