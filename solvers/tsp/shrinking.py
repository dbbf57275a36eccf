"""Exact subtour separation on a shrunk support graph (Padberg-Rinaldi shrinking).

Stoer-Wagner is O(m^3) on the support graph: 2.6 s at m = 1000, too slow to run every
round at the root and at every node of a tree.  Before it runs, every edge with
``x_e = 1`` is contracted.  This keeps every violated subtour constraint findable: if S
separates the ends u, v of such an edge (u in S), then ``S + v`` has cut value
``x(delta(S)) + x(delta(v)) - 2 x(v, S) <= x(delta(S))`` because ``x(delta(v)) = 2`` and
``x(v, S) >= x_uv = 1`` -- so some minimum cut never splits an edge at 1, and minimum cuts
of the contracted graph are minimum cuts of the original one.  On LP points of the subtour
relaxation most edges are at 1, and the graph typically shrinks to a fifth of its nodes
(a hundred times less Stoer-Wagner work).

References
----------
M. Padberg and G. Rinaldi, "Facet identification for the symmetric traveling salesman
polytope", Math. Programming 47, 1990 (shrinking).  D. Applegate, R. Bixby, V. Chvátal,
W. Cook, *The Traveling Salesman Problem: A Computational Study*, 2006, ch. 6.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from orderbench.solvers.tsp.separation import (
    CUT_VIOLATION,
    _phase_cuts,
    components,
    normalise,
)

#: x values at least this close to 1 count as 1 for contraction (the LP's own tolerance).
ONE_TOLERANCE = 1e-9


def separate_subtours_exact(m: int, ei: NDArray[np.int64], ej: NDArray[np.int64],
                            x: NDArray[np.float64]) -> list[NDArray[np.bool_]]:
    """Violated subtour constraints of the point ``x`` on edges (ei, ej), found exactly.

    Parameters
    ----------
    m : int
        Number of nodes.
    ei, ej : ndarray of int
        Edge ends.
    x : ndarray of float
        Edge values (a point with ``x(delta(v)) = 2`` for every node v).

    Returns
    -------
    list of ndarray of bool
        Distinct node sets S (not containing node 0) with ``x(delta(S)) < 2``; empty only
        when no subtour constraint is violated (by more than ``CUT_VIOLATION``).
    """
    keep = x > 1e-9
    ei, ej, x = ei[keep], ej[keep], x[keep]
    comps = components(m, ei, ej)
    if len(comps) > 1:
        return [normalise(c) for c in comps if not c[0]] or [normalise(comps[0])]
    ones = x >= 1.0 - ONE_TOLERANCE
    groups = components(m, ei[ones], ej[ones])
    label = np.empty(m, dtype=np.int64)
    for k, g in enumerate(groups):
        label[g] = k
    k = len(groups)
    if k <= 1:
        return []
    la, lb = label[ei], label[ej]
    between = la != lb
    # A group of nodes joined by edges at 1 has x(delta(U)) <= 2; the argument above needs
    # it to equal 2, and a group below 2 is itself a violated set.
    boundary = np.bincount(la[between], x[between], k) + np.bincount(lb[between], x[between], k)
    violated_groups = [groups[g] for g in np.nonzero(boundary < 2.0 - CUT_VIOLATION)[0]]
    if violated_groups:
        return _distinct(violated_groups, ei, ej, x)
    w = np.zeros((k, k))
    np.add.at(w, (la[between], lb[between]), x[between])
    np.add.at(w, (lb[between], la[between]), x[between])
    shrunk = _phase_cuts(w, 2.0 - CUT_VIOLATION)
    return _distinct([row[label] for row in shrunk], ei, ej, x)


def _distinct(candidates: list[NDArray[np.bool_]], ei: NDArray[np.int64], ej: NDArray[np.int64],
              x: NDArray[np.float64]) -> list[NDArray[np.bool_]]:
    """The violated candidate sets, normalised (without node 0) and without repeats."""
    seen: set[bytes] = set()
    out = []
    for row in candidates:
        s = normalise(row)
        if not s.any() or s.all():
            continue
        if x[s[ei] != s[ej]].sum() >= 2.0 - CUT_VIOLATION:
            continue
        key = np.packbits(s).tobytes()
        if key not in seen:
            seen.add(key)
            out.append(s)
    return out
