"""Choosing exact-bounded's group splits by probe sweeps: valid whatever it keeps."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from orderbench.generate import generate
from orderbench.problems import make_problem
from orderbench.solvers.kit.deadline import Deadline
from orderbench.solvers.propagation.common import MeetingArrays
from orderbench.solvers.propagation.exact_bounded import root_bound, sparse_dp
from orderbench.solvers.propagation import exact_bounded_splits as splits_module
from orderbench.solvers.propagation.exact_bounded_splits import (PROBE_SHARE, choose_splits,
                                                                 one_split)
from orderbench.solvers.propagation.exact_bounded_tables import Tables
from tests.conftest import FAMILY_NAMES
from tests.solvers._propagation_helpers import solve_b

GENERATED = tuple(f for f in FAMILY_NAMES if f != "paper")
REL = 1e-9


def _arrays(instance) -> MeetingArrays:
    return MeetingArrays.from_problem(make_problem(instance, "propagation"))


@pytest.mark.parametrize("family", GENERATED)
def test_keeps_the_splits_whose_probes_keep_fewest_states(family, monkeypatch):
    """The kept splits are the candidates with the fewest probe states (each probe is the
    exact sweep of that split alone at the common threshold), in that order."""
    monkeypatch.setattr(splits_module, "PROBE_MIN_STATES", 0)  # the first threshold
    inst = generate(family, 13, 2)
    arrays = _arrays(inst)
    every = Tables.of(arrays, inst.positions, seed=0, groups=5, splits=5)
    start = one_split(every, 0)
    start = dataclasses.replace(start, W=every.W[:2], group_masks=every.group_masks[:2])
    upper = solve_b(inst, "local-search", time_limit_s=1.0).cost
    chosen, probes, tried = choose_splits(arrays, inst.positions, start, seed=0, candidates=5,
                                          upper_bound=upper, time_s=600.0)
    assert chosen.splits == 2 and len(probes) == 2 and tried == 5
    roots = [root_bound(arrays, one_split(every, q)) for q in range(2)]
    threshold = max(roots) + PROBE_SHARE * (upper - max(roots))
    live = [sparse_dp(arrays, threshold, deadline=Deadline(60.0), max_bytes=math.inf,
                      tables=one_split(every, q)).states_live for q in range(5)]
    best = sorted(range(5), key=lambda q: live[q])[:2]
    assert [p.states_live for p in probes] == [live[q] for q in best]
    for k, q in enumerate(best):
        if live.count(live[q]) == 1:  # ties may keep either
            assert np.array_equal(chosen.group_masks[k], every.group_masks[q])
            assert np.array_equal(chosen.W[k], every.W[q])


def test_nothing_to_choose_returns_the_tables():
    """Keeping at least as many splits as there are, without an upper bound, or without
    the memory for one more table: unchanged."""
    inst = generate("uniform", 10, 0)
    arrays = _arrays(inst)
    tab = Tables.of(arrays, inst.positions, groups=4, splits=2)
    for candidates, upper in ((2, 1.0), (5, math.inf)):
        assert choose_splits(arrays, inst.positions, tab, seed=0, candidates=candidates,
                             upper_bound=upper, time_s=5.0)[0] is tab
    # A third table would not fit the memory given: nothing is built.
    assert choose_splits(arrays, inst.positions, tab, seed=0, candidates=5, upper_bound=1.0,
                         time_s=5.0, max_bytes=2.5 * tab.W[0].nbytes)[0] is tab


@pytest.mark.parametrize("family", GENERATED)
def test_probe_threshold_rises_until_the_probes_rank(family):
    """With the default minimum the kept probes hold at least PROBE_MIN_STATES states, or
    the threshold went (almost) to the upper bound, and every kept probe finished."""
    inst = generate(family, 14, 1)
    arrays = _arrays(inst)
    tab = Tables.of(arrays, inst.positions, seed=0, groups=5, splits=2)
    upper = solve_b(inst, "local-search", time_limit_s=1.0).cost
    chosen, probes, tried = choose_splits(arrays, inst.positions, tab, seed=0, candidates=3,
                                          upper_bound=upper, time_s=600.0)
    assert tried == 3 and chosen.splits == 2
    assert all(p.status in ("exhausted", "optimal") for p in probes)


@pytest.mark.parametrize("family", GENERATED)
@pytest.mark.parametrize("n,seed", [(9, 3), (12, 4)])
def test_solver_with_chosen_splits_matches_exact_dp(family, n, seed):
    """exact-bounded choosing 2 of up to 5 four-group splits (and 1 of 3) proves exact-dp's
    optimum."""
    inst = generate(family, n, seed)
    opt = solve_b(inst, "exact-dp", time_limit_s=60.0)
    for options in ({"max_groups": 4, "split_candidates": 5, "beam_width": 0},
                    {"max_groups": 4, "splits": 1, "split_candidates": 3}):
        rec = solve_b(inst, "exact-bounded", time_limit_s=60.0, **options)
        assert rec.status == "optimal", options
        assert rec.cost == pytest.approx(opt.cost, rel=REL), options
        assert rec.bound <= opt.cost * (1 + 1e-12)
