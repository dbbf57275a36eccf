"""The threshold-sweep bound: the exact bounded DP run with a target *below* the optimum.

Derivation
    :func:`~orderbench.solvers.propagation.exact_bounded.sparse_dp` with a threshold T
    keeps only the states with ``V + h <= T`` (``h`` an admissible completion bound).
    Every prefix of a path of cost at most T passes that test, so

    - if no complete state survives (status ``exhausted``), no path costs at most T
      and ``opt`` is at least the least ``V + h`` of the pruned states (itself above T):
      a certified lower bound;
    - if one does (status ``optimal``), the sweep found the optimum itself (below T);
    - if the sweep stops at the time or memory limit, ``min(T, min over the live states
      of the last finished layer of V + h)`` is still a bound (every path cheaper than
      T crosses that layer in a live state).

    A small T prunes hard, so the sweep is fast; the schedule raises T from the best
    bound known towards the upper bound, keeping every T that was proven: the lower
    bound of an iterative-deepening (IDA*-like) search over the same DP.

Size
    The tables of ``exact-bounded``'s sweep include an ``n^2 x n x n`` pair table (8 n^4
    bytes: 50 MB at n = 50, built in ``O(n^5)``) and its sets are 63-bit masks, so it runs
    up to :data:`NARROW_MAX_N` and only where its tables are predicted to fit a quarter of
    the budget; elsewhere, up to :data:`MAX_N`, the wide sweep of :mod:`.wide_sweep` runs
    (two-word sets, no pair table: the same validity, a weaker but much cheaper ``h``).

The far-triple term
    The narrow sweep's ``h`` also takes the triple term over the K clusters farthest from
    each point (:mod:`~orderbench.solvers.propagation.exact_bounded_tables`; a maximum
    over fewer triples of uninformed clusters is still admissible).  The full triple term
    of ``exact-bounded`` (every triple) costs ``O(n^6)`` to build, 26.8 s at n = 50; K is
    the largest up to :data:`FAR_TRIPLE_MAX_K` whose table is predicted to take at most
    :data:`FAR_TRIPLE_TIME_SHARE` of the budget (:func:`far_triple_clusters`).  The wide
    sweep has no pair table to build it from, so it has no triple term.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

from numpy.typing import NDArray

from orderbench.solvers.kit.deadline import Deadline
from orderbench.solvers.propagation.common import MeetingArrays
from orderbench.solvers.propagation.bounds.wide_sweep import FAR_CLUSTERS
from orderbench.solvers.propagation.bounds.wide_sweep import MAX_N as WIDE_MAX_N
from orderbench.solvers.propagation.bounds.wide_sweep import WideTables, wide_sweep
from orderbench.solvers.propagation.exact_bounded import Tables, sparse_dp

#: Largest n of the sweep of ``exact-bounded`` (63-bit masks; its pair table is 8 n^4
#: bytes); above it the wide sweep runs (:mod:`.wide_sweep`).
NARROW_MAX_N = 60
#: Largest n the sweep is tried at (two 63-bit words per set).
MAX_N = WIDE_MAX_N
#: First threshold: this share of the way from the known bound to the upper bound.
FIRST_STEP = 0.25
#: The same for the wide sweep (n > 60), whose states grow faster with the threshold:
#: at uniform n = 100 a first step of 0.25 (threshold 0.42 of the upper bound) held 236k
#: states at layer 4 when half of a 60 s budget ran out.
WIDE_FIRST_STEP = 0.05
#: Groups of the wide sweep's first group table, and its splits: at n = 100 a 6-group
#: table takes about 6 s (load 7), and one split of 6 groups measured better than two
#: (the second costs as much sweep time as it saves) or none (clustered n = 100 seed 0,
#: 45 s: 0.275 of the best known with 6 x 1, 0.270 with 6 x 2, 0.258 with 4 x 2, 0.222
#: without groups; uniform seed 0: 0.266, 0.241 (60 s), -, 0.262).
WIDE_FIRST_GROUPS = 6
WIDE_SPLITS = 1
#: Memory the sweep may hold.
MAX_BYTES = 1.5 * 2**30
#: Relative rounding applied to every threshold reported as a bound.
ROUND_DOWN = 1e-9
#: Seconds the tables take at n = 50 (measured at load 6 on the 2-core development
#: machine): the pair table grows as n^5, the 8-group probe of the completion table as
#: n^4.  The sweep is skipped when the budget is under four times the predicted sum, so
#: that a short time limit is kept.
BASE_TABLES_S_AT_50 = 2.5
PROBE_TABLE_S_AT_50 = 3.5
#: The wide sweep's one-cluster table at n = 100 (3 s measured at load 7; its group
#: table is sized to what is left of its time share, or left out).
WIDE_TABLES_S_AT_100 = 3.0


#: The far-triple term (:mod:`~orderbench.solvers.propagation.exact_bounded_tables`): one
#: sweep at 0.55 of the best known value of uniform n = 50 seed 0 (9 x 2 groups) keeps
#: 253k live states without it, 65k with K = 16 (table built in 1.4 s), 53k with K = 30
#: (6.6 s) and 51k with every triple (K = 49, 26.8 s; load 3.5 to 3.9): K = 30 has
#: nearly all of the full term for a quarter of its build.
FAR_TRIPLE_MAX_K = 30
FAR_TRIPLE_MIN_K = 8
#: Seconds of the K = 30 table at n = 50 (measured 6.6 s at load 3.8).
FAR_TRIPLE_S_AT_50 = 6.6
#: Share of the sweep's budget the far-triple table may take.
FAR_TRIPLE_TIME_SHARE = 0.1
#: Sweeps shorter than this are too noisy to fit the growth of the sweep time.
MIN_FIT_S = 0.05
#: Share of the time left the next sweep is aimed at (it may take up to half).
AIM_SHARE = 0.3


def _next_target(best: float, upper_bound: float, step: float,
                 history: list[tuple[float, float]], failed_at: float, left_s: float) -> float:
    """The next threshold.  Sweep times grow about exponentially in T (the live states
    grow tenfold per few per cent of it), so with two timed proven sweeps (T_a, t_a),
    (T_b, t_b) the next T is where ``t_b exp(alpha (T - T_b))``, ``alpha`` fitted through
    both, reaches :data:`AIM_SHARE` of the time left; before that, ``best + step (UB -
    best)``.  Never more than half-way to the upper bound, nor past half-way to a threshold
    whose sweep ran out."""
    gap = upper_bound - best
    target = best + step * gap
    if len(history) >= 2:
        (ta, sa), (tb, sb) = history[-2], history[-1]
        if tb > ta and sb > sa:
            alpha = math.log(sb / sa) / (tb - ta)
            target = tb + math.log(max(AIM_SHARE * left_s / sb, 1.0)) / alpha
            target = max(target, best + 1e-3 * gap)
    target = min(target, best + 0.5 * gap)
    if math.isfinite(failed_at):
        target = min(target, best + 0.5 * (failed_at - best))
    if upper_bound - target <= 1e-6 * upper_bound:
        # Close enough: the sweep at the upper bound itself proves it (or finds better).
        target = upper_bound
    return target


def sweep_fits(n: int, budget_s: float) -> bool:
    """Whether :func:`threshold_bound` would run a sweep at this n with this budget (it
    skips the sweep when the budget is under four times the predicted table time)."""
    if n < 3 or n > MAX_N:
        return False
    return budget_s >= 4.0 * min(predicted_tables_s(n, n > NARROW_MAX_N),
                                 predicted_tables_s(n, True))


def predicted_tables_s(n: int, wide: bool = False) -> float:
    """Predicted time of the sweep's tables (pair table plus the timed group probe; the
    wide sweep has no pair table and a smaller first group table)."""
    x = n / 50.0
    if wide:
        return WIDE_TABLES_S_AT_100 * (n / 100.0) ** 4 + 0.05
    return BASE_TABLES_S_AT_50 * x ** 5 + PROBE_TABLE_S_AT_50 * x ** 4 + 0.05


def far_triple_clusters(n: int, budget_s: float) -> int:
    """K of the narrow sweep's far-triple term: the largest K <= :data:`FAR_TRIPLE_MAX_K`
    (and n - 1, where it is the full triple term) whose table is predicted to be built in
    :data:`FAR_TRIPLE_TIME_SHARE` of the sweep's budget; 0 (off) when not even
    :data:`FAR_TRIPLE_MIN_K` (or n - 1 if smaller) fits.  The build takes ``O(n^3 C(K, 3))`` steps."""
    def predicted_s(k: int) -> float:
        return FAR_TRIPLE_S_AT_50 * (n / 50.0) ** 3 * math.comb(k, 3) / math.comb(30, 3)

    for k in range(min(FAR_TRIPLE_MAX_K, n - 1), max(3, min(FAR_TRIPLE_MIN_K, n - 1)) - 1, -1):
        if predicted_s(k) <= FAR_TRIPLE_TIME_SHARE * budget_s:
            return k
    return 0


@dataclass(frozen=True)
class ThresholdOutcome:
    """Best bound, the sweeps run, and whether the last one found the optimum."""

    bound: float
    sweeps: int
    proven_optimal: bool


def threshold_bound(arrays: MeetingArrays, positions: NDArray, *, lower_bound: float,
                    upper_bound: float, deadline_s: float, seed: int = 0,
                    group_time_share: float = 0.2, max_groups: int = 16,
                    splits: int = 2, max_free_groups: int = 0,
                    wide: bool | None = None,
                    far_clusters: int = FAR_CLUSTERS,
                    far_triples: int | None = None) -> ThresholdOutcome:
    """Raise a certified bound by sweeps with thresholds between ``lower_bound`` and
    ``upper_bound`` (a verified cost) until ``deadline_s`` (``perf_counter`` time).
    Returns ``lower_bound`` unchanged when 3 <= n <= :data:`MAX_N` fails or the budget is
    under four times :func:`predicted_tables_s`.

    Each proven threshold becomes the new lower bound; the next threshold goes a share
    ``step`` of the way to the upper bound (:data:`FIRST_STEP` at first, doubled after a
    fast sweep, halved after a slow one) until two timed sweeps allow the exponential fit
    of :func:`_next_target`.  A sweep that runs out of time or memory (each gets half of
    the time left) contributes its layer bound, and the step is quartered.
    """
    n = arrays.n
    best = max(0.0, float(lower_bound))
    if n < 3 or n > MAX_N or not math.isfinite(upper_bound):
        return ThresholdOutcome(best, 0, False)
    budget_s = deadline_s - time.perf_counter()
    if wide is None:
        # The narrow sweep is the stronger where its tables fit the budget (uniform n = 50
        # seed 0, 38 s: 0.51 of the best known against 0.43 for the wide one).
        wide = n > NARROW_MAX_N or budget_s < 4.0 * predicted_tables_s(n, False)
    if budget_s < 4.0 * predicted_tables_s(n, wide):
        return ThresholdOutcome(best, 0, False)
    if wide:
        tables = WideTables.within(arrays, positions, seed=seed,
                                   time_s=group_time_share * budget_s, max_groups=max_groups,
                                   splits=WIDE_SPLITS, max_bytes=0.25 * MAX_BYTES,
                                   first_groups=WIDE_FIRST_GROUPS, far_clusters=far_clusters)

        def sweep(target: float, deadline: Deadline):
            return wide_sweep(arrays, target, deadline=deadline, max_bytes=MAX_BYTES,
                              tables=tables)
    else:
        # The k-means splits as they come: exact-bounded's choice among more starts
        # (:mod:`~orderbench.solvers.propagation.exact_bounded_splits`) did not pay here
        # (n = 50, 120 s, 9 groups, load 3: uniform seed 0 left at a 44.2 % gap with a
        # choice among 8 starts against 39.2 % without; the builds and probes cost more
        # of the short budget than the better splits save), so it is not used.
        K = far_triple_clusters(n, budget_s) if far_triples is None else int(far_triples)
        tables = Tables.within(arrays, positions, seed=seed, time_s=group_time_share * budget_s,
                               max_groups=max_groups, max_free_groups=max_free_groups,
                               splits=splits, max_bytes=0.25 * MAX_BYTES, far_triples=K)

        def sweep(target: float, deadline: Deadline):
            return sparse_dp(arrays, target, deadline=deadline, max_bytes=MAX_BYTES,
                             tables=tables)
    step = WIDE_FIRST_STEP if wide else FIRST_STEP
    sweeps = 0
    history: list[tuple[float, float]] = []
    failed_at = math.inf
    while True:
        left_s = deadline_s - time.perf_counter()
        if left_s <= 0 or upper_bound - best <= ROUND_DOWN * upper_bound:
            break
        target = _next_target(best, upper_bound, step, history, failed_at, left_s)
        sweeps += 1
        began = time.perf_counter()
        # Half of the time left per sweep: one that runs out leaves room for a lower target.
        res = sweep(target, Deadline(0.5 * left_s))
        took = time.perf_counter() - began
        if res.status == "optimal":
            return ThresholdOutcome(max(best, res.best * (1 - ROUND_DOWN)), sweeps, True)
        if res.status == "exhausted":
            # No path costs at most the target; the least V + h of the pruned states is a
            # proven bound at least the target (capped by the verified upper bound).
            proven = max(target, min(res.bound, upper_bound))
            best = max(best, proven * (1 - ROUND_DOWN))
            if proven >= upper_bound:
                return ThresholdOutcome(best, sweeps, True)
            if took >= MIN_FIT_S:
                history.append((target, took))
            # Without a fit yet: a fast sweep may step further, a slow one must step less.
            if took < 0.02 * left_s:
                step = min(0.5, 2.0 * step)
            elif took > 0.1 * left_s:
                step *= 0.5
            continue
        best = max(best, min(target, res.bound) * (1 - ROUND_DOWN))
        failed_at = min(failed_at, target)
        step *= 0.25
        if step < 1e-3:
            break
    return ThresholdOutcome(best, sweeps, False)
