"""Tours, open paths and the dummy-node reduction between them.

The TSP core works on a symmetric float64 distance matrix ``dist`` (shape (n, n)).  Two
problems are solved on it:

- the *closed tour*: a cyclic order of all n nodes, length including the return edge;
- the *open path from a fixed start*: an order starting at ``start`` that visits every node
  once and may end anywhere (problem A of docs/spec.md §2 is this on the distance matrix).

An open path from ``start`` is a closed tour on n + 1 nodes: a dummy node ``n`` joined to
``start`` by a forced edge and to every other node by an edge of equal weight, so that the
dummy's second tour neighbour is the end of the path.  :func:`dummy_matrix` builds that
matrix; the exact solvers force the ``(dummy, start)`` edge, the heuristics give the other
dummy edges a weight so large that leaving ``start`` and the dummy apart never pays.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class TspResult:
    """A TSP-core answer.

    Attributes
    ----------
    order : tuple of int
        The visiting order: a closed tour starting at node 0, or an open path starting at
        the fixed start.
    length : float
        Its length in float64 on the distance matrix (closed tours include the return edge).
    lower_bound : float or None
        A proven lower bound on the optimum, or None.
    optimal : bool
        True only when optimality is proven (``lower_bound`` then matches ``length`` up to
        the solver's tolerance).
    stats : dict
        Solver-specific counters (rounds, cuts, kicks, ...), JSON-serialisable.
    """

    order: tuple[int, ...]
    length: float
    lower_bound: float | None = None
    optimal: bool = False
    stats: dict[str, Any] = field(default_factory=dict)


def check_distance_matrix(dist: NDArray[np.float64]) -> NDArray[np.float64]:
    """``dist`` as a C-contiguous float64 square matrix with a finite, non-negative body.

    Raises
    ------
    ValueError
        For a non-square, non-finite or negative matrix.
    """
    d = np.ascontiguousarray(dist, dtype=np.float64)
    if not d.flags.writeable:  # numba's compiled signatures take writable arrays
        d = d.copy()
    if d.ndim != 2 or d.shape[0] != d.shape[1]:
        raise ValueError(f"distance matrix must be square, got shape {d.shape}")
    if not np.all(np.isfinite(d)):
        raise ValueError("distance matrix contains NaN or inf")
    if d.size and d.min() < 0:
        raise ValueError("distance matrix has negative entries")
    return d


def check_start(n: int, start: int | None) -> None:
    if start is not None and not 0 <= start < n:
        raise ValueError(f"start must be a node 0..{n - 1}, got {start}")


def tour_length(dist: NDArray[np.float64], tour: Any) -> float:
    """Length of the closed tour (with the return edge), summed with ``math.fsum``."""
    t = np.asarray(tour, dtype=np.int64)
    if t.size < 2:
        return 0.0
    return math.fsum(dist[t, np.roll(t, -1)].tolist())


def path_length(dist: NDArray[np.float64], path: Any) -> float:
    """Length of the open path (no return edge)."""
    p = np.asarray(path, dtype=np.int64)
    if p.size < 2:
        return 0.0
    return math.fsum(dist[p[:-1], p[1:]].tolist())


def order_length(dist: NDArray[np.float64], order: Any, start: int | None) -> float:
    """:func:`tour_length` for ``start=None``, :func:`path_length` otherwise."""
    return tour_length(dist, order) if start is None else path_length(dist, order)


def dummy_matrix(dist: NDArray[np.float64], start: int, other_weight: float) -> NDArray[np.float64]:
    """The (n + 1)-node matrix whose closed tours through edge (n, start) are open paths.

    ``other_weight`` is the weight of the dummy's edges to nodes other than ``start``:
    0 for exact solvers that force the (n, start) edge, a weight above any path length
    for heuristics (see :func:`dummy_penalty`).
    """
    n = dist.shape[0]
    out = np.empty((n + 1, n + 1), dtype=np.float64)
    out[:n, :n] = dist
    out[n, :] = other_weight
    out[:, n] = other_weight
    out[n, start] = out[start, n] = 0.0
    out[n, n] = 0.0
    return out


def dummy_penalty(dist: NDArray[np.float64]) -> float:
    """A dummy-edge weight larger than any Hamiltonian path on ``dist``.

    A tour on :func:`dummy_matrix` that keeps the dummy next to ``start`` uses one
    penalty edge; one that does not uses two and is longer than every tour that does.
    """
    n = dist.shape[0]
    return float(n * (dist.max() if dist.size else 0.0) + 1.0)


def tour_to_path(tour: Any, start: int, dummy: int) -> tuple[int, ...]:
    """The open path from ``start`` read off a closed tour in which ``dummy`` neighbours it.

    Raises
    ------
    ValueError
        If the dummy is not next to ``start`` in the tour.
    """
    t = [int(v) for v in tour]
    m = len(t)
    k = t.index(start)
    before, after = t[(k - 1) % m], t[(k + 1) % m]
    if after == dummy:  # walk away from the dummy
        t = t[::-1]
        k = m - 1 - k
    elif before != dummy:
        raise ValueError("the dummy node is not adjacent to the start in this tour")
    rotated = t[k:] + t[:k]
    assert rotated[-1] == dummy
    return tuple(rotated[:-1])


def path_to_tour(path: Any, dummy: int) -> NDArray[np.int64]:
    """The closed tour on the dummy matrix that corresponds to an open path."""
    return np.array([*[int(v) for v in path], dummy], dtype=np.int64)


def rotate_tour(tour: Any, first: int = 0) -> tuple[int, ...]:
    """The closed tour as a tuple starting at node ``first``."""
    t = [int(v) for v in tour]
    k = t.index(first)
    return tuple(t[k:] + t[:k])


def is_permutation(order: Any, n: int) -> bool:
    o = np.asarray(order, dtype=np.int64)
    return o.shape == (n,) and np.array_equal(np.sort(o), np.arange(n))


def tour_from_edges(m: int, ei: NDArray[np.int64], ej: NDArray[np.int64]) -> NDArray[np.int64]:
    """The tour (from node 0) of a Hamiltonian cycle given as its m edges ``(ei[k], ej[k])``."""
    adj: list[list[int]] = [[] for _ in range(m)]
    for a, b in zip(ei.tolist(), ej.tolist()):
        adj[a].append(b)
        adj[b].append(a)
    order = [0]
    prev, cur = -1, 0
    for _ in range(m - 1):
        nxt = adj[cur][0] if adj[cur][0] != prev else adj[cur][1]
        order.append(nxt)
        prev, cur = cur, nxt
    return np.array(order, dtype=np.int64)
