"""Separation of subtour-elimination constraints ``x(delta(S)) >= 2``.

On an integer point the violated sets are the connected components of the chosen edges.
On a fractional LP point the support graph is first split into connected components (each
gives a cut of value 0); when it is connected, Stoer-Wagner's minimum-cut algorithm runs,
and every *cut of the phase* below 2 -- not only the global minimum -- is returned, so one
round adds many cuts.  The Stoer-Wagner kernel is compiled with numba (O(n^3) scalar
loops; about 10 ms at n = 200).

References
----------
M. Stoer and F. Wagner, "A simple min-cut algorithm", J. ACM 44(4), 1997.
M. Padberg and G. Rinaldi, "A branch-and-cut algorithm for the resolution of large-scale
symmetric traveling salesman problems", SIAM Review 33(1), 1991.
"""

from __future__ import annotations

import numba as nb
import numpy as np
from numpy.typing import NDArray
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

#: A cut is reported when its value is below ``2 - CUT_VIOLATION``.
CUT_VIOLATION = 1e-6


@nb.njit("boolean[:, :](float64[:, ::1], float64)", cache=True, nogil=True)
def _phase_cuts(weights, threshold):
    m = weights.shape[0]
    w = weights.copy()
    group = np.arange(m)
    active = np.ones(m, dtype=np.bool_)
    out = np.zeros((max(m - 1, 1), m), dtype=np.bool_)
    found = 0
    key = np.empty(m)
    in_a = np.zeros(m, dtype=np.bool_)
    for _phase in range(m - 1):
        first = -1
        for v in range(m):
            if active[v]:
                first = v
                break
        for v in range(m):
            in_a[v] = False
            key[v] = w[first, v]
        in_a[first] = True
        prev = first
        last = first
        cut_value = 0.0
        while True:
            best = -1
            best_key = -1.0
            for v in range(m):
                if active[v] and not in_a[v] and key[v] > best_key:
                    best_key = key[v]
                    best = v
            if best < 0:
                break
            prev = last
            last = best
            cut_value = best_key
            in_a[best] = True
            for v in range(m):
                if active[v] and not in_a[v]:
                    key[v] += w[best, v]
        if cut_value < threshold:
            for v in range(m):
                out[found, v] = group[v] == last
            found += 1
        # Merge ``last`` into ``prev``.
        for v in range(m):
            w[prev, v] += w[last, v]
            w[v, prev] = w[prev, v]
        w[prev, prev] = 0.0
        active[last] = False
        for v in range(m):
            if group[v] == last:
                group[v] = prev
    return out[:found]


def components(m: int, ei: NDArray[np.int64], ej: NDArray[np.int64]) -> list[NDArray[np.bool_]]:
    """Connected components of the graph with edges (ei, ej) as boolean masks."""
    g = coo_matrix((np.ones(len(ei)), (ei, ej)), shape=(m, m))
    count, labels = connected_components(g, directed=False)
    return [labels == k for k in range(count)]


def normalise(cut: NDArray[np.bool_]) -> NDArray[np.bool_]:
    """The side of a cut that does not contain node 0 (both sides give the same constraint)."""
    return ~cut if cut[0] else cut


def min_cut_seconds(m: int) -> float:
    """Rough time of one Stoer-Wagner run on m nodes (measured: 2.6 s at m = 1000)."""
    return 3.0 * (m / 1000.0) ** 3


def separate_fractional(m: int, ei: NDArray[np.int64], ej: NDArray[np.int64],
                        x: NDArray[np.float64], *, heuristics_first: bool = False,
                        exact: bool = True) -> list[NDArray[np.bool_]]:
    """Subtour constraints violated by the LP point ``x`` on edges (ei, ej).

    Parameters
    ----------
    heuristics_first : bool
        Try components of the heavy edges (x >= 1 and x >= 0.5) before Stoer-Wagner and
        return their violated sets if there are any.  Faster per round on large graphs;
        on small ones the many phase cuts of Stoer-Wagner make a stronger pool.
    exact : bool
        Run Stoer-Wagner when nothing cheaper is violated; with False an empty answer does
        not prove that no subtour constraint is violated.

    Returns
    -------
    list of ndarray of bool
        Distinct node sets S (not containing node 0) with ``x(delta(S)) < 2``.
    """
    keep = x > 1e-9
    ei, ej, x = ei[keep], ej[keep], x[keep]
    comps = components(m, ei, ej)
    if len(comps) > 1:
        return [normalise(c) for c in comps if not c[0]] or [normalise(comps[0])]
    # Cheap candidates: components of the heavy edges.  Stoer-Wagner is O(n^3) (2.6 s at
    # n = 1000), so on large graphs it runs only when these find nothing.
    if heuristics_first or not exact:
        heuristic: list[NDArray[np.bool_]] = []
        for threshold in (1.0 - 1e-6, 0.5):
            heavy = x >= threshold
            for c in components(m, ei[heavy], ej[heavy]):
                if 1 < c.sum() < m - 1:
                    heuristic.append(c)
        found = _violated_distinct(heuristic, ei, ej, x)
        if found or not exact:
            return found
    w = np.zeros((m, m))
    np.add.at(w, (ei, ej), x)
    np.add.at(w, (ej, ei), x)
    return _violated_distinct(list(_phase_cuts(w, 2.0 - CUT_VIOLATION)), ei, ej, x)


def _violated_distinct(candidates: list[NDArray[np.bool_]], ei: NDArray[np.int64],
                       ej: NDArray[np.int64], x: NDArray[np.float64]) -> list[NDArray[np.bool_]]:
    """The candidate sets whose cut value on (ei, ej, x) is below 2, without repeats."""
    seen: set[bytes] = set()
    out = []
    for row in candidates:
        c = normalise(row)
        if not c.any() or c.all():
            continue
        if x[c[ei] != c[ej]].sum() >= 2.0 - CUT_VIOLATION:
            continue
        key = np.packbits(c).tobytes()
        if key not in seen:
            seen.add(key)
            out.append(c)
    return out
