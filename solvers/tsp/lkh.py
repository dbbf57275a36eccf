"""LKH-3 (Helsgaun) through the ``elkai`` package, on the TSP core.

What LKH needs, and how it gets it:

- **A symmetric problem.**  An open path from ``start`` becomes a closed tour on n + 1
  nodes: a dummy node joined to ``start`` at cost 0 and to every other node at cost
  ``W = max cost + 1`` (integer units).  Every tour uses two dummy edges, so one that
  keeps the dummy next to ``start`` costs ``path + W`` and one that does not costs
  ``H + 2W`` for a Hamiltonian path H from x to y; cutting H at ``start`` and joining x
  to y gives a tour of the first kind that is shorter by at least ``W - d(x, y) > 0``.
  Hence every optimal tour keeps the dummy next to
  ``start``; should LKH ever return one that does not, the path is read off it by
  cutting the tour at ``start``.  A zero column (the usual ATSP trick for open paths)
  is avoided: LKH would turn the asymmetric matrix into a 2n-node
  symmetric one and run several times slower.  LKH's ``FIXED_EDGES_SECTION`` would
  force the edge directly, but elkai 2.0.1 crashes on it (segmentation fault).
- **Integer costs.**  Distances are multiplied by ``scale = COST_UNITS / max(dist)``
  and rounded, so each arc is off by at most ``0.5 / scale`` and a path of n - 1 arcs by
  at most ``(n - 1) * max(dist) / (2 * COST_UNITS) = 5e-9 * (n - 1) * max(dist)``.  On
  a metric matrix a Hamiltonian path is at least ``max(dist)`` long, so **the rounding
  error of a whole path is below 5e-9 * n of its length** (5e-6 at n = 1000).  LKH
  multiplies costs by its ``PRECISION`` parameter in 32-bit integers (at the default 100
  a largest cost of 6e7 already failed an assertion in LinKernighan.c and aborted the
  process); ``PRECISION = 1`` keeps every cost below 1e8 + 1, far from 2^31, while tour
  lengths are 64-bit.  The length reported is always recomputed in float64 from ``dist``.
- **Candidates.**  LKH keeps as candidates of a node its ``MAX_CANDIDATES = 5``
  alpha-nearest edges, but only those whose alpha-value is at most ``EXCESS`` times the
  1-tree bound; LKH's default ``EXCESS = 1 / DIMENSION`` allows about one average edge
  length.  Meeting points are not uniform: ``uniform-n1000-s2`` has a chain of outlying
  points (tens to hundreds of average edges apart), and every non-tree edge at them has
  an alpha-value far above that cap, so they kept only their 1-tree edges and LKH could
  not make the 2-opt move that reorders the chain: every seed, 10 s or 300 trials, with
  or without the dummy node, at any integer scale and with up to 12 candidates ended
  1.09 % above the best known path.  With ``EXCESS = 1`` (no cap: the five
  alpha-nearest) it finds the best known path.
- **Time.**  LKH stops a run at ``TIME_LIMIT`` seconds of search, checked before every
  trial and measured by LKH's own clock (CPU time, which runs slower than the wall clock
  on a loaded machine).  The preprocessing before the first trial (reading the matrix,
  the subgradient ascent for alpha candidates: about 1.8 CPU seconds at n = 1000, see
  :data:`PREPROCESS_CPU_S`) cannot be interrupted, nor can the call be stopped from
  Python (elkai holds the GIL); ``TOTAL_TIME_LIMIT``, which includes it, is not used
  because when it runs out before the first trial LKH returns no tour.  The search time
  given to LKH is the budget left after building the problem text, times
  :data:`LKH_CLOCK_SHARE` and the share of a CPU the process got while building it (so
  LKH's CPU seconds roughly match the wall clock left), minus the estimated
  preprocessing, split over the runs, and at least :data:`MIN_SEARCH_S`.  So a limit
  shorter than the preprocessing is overrun; the harness's watchdog applies.  When the limit runs out before LKH's first trial, LKH
  returns no tour and the answer is the nearest-neighbour path (``stats["fallback"]``).
"""

from __future__ import annotations

import logging
import time

import numpy as np
from numpy.typing import NDArray

from orderbench.solvers.kit.integer_costs import scale_to_integers

