"""Exact shortest paths for a point among open disc obstacles (the tangent graph).

A shortest path in the plane minus a union of open discs consists of straight segments
tangent to the discs (or ending at start/goal) and arcs along disc boundaries.  The
*tangent graph* has a node for every such tangent point, an edge for every tangent segment
that meets no open disc, and an edge for every boundary arc between consecutive tangent
points on one circle that no other disc covers; its shortest path (Dijkstra, networkx) is
the exact shortest path.  Overlapping discs are allowed: a corner where two circles cross
is never on a shortest path (the free space is convex there), and boundary pieces inside
another disc are not traversable.  Paths may touch the discs (they are open).

Size: m discs give up to 4 m (m - 1) / 2 bitangents plus 4 m start/goal tangents, each
tested against all m discs, so building costs O(m^3) vectorised work; fine up to a few
hundred discs (n of about 20 agents).

References
----------
J.-C. Latombe, *Robot Motion Planning*, 1991 (visibility and tangent graphs).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Literal

import networkx as nx
import numpy as np
from numpy.typing import ArrayLike, NDArray

#: A path may touch a disc: a point at distance ``R (1 - this)`` from its centre still
#: counts as outside (tangent segments are tangent only up to rounding).
RELATIVE_CONTACT_TOLERANCE = 1e-9

TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class PathPiece:
    """One piece of a path in the plane: a straight segment or a circular arc.

    Attributes
    ----------
    kind : {"segment", "arc"}
    start, end : ndarray, shape (2,)
    length : float
    centre : ndarray or None
        Arc centre (arcs only).
    radius : float or None
    start_angle : float or None
        Polar angle of ``start`` about ``centre``.
    sweep : float or None
        Signed angle swept (positive = counter-clockwise).
    """

    kind: Literal["segment", "arc"]
    start: NDArray[np.float64]
    end: NDArray[np.float64]
    length: float
    centre: NDArray[np.float64] | None = None
    radius: float | None = None
    start_angle: float | None = None
    sweep: float | None = None

    def sample(self, count: int) -> NDArray[np.float64]:
        """``count >= 2`` points from start to end, evenly spaced along the piece."""
        t = np.linspace(0.0, 1.0, max(int(count), 2))
        if self.kind == "segment":
            return self.start[None, :] + t[:, None] * (self.end - self.start)[None, :]
        assert self.centre is not None and self.radius is not None
        assert self.start_angle is not None and self.sweep is not None
        a = self.start_angle + t * self.sweep
        return self.centre[None, :] + self.radius * np.column_stack([np.cos(a), np.sin(a)])

    def to_dict(self) -> dict[str, object]:
        doc: dict[str, object] = {"kind": self.kind, "start": self.start.tolist(),
                                  "end": self.end.tolist(), "length": self.length}
        if self.kind == "arc":
            assert self.centre is not None
            doc.update(centre=self.centre.tolist(), radius=self.radius,
                       start_angle=self.start_angle, sweep=self.sweep)
        return doc


@dataclass(frozen=True)
class DiscPath:
    """Result of :func:`shortest_path_among_discs`: pieces, or None when unreachable."""

    pieces: tuple[PathPiece, ...] | None
    length: float | None
    graph_nodes: int
    graph_edges: int

    @property
    def found(self) -> bool:
        return self.pieces is not None


def points_blocked(points: NDArray, centres: NDArray, radii: NDArray) -> NDArray[np.bool_]:
    """Which points lie inside some open disc (beyond the contact tolerance)."""
    d = np.hypot(points[:, None, 0] - centres[None, :, 0], points[:, None, 1] - centres[None, :, 1])
    return np.any(d < radii[None, :] * (1.0 - RELATIVE_CONTACT_TOLERANCE), axis=1)


def segments_free(p: NDArray, q: NDArray, centres: NDArray, radii: NDArray) -> NDArray[np.bool_]:
    """For segments ``p[k] -> q[k]``: True when the segment enters no open disc.

    Discs are tested one at a time, largest first, against the segments still free, so
    the many candidate segments that some big disc blocks are dropped early.
    """
    free = np.ones(len(p), dtype=bool)
    alive = np.arange(len(p))
    d_all = q - p
    dd_all = np.einsum("ka,ka->k", d_all, d_all)
    for m in np.argsort(-radii, kind="stable"):
        if len(alive) == 0:
            break
        a, d, dd = p[alive], d_all[alive], dd_all[alive]
        w = centres[m] - a
        with np.errstate(invalid="ignore", divide="ignore"):
            t = np.einsum("ka,ka->k", w, d) / dd
        t = np.where(dd > 0, np.clip(t, 0.0, 1.0), 0.0)
        gap = np.hypot(a[:, 0] + t * d[:, 0] - centres[m, 0], a[:, 1] + t * d[:, 1] - centres[m, 1])
        blocked = gap < radii[m] * (1.0 - RELATIVE_CONTACT_TOLERANCE)
        free[alive[blocked]] = False
        alive = alive[~blocked]
    return free


def _point_tangents(point: NDArray, centres: NDArray, radii: NDArray):
    """Tangent points from ``point`` to every disc it is outside of (or on): arrays
    (disc index, angle on the disc)."""
    v = point[None, :] - centres
    d = np.hypot(v[:, 0], v[:, 1])
    ok = np.flatnonzero(d >= radii * (1.0 - RELATIVE_CONTACT_TOLERANCE))
    base = np.arctan2(v[ok, 1], v[ok, 0])
    half = np.arccos(np.clip(radii[ok] / np.where(d[ok] > 0, d[ok], 1.0), -1.0, 1.0))
    return np.concatenate([ok, ok]), np.concatenate([base + half, base - half])


def _bitangents(centres: NDArray, radii: NDArray):
    """All outer and inner bitangents: arrays (disc a, angle on a, disc b, angle on b)."""
    m = len(radii)
    ia, ib = np.triu_indices(m, k=1)
    v = centres[ib] - centres[ia]
    D = np.hypot(v[:, 0], v[:, 1])
    ux, uy = v[:, 0] / np.where(D > 0, D, 1.0), v[:, 1] / np.where(D > 0, D, 1.0)
    parts: list[tuple[NDArray, NDArray, NDArray, NDArray]] = []
    for s in (1.0, -1.0):  # outer (s = +1), inner (s = -1)
        c = (radii[ia] - s * radii[ib]) / np.where(D > 0, D, np.inf)
        valid = (D > 0) & (np.abs(c) <= 1.0)
        sn = np.sqrt(np.clip(1.0 - c * c, 0.0, 1.0))
        for h in (1.0, -1.0):
            nx_ = ux * c - h * uy * sn
            ny_ = uy * c + h * ux * sn
            ang_a = np.arctan2(ny_, nx_)
            # The point on b is c_b + s r_b n: same direction for outer, opposite for inner.
            ang_b = ang_a if s > 0 else ang_a + math.pi
            parts.append((ia[valid], ang_a[valid], ib[valid], ang_b[valid]))
    return tuple(np.concatenate([p[k] for p in parts]) for k in range(4))


def _blocked_arcs(k: int, centres: NDArray, radii: NDArray) -> list[tuple[float, float]] | None:
    """Open angular intervals (centre angle, half-width) of circle k inside other discs;
    None when another disc covers the whole circle."""
    out = []
    for m in range(len(radii)):
        if m == k:
            continue
        v = centres[m] - centres[k]
        d = math.hypot(v[0], v[1])
        rk, rm = radii[k], radii[m]
        if d + rk <= rm * (1.0 - RELATIVE_CONTACT_TOLERANCE):
            return None
        if d >= rk + rm or d + rm <= rk:
            continue  # apart, or disc m inside disc k: circle k's boundary is untouched
        cos_half = (rk * rk + d * d - rm * rm) / (2.0 * rk * d)
        half = math.acos(max(-1.0, min(1.0, cos_half)))
        # Shrink a little: touching the other disc's boundary is allowed.
        half = max(0.0, half - RELATIVE_CONTACT_TOLERANCE)
        out.append((math.atan2(v[1], v[0]), half))
    return out


def _arc_free(a0: float, sweep: float, blocked: list[tuple[float, float]]) -> bool:
    """Whether the CCW arc from angle a0 of length ``sweep`` avoids every open interval."""
    for centre, half in blocked:
        if half <= 0.0:
            continue
        # Interval [centre - half, centre + half] relative to a0, mapped to [0, 2 pi).
        lo = (centre - half - a0) % TWO_PI
        hi = lo + 2.0 * half
        # The arc [0, sweep] meets the open interval (lo, hi) or (lo - 2pi, hi - 2pi).
        if lo < sweep or hi > TWO_PI:
            return False
    return True


def shortest_path_among_discs(start: ArrayLike, goal: ArrayLike, centres: ArrayLike,
                              radii: ArrayLike) -> DiscPath:
    """The exact shortest path from start to goal avoiding open discs.

    Parameters
    ----------
    start, goal : array_like, shape (2,)
        Must not lie inside any disc (the caller checks and explains).
    centres : array_like, shape (m, 2)
    radii : array_like, shape (m,)

    Returns
    -------
    DiscPath
        ``pieces`` is None when the goal is not reachable.
    """
    S = np.asarray(start, dtype=np.float64)
    T = np.asarray(goal, dtype=np.float64)
    C = np.asarray(centres, dtype=np.float64).reshape(-1, 2)
    R = np.asarray(radii, dtype=np.float64).reshape(-1)
    graph = nx.Graph()
    if len(R) == 0 or segments_free(S[None], T[None], C, R)[0]:
        length = float(np.hypot(*(T - S)))
        piece = PathPiece("segment", S, T, length)
        return DiscPath((piece,) if length > 0 else (), length, 2, 1)

    def circle_point(k: int, angle: float) -> NDArray:
        return C[k] + R[k] * np.array([math.cos(angle), math.sin(angle)])

    def circle_points(k: NDArray, angle: NDArray) -> NDArray:
        return C[k] + R[k][:, None] * np.column_stack([np.cos(angle), np.sin(angle)])

    # Candidate segments, vectorised: start/goal tangents first, then bitangents.  Only
    # the free ones become graph edges (nodes: "start", "goal" or (disc, angle)).
    ka, aa, kb, ab = _bitangents(C, R)
    ends: list[tuple[object, NDArray, NDArray]] = []
    for name, P in (("start", S), ("goal", T)):
        k, a = _point_tangents(P, C, R)
        ends.append((name, k, a))
    p = np.concatenate([np.repeat(S[None], len(ends[0][1]), 0),
                        np.repeat(T[None], len(ends[1][1]), 0), circle_points(ka, aa)])
    q = np.concatenate([circle_points(ends[0][1], ends[0][2]),
                        circle_points(ends[1][1], ends[1][2]), circle_points(kb, ab)])
    free = segments_free(p, q, C, R)
    lengths = np.hypot(*(q - p).T)
    n_start, n_goal = len(ends[0][1]), len(ends[1][1])
    on_circle: dict[int, set[float]] = {}
    for idx in np.flatnonzero(free):
        if idx < n_start + n_goal:
            name, k_arr, a_arr = ends[0] if idx < n_start else ends[1]
            j = idx if idx < n_start else idx - n_start
            nu: object = name
            nv = (int(k_arr[j]), float(a_arr[j]))
        else:
            j = idx - n_start - n_goal
            nu = (int(ka[j]), float(aa[j]))
            nv = (int(kb[j]), float(ab[j]))
        graph.add_edge(nu, nv, length=float(lengths[idx]), kind="segment")
        for node in (nu, nv):
            if isinstance(node, tuple):
                on_circle.setdefault(node[0], set()).add(node[1])
    for k, angle_set in on_circle.items():
        blocked = _blocked_arcs(k, C, R)
        if blocked is None:
            continue
        angles = sorted(angle_set, key=lambda a: a % TWO_PI)
        if len(angles) < 2:
            continue
        for a, b in zip(angles, angles[1:] + angles[:1]):
            sweep = (b - a) % TWO_PI
            if a == b or not _arc_free(a, sweep, blocked):
                continue
            # With two nodes on a circle both arcs join the same pair: keep the shorter.
            if graph.has_edge((k, a), (k, b)) and graph.edges[(k, a), (k, b)]["length"] <= R[k] * sweep:
                continue
            graph.add_edge((k, a), (k, b), length=float(R[k] * sweep), kind="arc",
                           disc=k, ccw_from=a)
    if "start" not in graph or "goal" not in graph:
        return DiscPath(None, None, graph.number_of_nodes(), graph.number_of_edges())
    try:
        length, nodes = nx.single_source_dijkstra(graph, "start", "goal", weight="length")
    except nx.NetworkXNoPath:
        return DiscPath(None, None, graph.number_of_nodes(), graph.number_of_edges())
    pieces = []
    for u, v in itertools.pairwise(nodes):
        data = graph.edges[u, v]
        pu = S if u == "start" else T if u == "goal" else circle_point(u[0], u[1])
        pv = S if v == "start" else T if v == "goal" else circle_point(v[0], v[1])
        if data["length"] == 0.0:
            continue
        if data["kind"] == "segment":
            pieces.append(PathPiece("segment", pu, pv, data["length"]))
        else:
            k = data["disc"]
            ccw = (v[1] - u[1]) % TWO_PI
            sweep = ccw if u[1] == data["ccw_from"] else -((u[1] - v[1]) % TWO_PI)
            pieces.append(PathPiece("arc", pu, pv, data["length"], centre=C[k], radius=float(R[k]),
                                    start_angle=u[1], sweep=sweep))
    return DiscPath(tuple(pieces), float(length), graph.number_of_nodes(), graph.number_of_edges())
