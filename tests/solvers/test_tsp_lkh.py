"""LKH-3 through elkai: the symmetric dummy matrix, the integer scaling bound, solutions."""

from __future__ import annotations

import importlib.util
import time
from pathlib import Path

import numpy as np
import pytest

from orderbench.solvers.tsp.held_karp import held_karp
from orderbench.solvers.tsp.lkh import (
    COST_UNITS,
    _open_path,
    integer_costs,
    lkh_matrix,
    MIN_INITIAL_PERIOD,
    PREPROCESS_CPU_S,
    ascent_plan,
    lkh_parameters,
    solve_tsp_lkh,
)
from orderbench.solvers.tsp.lkh_worker import LAST_SLICE_SHARE, lkh_seed, slice_search_s
from orderbench.solvers.tsp.tours import is_permutation, order_length
from tests.solvers._tsp_helpers import euclidean

needs_elkai = pytest.mark.skipif(importlib.util.find_spec("elkai") is None,
                                 reason="elkai (extra 'lkh') is not installed")


def _adversarial(n: int, seed: int) -> np.ndarray:
    """Points whose distances span about nine orders of magnitude (1e-9 .. 1)."""
    rng = np.random.default_rng(seed)
    x = np.concatenate([10.0 ** -rng.uniform(0, 9, n // 2), rng.random(n - n // 2)])
    p = np.column_stack([x, rng.random(n) * 1e-12])
    return np.hypot(p[:, None, 0] - p[None, :, 0], p[:, None, 1] - p[None, :, 1])


def test_integer_scaling_bounds_the_error_of_every_path():
    """|length - scaled length / scale| <= (n - 1) * 0.5 / scale on an adversarial matrix."""
    d = _adversarial(60, 1)
    assert d[d > 0].min() < 1e-7 * d.max()  # seven orders of magnitude or more
    costs, scale = integer_costs(d)
    assert costs.max() == COST_UNITS
    rng = np.random.default_rng(2)
    for _ in range(200):
        order = rng.permutation(60)
        exact = order_length(d, order, 0)
        scaled = int(costs[order[:-1], order[1:]].sum()) / scale
        assert abs(exact - scaled) <= 59 * 0.5 / scale
        assert abs(exact - scaled) <= 5e-9 * 60 * d.max()


def test_the_dummy_matrix_is_symmetric_with_one_free_edge_to_start():
    """Dummy row: 0 to start, max + 1 to every other node; costs unchanged elsewhere."""
    costs, _ = integer_costs(euclidean(7, 3))
    m = lkh_matrix(costs, 2)
    assert m.shape == (8, 8) and np.array_equal(m, m.T)
    assert m[7, 2] == 0 and m[7, 7] == 0
    assert set(m[7, [0, 1, 3, 4, 5, 6]].tolist()) == {int(costs.max()) + 1}
    assert np.array_equal(m[:7, :7], costs)
    assert lkh_matrix(costs, None) is costs


def test_open_path_is_read_off_either_orientation_and_a_misplaced_dummy():
    """The path starts at start whichever way round; a dummy off start is cut at start."""
    assert _open_path([3, 0, 1, 2], 0, 3) == (0, 1, 2)
    assert _open_path([1, 0, 3, 2], 0, 3) == (0, 1, 2)
    assert _open_path([1, 2, 3, 0], 2, 3) == (2, 1, 0)
    assert _open_path([0, 1, 4, 2, 3], 0, 4) == (0, 1, 2, 3)  # dummy between 1 and 2


def test_parameters_never_seed_from_the_clock_and_leave_the_slice_settings_to_the_child():
    """SEED is never 0 (LKH's clock seed); the shared text has no per-slice settings."""
    assert lkh_seed(2_147_483_646, 0) == 2_147_483_647 and lkh_seed(0, 0) == 1
    assert lkh_seed(2_147_483_646, 1) == 1 and lkh_seed(5, 2) == 8
    text = lkh_parameters(runs=1)
    assert "PRECISION = 1" in text and "EXCESS = 1" in text
    for key in ("SEED", "TIME_LIMIT", "MAX_TRIALS", "INITIAL_PERIOD", "PI_FILE"):
        assert key not in text
    assert "INITIAL_PERIOD = 40\n" in lkh_parameters(runs=1, initial_period=40)


def test_slices_aim_halfway_to_the_deadline_until_the_rest_is_short():
    """A slice aims at half the time left (its overhead deducted) while the rest is long,
    then the last at LAST_SLICE_SHARE of it; a trial-budget run is one last slice."""
    search, last = slice_search_s(8.0, 0.5, 0.1)
    assert not last and search == pytest.approx(0.5 * 0.5 * 8.0 - 0.1)
    search, last = slice_search_s(1.0, 0.5, 0.2)  # half the rest < 3 overheads (1.2 s)
    assert last and search == pytest.approx(0.5 * LAST_SLICE_SHARE * 1.0 - 0.2)
    assert slice_search_s(8.0, 1.0, 0.1, only=True)[1]
    # The search never plans past the deadline on the measured CPU share.
    for remaining in (0.3, 1.0, 3.0, 10.0, 60.0):
        for share in (0.2, 0.5, 1.0):
            search, _ = slice_search_s(remaining, share, 0.15)
            assert search + 0.15 <= share * remaining


def test_the_ascent_is_shortened_only_when_the_budget_is_short():
    """LKH's default period when the ascent fits in ASCENT_SHARE of the run; otherwise a
    shorter one (at least MIN_INITIAL_PERIOD) with a smaller estimate."""
    assert ascent_plan(1000, 10.0) == (None, pytest.approx(PREPROCESS_CPU_S))
    period, estimate = ascent_plan(1000, 1.0)
    assert MIN_INITIAL_PERIOD <= period < 500 and estimate < PREPROCESS_CPU_S
    assert ascent_plan(1000, 0.01)[0] == MIN_INITIAL_PERIOD
    assert ascent_plan(200, 1.0)[0] is None  # 0.014 CPU s of ascent


@needs_elkai
@pytest.mark.parametrize("start", [0, 4, None])
def test_lkh_finds_held_karp_optimum(start):
    """Open paths from any start and closed tours at n = 9..12 are optimal."""
    for n in (9, 12):
        d = euclidean(n, 40 + n)
        res = solve_tsp_lkh(d, start, time_limit_s=10, seed=1, max_trials=50)
        assert is_permutation(res.order, n) and not res.optimal
        assert start is None or res.order[0] == start
        assert res.length == pytest.approx(held_karp(d, start).length, rel=1e-9)


@needs_elkai
def test_lkh_scaled_length_matches_on_an_adversarial_matrix():
    """LKH's integer length / scale is within the stated bound of the float64 length."""
    d = _adversarial(40, 5)
    res = solve_tsp_lkh(d, 0, time_limit_s=10, seed=3, max_trials=40)
    assert res.order[0] == 0 and is_permutation(res.order, 40)
    bound = 39 * 0.5 / res.stats["scale"]
    assert abs(res.length - res.stats["length_scaled"] / res.stats["scale"]) <= bound


@needs_elkai
def test_lkh_reaches_the_tsplib_optimum_of_eil51_and_returns_near_its_limit():
    """A closed tour of eil51 of length 426 (the published optimum) well within 2 s + slack."""
    from orderbench.solvers.tsp.tsplib import read_tsplib

    path = Path(__file__).resolve().parents[2] / "instances" / "tsplib" / "eil51.tsp"
    d = read_tsplib(path).distance_matrix()
    t0 = time.perf_counter()
    res = solve_tsp_lkh(d, None, time_limit_s=2.0, seed=0)
    assert time.perf_counter() - t0 <= 2.0 * 3 + 5  # loose: LKH's clock is CPU time
    assert res.order[0] == 0 and res.length == 426


#: 67 agents of ``uniform-n1000-s2``: agent 0, the chain of outlying meeting points
#: (62, 907, 832, 270) with two of their neighbours, and 60 others.
_OUTLIER_SUBSET = (0, 62, 907, 832, 270, 294, 71, 605, 89, 993, 483, 33, 707, 618, 416, 740,
                   22, 991, 897, 799, 459, 579, 821, 292, 39, 6, 784, 661, 168, 3, 600, 988,
                   977, 73, 800, 529, 296, 481, 382, 80, 521, 639, 827, 868, 771, 28, 650,
                   927, 520, 9, 255, 684, 840, 380, 267, 697, 538, 537, 124, 472, 172, 16,
                   609, 646, 949, 397, 756)


@needs_elkai
def test_outlying_meeting_points_keep_their_candidates():
    """On outlying points LKH reaches the proven optimum (with LKH's default EXCESS the
    outliers keep only their 1-tree edges: 1.2 % above it, every seed)."""
    from orderbench.instance_io import read_instance
    from orderbench.problems import make_problem
    from orderbench.solvers.kit.seeding import rng_from_seed
    from orderbench.solvers.tsp.branch_and_cut import solve_tsp_branch_and_cut

    root = Path(__file__).resolve().parents[2]
    inst = read_instance(root / "instances" / "standard" / "uniform-n1000-s2.json")
    full = np.asarray(make_problem(inst, "no-propagation").distance_matrix)
    d = full[np.ix_(_OUTLIER_SUBSET, _OUTLIER_SUBSET)]
    exact = solve_tsp_branch_and_cut(d, 0, time_limit_s=60, rng=rng_from_seed(0))
    assert exact.optimal
    res = solve_tsp_lkh(d, 0, time_limit_s=10, seed=0, max_trials=20)
    assert res.length == pytest.approx(exact.length, rel=1e-9)


@needs_elkai
def test_same_seed_and_trial_budget_same_tour():
    """With max_trials (and a limit not reached) the tour depends on the seed only."""
    d = euclidean(150, 8)
    a, b = (solve_tsp_lkh(d, 0, time_limit_s=30, seed=7, max_trials=5).order for _ in range(2))
    assert a == b


def test_lkh_is_left_out_with_the_reason_when_elkai_is_missing(monkeypatch):
    """Without elkai the harness leaves lkh out naming elkai, and refuses it by name."""
    from orderbench.harness.jobs import HarnessError, resolve_solvers

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "elkai" else real(name, *a))
    choices, notes = resolve_solvers(None, ["no-propagation"])
    assert "lkh" not in {c.name for c in choices}
    assert any(note.startswith("lkh (no-propagation) left out: missing elkai") for note in notes)
    with pytest.raises(HarnessError, match="elkai"):
        resolve_solvers(["lkh"], ["no-propagation"])


def test_bad_options_are_refused_with_their_name():
    """runs and max_trials below 1 raise ValueError naming the option."""
    d = euclidean(10, 0)
    with pytest.raises(ValueError, match="runs"):
        solve_tsp_lkh(d, 0, time_limit_s=1, seed=0, runs=0)
    with pytest.raises(ValueError, match="max_trials"):
        solve_tsp_lkh(d, 0, time_limit_s=1, seed=0, max_trials=0)


def _fake_worker(tmp_path: Path, body: str) -> Path:
    """A stand-in for the LKH child: ``body`` runs with ``job_dir`` and ``m`` set."""
    script = tmp_path / "fake_worker.py"
    script.write_text("import json, os, sys, time\n"
                      "job_dir = sys.argv[1]\n"
                      "m = json.load(open(os.path.join(job_dir, 'job.json')))['dimension']\n"
                      + body)
    return script


@needs_elkai
def test_a_child_that_never_ends_is_killed_and_its_last_tour_answers(tmp_path, monkeypatch):
    """The child writes a tour and then hangs: the solve returns that tour (the child is
    killed at the deadline), read back as a path from start."""
    import orderbench.solvers.tsp.lkh as lkh

    body = ("tour = list(range(m, 0, -1))\n"  # 1-based: the dummy (m) first, then n-1..1
            "open(os.path.join(job_dir, 'best.tour'), 'w').write(' '.join(map(str, tour)))\n"
            "time.sleep(600)\n")
    monkeypatch.setattr(lkh, "WORKER", _fake_worker(tmp_path, body))
    d = euclidean(12, 4)
    t0 = time.perf_counter()
    res = solve_tsp_lkh(d, 0, time_limit_s=0.5, seed=0)
    assert time.perf_counter() - t0 < 60  # a hang guard, not a timing target
    assert res.order == tuple(range(12)) and "fallback" not in res.stats
    assert res.length == pytest.approx(order_length(d, res.order, 0))


@needs_elkai
def test_no_tour_from_the_child_falls_back_to_nearest_neighbour(tmp_path, monkeypatch):
    """A child that dies without a tour (or writes a broken one) gives the
    nearest-neighbour path, flagged in the stats."""
    import orderbench.solvers.tsp.lkh as lkh
    from orderbench.solvers.tsp.construct import nearest_neighbour

    monkeypatch.setattr(lkh, "WORKER", _fake_worker(
        tmp_path, "open(os.path.join(job_dir, 'best.tour'), 'w').write('1 2 2')\n"
                  "sys.exit(3)\n"))
    d = euclidean(12, 5)
    res = solve_tsp_lkh(d, 0, time_limit_s=5, seed=0)
    assert res.stats["fallback"] == "nearest-neighbour"
    assert res.order == nearest_neighbour(d, 0).order


@needs_elkai
def test_every_slice_tour_is_reported_and_the_last_is_returned():
    """With a reporter, the incumbents are valid paths from start with their lengths,
    decreasing, and the returned path is no longer than the last one reported."""
    from orderbench.progress import Progress
    from orderbench.solvers.kit.anytime import AnytimeReporter
    from orderbench.solvers.no_propagation.base import path_solution

    d = euclidean(300, 6)
    seen: list[tuple[int, ...]] = []
    reporter = AnytimeReporter(Progress(), lambda order: seen.append(order) or path_solution(order))
    res = solve_tsp_lkh(d, 0, time_limit_s=3, seed=1, reporter=reporter)
    assert is_permutation(res.order, 300) and res.order[0] == 0
    for order in seen:
        assert order[0] == 0 and is_permutation(order, 300)
    lengths = [order_length(d, o, 0) for o in seen]
    assert lengths == sorted(lengths, reverse=True)
    assert not seen or res.length <= lengths[-1] + 1e-9