from orderbench.solvers.tsp.construct import nearest_neighbour
from orderbench.solvers.tsp.held_karp import held_karp
from orderbench.solvers.tsp.tours import (
    TspResult,
    check_distance_matrix,
    check_start,
    order_length,
    rotate_tour,
)

log = logging.getLogger(__name__)

#: Integer units of the largest distance (see the module docstring for the bound).
COST_UNITS = 100_000_000
#: Below this many nodes Held-Karp answers (exact, instant); LKH needs at least 3 nodes.
SMALL_N = 8
#: Share of the remaining wall-clock budget given to LKH's own time limit.
LKH_CLOCK_SHARE = 0.9
#: LKH's preprocessing (reading the matrix, subgradient ascent, candidate sets) in CPU
#: seconds, about ``PREPROCESS_CPU_S * (m / 1000) ** 3`` for m nodes: measured 0.04 s at
#: m = 201, 0.8 s at m = 784 and 1.8 s at m = 1003 on the project's 2-core machine.
PREPROCESS_CPU_S = 1.8
#: LKH's ``EXCESS``: candidate edges may have alpha-values up to this times the 1-tree
#: bound (LKH's default 1 / DIMENSION starves outlying nodes of candidates; see the
#: module docstring, "Candidates").
EXCESS = 1.0
#: The least search time (LKH CPU seconds) LKH is given: it checks its limit before every
#: trial, so a limit shorter than building the initial tour gives no tour at all.  At 0.05 s
#: a 1000-node run under load returned none; 0.5 s is about 100 trials at n = 1000.
MIN_SEARCH_S = 0.5


class LkhUnavailableError(ImportError):
    """elkai (the LKH-3 binding) is not installed."""


def integer_costs(dist: NDArray[np.float64]) -> tuple[NDArray[np.int64], float]:
    """Rounded integer costs and the scale used (see the module docstring): the kit's
    scaling with the largest cost at :data:`COST_UNITS` (LKH's 32-bit costs at precision 1)."""
    scaled = scale_to_integers(dist, max_arc_units=COST_UNITS)
    return scaled.costs, scaled.scale


def lkh_matrix(costs: NDArray[np.int64], start: int | None) -> NDArray[np.int64]:
    """The symmetric integer matrix LKH solves: ``costs``, plus the dummy for an open path."""
    if start is None:
        return costs
    n = costs.shape[0]
    out = np.empty((n + 1, n + 1), dtype=np.int64)
    out[:n, :n] = costs
    w = int(costs.max()) + 1 if costs.size else 1
    out[n, :] = w
    out[:, n] = w
    out[n, start] = out[start, n] = 0
    out[n, n] = 0
    return out


def problem_text(matrix: NDArray[np.int64]) -> str:
    """The TSPLIB text of a symmetric explicit problem (elkai takes only FULL_MATRIX)."""
    m = matrix.shape[0]
    rows = "\n".join(" ".join(map(str, row)) for row in matrix.tolist())
    return (f"TYPE : TSP\nDIMENSION : {m}\nEDGE_WEIGHT_TYPE : EXPLICIT\n"
            f"EDGE_WEIGHT_FORMAT : FULL_MATRIX\nEDGE_WEIGHT_SECTION\n{rows}\nEOF\n")


def lkh_parameters(*, seed: int, runs: int, max_trials: int | None,
                   time_limit_s: float) -> str:
    """LKH's parameter text (one run of at most ``max_trials`` trials by default)."""
    lines = ["PROBLEM_FILE = :stdin:", f"RUNS = {runs}", "PRECISION = 1", "TRACE_LEVEL = 0",
             # LKH treats SEED = 0 as "seed from the clock": map every seed to 1..2^31-1.
             f"SEED = {int(seed) % 2_147_483_647 + 1}",
             # TIME_LIMIT starts after the preprocessing; LKH checks it before every
             # trial, so a limit of 0 (or a TOTAL_TIME_LIMIT that the preprocessing
             # uses up) gives no tour at all.
             f"TIME_LIMIT = {max(time_limit_s, MIN_SEARCH_S):.3f}",
             # No cap on the alpha-value of a candidate edge (module docstring,
             # "Candidates"): MAX_CANDIDATES alone chooses them.
             f"EXCESS = {EXCESS:g}"]
    if max_trials is not None:
        lines.append(f"MAX_TRIALS = {int(max_trials)}")
    return "\n".join(lines) + "\n"


