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
- **Time.**  LKH stops at ``TIME_LIMIT`` only between trials and on its own clock (the
  process's CPU time, slower than the wall clock on a loaded machine by a factor that
  changes while it runs); its preprocessing (reading the matrix, the subgradient ascent
  for alpha candidates: about 1.6 CPU s at n = 1000, :data:`PREPROCESS_CPU_S`) cannot be
  interrupted, and elkai holds the GIL.  One call sized from the CPU share measured
  beforehand ended 0.5-1.2 s past a 10 s limit at load 5 (and 1-2 s short at other
  times).  So LKH runs in a child process (:mod:`~orderbench.solvers.tsp.lkh_worker`) in
  slices that resume from the best tour and LKH's saved node penalties, writing the
  tour after each; this process waits for the child until the deadline, kills it then,
  and answers with the last tour written.  Every call therefore returns within its
  limit (plus the child's start, tens of ms, and reading the tour back).  When the
  budget is short for the ascent (estimated at more than :data:`ASCENT_SHARE` of the CPU
  time the run is likely to get), LKH's
  ``INITIAL_PERIOD`` is shortened in proportion (at least :data:`MIN_INITIAL_PERIOD`):
  weaker candidates, but a tour in time.  When no tour arrives before the deadline the
  answer is the nearest-neighbour path (``stats["fallback"]``).  ``TOTAL_TIME_LIMIT`` is
  not used: when it runs out before the first trial LKH returns no tour.
"""

from __future__ import annotations

import importlib.util
import json
import logging
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from orderbench.solvers.kit.anytime import AnytimeReporter
from orderbench.solvers.kit.deadline import Deadline
from orderbench.solvers.kit.integer_costs import scale_to_integers

from orderbench.solvers.tsp.construct import nearest_neighbour
from orderbench.solvers.tsp.held_karp import held_karp
from orderbench.solvers.tsp.lkh_worker import LAST_SLICE_SHARE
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
#: LKH's preprocessing (reading the matrix, subgradient ascent, candidate sets) in CPU
#: seconds, about ``PREPROCESS_CPU_S * (m / 1000) ** 3`` for m nodes: measured 0.04 s at
#: m = 201, 0.8 s at m = 784 and 1.6-1.8 s at m = 1003 on the project's 2-core machine.
PREPROCESS_CPU_S = 1.8
#: Overhead of a later slice (reading the problem and the saved penalties, building the
#: candidate sets), about ``SLICE_OVERHEAD_CPU_S * (m / 1000) ** 2`` CPU seconds until the
#: child measures it: 0.12-0.14 s at m = 1002.
SLICE_OVERHEAD_CPU_S = 0.15
#: Shortest ascent period LKH is given when the budget is short (LKH's default
#: ``INITIAL_PERIOD`` is max(m / 2, 100); 30 took pr1002's first tour from 1.6 to 0.4 CPU s).
MIN_INITIAL_PERIOD = 30
#: Most of a run's (estimated) CPU time that LKH's ascent may take before its period is
#: cut.  Alpha candidates from a shortened ascent are weaker: on pr1002 with 10 s at load
#: 5 (about 3 CPU s) half the budget (period 380) ended 0.2 % above the optimum, where the
#: full ascent finds it; so the ascent is cut only when it would leave little time.
ASCENT_SHARE = 0.8
#: LKH's ``EXCESS``: candidate edges may have alpha-values up to this times the 1-tree
#: bound (LKH's default 1 / DIMENSION starves outlying nodes of candidates; see the
#: module docstring, "Candidates").
EXCESS = 1.0
#: The least search time (LKH CPU seconds) of the first slice: LKH checks its limit
#: before every trial, so a limit shorter than building the first tour gives no tour at
#: all (at 0.05 s a 1000-node run under load returned none).
MIN_SEARCH_S = 0.5
#: Seconds between two looks at the child's tour file (for anytime reports).
POLL_S = 0.05
#: The child process (run as a script: standard library and elkai only).
WORKER = Path(__file__).with_name("lkh_worker.py")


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


def lkh_parameters(*, runs: int, initial_period: int | None = None) -> str:
    """LKH's parameter text without ``SEED``, ``TIME_LIMIT``, ``MAX_TRIALS`` and the file
    names, which the child (:mod:`~orderbench.solvers.tsp.lkh_worker`) adds per slice."""
    lines = ["PROBLEM_FILE = :stdin:", f"RUNS = {runs}", "PRECISION = 1", "TRACE_LEVEL = 0",
             # No cap on the alpha-value of a candidate edge (module docstring,
             # "Candidates"): MAX_CANDIDATES alone chooses them.
             f"EXCESS = {EXCESS:g}"]
    if initial_period is not None:
        lines.append(f"INITIAL_PERIOD = {int(initial_period)}")
    return "\n".join(lines) + "\n"


def ascent_plan(m: int, budget_cpu_s: float) -> tuple[int | None, float]:
    """LKH's ``INITIAL_PERIOD`` (None: LKH's default) and the estimated CPU seconds of the
    first slice's preprocessing, for ``m`` nodes and a run of ``budget_cpu_s``.

    The ascent runs about ``INITIAL_PERIOD`` steps before its period halves, so its cost is
    taken as proportional to the period (LKH's default max(m / 2, 100)); when the default
    would take more than :data:`ASCENT_SHARE` of the run's CPU budget, the period is cut
    in proportion, to at least :data:`MIN_INITIAL_PERIOD`.
    """
    default_period = max(m // 2, 100)
    full = PREPROCESS_CPU_S * (m / 1000) ** 3
    if full <= ASCENT_SHARE * budget_cpu_s:
        return None, full
    period = max(MIN_INITIAL_PERIOD,
                 int(default_period * ASCENT_SHARE * budget_cpu_s / full))
    if period >= default_period:
        return None, full
    reading = SLICE_OVERHEAD_CPU_S * (m / 1000) ** 2
    return period, reading + (full - reading) * period / default_period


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
    reporter: AnytimeReporter | None = None,
) -> TspResult:
    """Open path from ``start`` (closed tour for None) by LKH-3 through elkai.

    Parameters
    ----------
    dist : ndarray, shape (n, n)
        Symmetric float64 distances.
    start : int or None
        Fixed first node, or None for a closed tour (from node 0).
    time_limit_s : float
        Wall-clock budget: the child running LKH is stopped at it (module docstring,
        "Time"); the call returns within it plus tens of milliseconds.
    seed : int
        LKH's random seed.
    runs : int
        LKH runs (restarts); the best tour is kept.
    max_trials : int, optional
        Trials per run (LKH's default: the number of nodes), in one slice.  With it, and
        a time limit that is not reached, the result depends on the seed only.
    reporter : AnytimeReporter, optional
        Anytime reporting (docs/spec.md §10): the tour of every slice that improved on
        the last, as an order like :attr:`TspResult.order` with its float64 length.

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
    deadline = Deadline(time_limit_s)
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
    if importlib.util.find_spec("elkai") is None:
        raise LkhUnavailableError("the lkh solver needs elkai: pip install 'orderbench[lkh]'")
    cpu0 = time.process_time()
    wall0 = time.perf_counter()
    costs, scale = integer_costs(d)
    matrix = lkh_matrix(costs, start)
    text = problem_text(matrix)
    wall = time.perf_counter() - wall0
    # The share of CPU the process got while building the text: the child's first guess
    # of how LKH's CPU seconds relate to the wall clock (when it was long enough to tell).
    cpu_share = (min(max((time.process_time() - cpu0) / wall, 0.1), 1.0)
                 if wall > 0.05 else 1.0)
    m = matrix.shape[0]
    best: list[int] | None = None
    with tempfile.TemporaryDirectory(prefix="orderbench-lkh-") as tmp:
        for run in range(runs):
            job_dir = Path(tmp) / f"run{run}"
            job_dir.mkdir()
            if run > 0 and (Path(tmp) / "run0" / "lkh.pi").exists():
                # The ascent's penalties do not depend on the run: later runs skip it.
                shutil.copy(Path(tmp) / "run0" / "lkh.pi", job_dir / "lkh.pi")
            run_end_s = deadline.start_s + deadline.time_limit_s * (run + 1) / runs
            tour = _run_worker(job_dir, text, m, seed=seed + 1000 * run,
                               run_end_s=run_end_s, cpu_share=cpu_share,
                               max_trials=max_trials, first_run=run == 0,
                               on_tour=None if reporter is None else
                               lambda t: reporter.improved(*_order_and_length(d, t, start, n)),
                               should_stop=None if reporter is None else
                               lambda: reporter.should_stop(0))
            if tour is not None:
                if best is None or _tour_cost(matrix, tour) < _tour_cost(matrix, best):
                    best = tour
    if best is None:
        log.warning("LKH returned no tour within %.2f s; answering with nearest neighbour",
                    time_limit_s)
        fallback = nearest_neighbour(d, start)
        return TspResult(fallback.order, fallback.length, None, False,
                         {"fallback": "nearest-neighbour", "scale": scale,
                          "cpu_share": cpu_share})
    order, length = _order_and_length(d, best, start, n)
    idx = np.asarray(order, dtype=np.int64)
    int_length = int(costs[idx[:-1], idx[1:]].sum()) + (int(costs[idx[-1], idx[0]])
                                                        if start is None else 0)
    return TspResult(order, length, None, False,
                     {"scale": scale, "length_scaled": int_length, "cpu_share": cpu_share,
                      "lkh_s": round(time.perf_counter() - t0, 4)})


def _tour_cost(matrix: NDArray[np.int64], tour: list[int]) -> int:
    idx = np.asarray(tour, dtype=np.int64)
    return int(matrix[idx, np.roll(idx, -1)].sum())


def _order_and_length(d: NDArray[np.float64], tour: list[int], start: int | None,
                      n: int) -> tuple[tuple[int, ...], float]:
    """The caller's order (a tour from node 0, or the path from ``start``) of an LKH tour
    (0-based), and its float64 length on ``d``."""
    order = rotate_tour(tour, 0) if start is None else _open_path(tour, start, n)
    return order, order_length(d, order, start)


def _read_tour(path: Path, m: int) -> list[int] | None:
    """The 0-based tour of the child's tour file, or None when it holds no whole tour."""
    try:
        tour = [int(v) - 1 for v in path.read_text().split()]
    except (OSError, ValueError):
        return None
    return tour if sorted(tour) == list(range(m)) else None


def _run_worker(job_dir: Path, text: str, m: int, *, seed: int, run_end_s: float,
                cpu_share: float, max_trials: int | None, first_run: bool,
                on_tour: Callable[[list[int]], object] | None,
                should_stop: Callable[[], bool] | None = None) -> list[int] | None:
    """Run LKH's slices in a child process until it ends, ``run_end_s`` (on
    ``time.perf_counter``) or ``should_stop()`` (asked after each new tour), and return
    the last tour it wrote (0-based), or None."""
    # The child's deadline is on time.monotonic (perf_counter need not be shared between
    # processes); both are monotonic, so the offset is taken once.
    to_monotonic = time.monotonic() - time.perf_counter()
    remaining = run_end_s - time.perf_counter()
    if first_run:
        period, preprocess_cpu_s = ascent_plan(m, cpu_share * LAST_SLICE_SHARE * remaining)
    else:
        period, preprocess_cpu_s = None, SLICE_OVERHEAD_CPU_S * (m / 1000) ** 2
    (job_dir / "problem.tsp").write_text(text)
    (job_dir / "job.json").write_text(json.dumps({
        "params": lkh_parameters(runs=1, initial_period=period),
        "seed": int(seed), "deadline": run_end_s + to_monotonic, "dimension": m,
        "cpu_share": cpu_share, "preprocess_cpu_s": preprocess_cpu_s,
        "slice_overhead_cpu_s": SLICE_OVERHEAD_CPU_S * (m / 1000) ** 2,
        "first_search_s": MIN_SEARCH_S, "max_trials": max_trials}))
    best_file = job_dir / "best.tour"
    seen = None
    tour = None
    with open(job_dir / "worker.err", "wb") as err:
        proc = subprocess.Popen([sys.executable, str(WORKER), str(job_dir)],
                                stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                stderr=err)
        try:
            while True:
                left = run_end_s - time.perf_counter()
                try:
                    proc.wait(timeout=max(min(POLL_S, left), 0.0))
                    done = True
                except subprocess.TimeoutExpired:
                    done = False
                stamp = best_file.stat().st_mtime_ns if best_file.exists() else None
                if stamp is not None and stamp != seen:
                    new = _read_tour(best_file, m)
                    if new is not None:
                        seen, tour = stamp, new
                        if on_tour is not None and not done:
                            on_tour(tour)
                        if should_stop is not None and should_stop():
                            break
                if done or left <= 0:
                    break
        finally:
            if proc.poll() is None:
                proc.kill()  # the deadline: the last tour written is the answer
                proc.wait()
    if proc.returncode not in (0, -9) and tour is None:
        log.warning("the LKH child process failed (exit %s): %s", proc.returncode,
                    (job_dir / "worker.err").read_text(errors="replace")[-2000:])
    return tour