def _open_path(tour: list[int], start: int, n: int) -> tuple[int, ...]:
    """The open path from ``start`` in a tour on n + 1 nodes (dummy ``n``)."""
    k = tour.index(n)
    rotated = tour[k + 1:] + tour[:k]  # the n real nodes, the dummy's neighbours at the ends
    if rotated[0] == start:
        return tuple(rotated)
    if rotated[-1] == start:
        return tuple(reversed(rotated))
    # Not an optimal-shape tour (see the module docstring): cut it at start instead.
    k = rotated.index(start)
    return tuple(rotated[k:] + rotated[:k])


def solve_tsp_lkh(
    dist: NDArray[np.float64],
    start: int | None = 0,
    *,
    time_limit_s: float,
    seed: int,
    runs: int = 1,
    max_trials: int | None = None,
) -> TspResult:
    """Open path from ``start`` (closed tour for None) by LKH-3 through elkai.

    Parameters
    ----------
    dist : ndarray, shape (n, n)
        Symmetric float64 distances.
    start : int or None
        Fixed first node, or None for a closed tour (from node 0).
    time_limit_s : float
        Wall-clock budget; LKH may overrun it by its preprocessing (module docstring).
    seed : int
        LKH's random seed.
    runs : int
        LKH runs (restarts); the best tour is kept.
    max_trials : int, optional
        Trials per run (LKH's default: the number of nodes).  With it, and a time limit
        that is not reached, the result depends on the seed only.

    Returns
    -------
    TspResult
        Never proven optimal (except for n < :data:`SMALL_N`, solved by Held-Karp); the
        stats record the scale and LKH's integer length.

    Raises
    ------
    LkhUnavailableError
        When elkai is not installed.
    """
    t0 = time.perf_counter()
    d = check_distance_matrix(dist)
    n = d.shape[0]
    check_start(n, start)
    if runs < 1:
        raise ValueError(f"runs must be >= 1, got {runs}")
    if max_trials is not None and max_trials < 1:
        raise ValueError(f"max_trials must be >= 1, got {max_trials}")
    if n < SMALL_N:
        exact = held_karp(d, start)
        return TspResult(exact.order, exact.length, exact.lower_bound, True, {})
    try:
        from elkai import _elkai
    except ImportError:
        raise LkhUnavailableError("the lkh solver needs elkai: pip install 'orderbench[lkh]'") \
            from None
    cpu0 = time.process_time()
    wall0 = time.perf_counter()
    costs, scale = integer_costs(d)
    matrix = lkh_matrix(costs, start)
    text = problem_text(matrix)
    wall = time.perf_counter() - wall0
    # LKH's clock is this process's CPU time; on a loaded machine it runs slower than the
    # wall clock.  The share of CPU the process got while building the text converts the
    # remaining wall-clock budget into LKH's seconds (only when it was long enough to tell).
    cpu_share = (min(max((time.process_time() - cpu0) / wall, 0.1), 1.0)
                 if wall > 0.05 else 1.0)
    remaining = time_limit_s - (time.perf_counter() - t0)
    preprocess_cpu_s = PREPROCESS_CPU_S * (matrix.shape[0] / 1000) ** 3
    search_s = LKH_CLOCK_SHARE * cpu_share * remaining - preprocess_cpu_s
    params = lkh_parameters(seed=seed, runs=runs, max_trials=max_trials,
                            time_limit_s=search_s / runs)
    tour = [int(v) - 1 for v in _elkai.solve_problem(params, text)]
    if sorted(tour) != list(range(matrix.shape[0])):
        # LKH returns no tour when its limit runs out before the first trial.
        log.warning("LKH returned no tour within %.2f s; answering with nearest neighbour",
                    time_limit_s)
        fallback = nearest_neighbour(d, start)
        return TspResult(fallback.order, fallback.length, None, False,
                         {"fallback": "nearest-neighbour", "scale": scale,
                          "cpu_share": cpu_share})
    order = rotate_tour(tour, 0) if start is None else _open_path(tour, start, n)
    length = order_length(d, order, start)
    idx = np.asarray(order, dtype=np.int64)
    int_length = int(costs[idx[:-1], idx[1:]].sum()) + (int(costs[idx[-1], idx[0]])
                                                        if start is None else 0)
    return TspResult(order, length, None, False,
                     {"scale": scale, "length_scaled": int_length, "cpu_share": cpu_share,
                      "lkh_s": round(time.perf_counter() - t0, 4)})
