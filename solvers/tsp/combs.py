"""Comb separation heuristics: block combs and greedy teething of candidate handles.

An LP point ``x`` of the subtour relaxation violates the comb with handle H and teeth
T_1..T_k (k odd >= 3, disjoint, each meeting H and leaving it) by

    viol = (3k + 1 - x(delta(H)) - sum x(delta(T_i))) / 2
         = 1/2 - x(delta(H)) / 2 + sum_i c(T_i),     c(T) = (3 - x(delta(T))) / 2,

so a comb is built from a handle and the teeth of largest ``c``: a *tight* tooth
(``x(delta(T)) = 2``, a path of edges at 1 for example) is worth 1/2, a single edge uv
with u in H is worth ``x_uv - 1/2``.  Handles are found where the LP point is fractional,
after Applegate, Bixby, Chvátal and Cook (*The Traveling Salesman Problem*, 2006, ch. 7,
"block combs"):

1. the graph ``G_f`` of the fractional edges (``eps < x_e < 1 - eps``) is split into its
   blocks (2-connected components, Tarjan's depth-first search) and its cut nodes;
2. every block with at least 3 nodes, every union of two blocks at a common cut node, and
   every connected component of ``G_f`` (Padberg and Hong's handles) and of its edges
   above :data:`HANDLE_THRESHOLDS` (Grötschel and Holland's) is a handle, and so is each
   of them with the paths of edges at 1 between two of its nodes added
   (:func:`_one_path_closure`);
3. from each cut node v of a handle, a tooth is grown greedily outside the handle: start
   at {v} and repeatedly add the outside neighbour most strongly joined to the tooth,
   keeping the prefix of smallest cut value (ideally 2: the part of the support graph
   hanging off v);
4. single-edge teeth from the handle's other nodes complete the candidate list; the
   disjoint teeth of largest ``c`` are chosen greedily and their number made odd (drop the
   weakest or add the next one, whichever keeps more violation).

The same runs on shrunk support graphs (:data:`COARSE_LEVELS`: paths of edges at 1, tight
triangles, and the edges at 1 inside the fractional region, :func:`_groups_of_inner_ones`),
and the combs found there are expanded to the original nodes.

Every comb returned is checked on ``x`` (violation above :data:`MIN_VIOLATION`) and is a
valid inequality by construction (teeth disjoint, each with a node in H and one outside,
k odd >= 3); :func:`orderbench.solvers.tsp.branch_and_cut.violated_cut` checks it again on
every known tour.

References
----------
D. Applegate, R. Bixby, V. Chvátal, W. Cook, *The Traveling Salesman Problem: A
Computational Study*, Princeton, 2006 (ch. 7).  M. Grötschel and M. Padberg, "On the
symmetric travelling salesman problem I: inequalities", Math. Programming 16, 1979.
R. E. Tarjan, "Depth-first search and linear graph algorithms", SIAM J. Comput. 1, 1972.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property

import numba as nb
import numpy as np
from numpy.typing import NDArray
from scipy.sparse import coo_matrix, csr_matrix
from scipy.sparse.csgraph import connected_components

from orderbench.solvers.tsp.cuts import Comb

#: Edges with ``eps < x < 1 - eps`` are fractional.
FRACTIONAL_EPS = 1e-6
#: Extra handles: components of the fractional edges with x above these values.
#: Measured (root LP, TSPLIB, shared machine): (0.2, 0.35) took kroA200's root gap from
#: 0.70 % to 0.20 % and kroA100's from 0.08 % to 0.05 %, the others within noise;
#: (0.1, 0.2, 0.3, 0.4) did worse (kroA200 0.47 %): the heuristics are path-dependent.
HANDLE_THRESHOLDS = (0.2, 0.35)
#: Also offer every handle with the paths of edges at 1 between two of its nodes added
#: (:func:`_one_path_closure`).
CLOSE_HANDLES_BY_ONE_PATHS = True
#: Least violation of a comb worth a row (Concorde uses a similar floor).
MIN_VIOLATION = 1e-3
#: Largest tooth grown from a cut node (original nodes).
MAX_TOOTH_NODES = 60
#: Most combs returned per call (the most violated first).
MAX_COMBS = 200


@dataclass(frozen=True)
class _Support:
    """The support graph of x (edges with x > 0) in CSR form, with the node degrees."""

    m: int
    ei: NDArray[np.int64]
    ej: NDArray[np.int64]
    x: NDArray[np.float64]
    adj: csr_matrix
    degree: NDArray[np.float64]

    @cached_property
    def indptr(self) -> NDArray[np.int64]:
        """``adj.indptr`` as int64 (the compiled tooth growing's type)."""
        return self.adj.indptr.astype(np.int64)

    @cached_property
    def indices(self) -> NDArray[np.int64]:
        """``adj.indices`` as int64."""
        return self.adj.indices.astype(np.int64)

    def cut_value(self, s: NDArray[np.bool_]) -> float:
        return float(self.x[s[self.ei] != s[self.ej]].sum())


def _support(m: int, ei: NDArray[np.int64], ej: NDArray[np.int64],
             x: NDArray[np.float64]) -> _Support:
    keep = x > FRACTIONAL_EPS
    ei, ej, x = ei[keep], ej[keep], x[keep]
    adj = coo_matrix((np.concatenate([x, x]), (np.concatenate([ei, ej]),
                                                np.concatenate([ej, ei]))), shape=(m, m)).tocsr()
    return _Support(m, ei, ej, x, adj, np.asarray(adj.sum(axis=1)).ravel())


def blocks_and_cut_nodes(m: int, ei: NDArray[np.int64], ej: NDArray[np.int64]
                         ) -> tuple[list[NDArray[np.int64]], NDArray[np.bool_]]:
    """The blocks (node lists of the 2-connected components, bridges included) and the
    cut-node mask of the simple graph with edges (ei, ej).

    Iterative form of Tarjan's algorithm: a depth-first search keeps ``low[v]``, the
    smallest discovery time reachable from v's subtree by one back edge; when a child w of
    u has ``low[w] >= disc[u]``, the edges pushed since (u, w) form a block and u separates
    it (u is a cut node unless it is the root with a single child).
    """
    adj: list[list[int]] = [[] for _ in range(m)]
    for a, b in zip(ei.tolist(), ej.tolist()):
        if a != b:
            adj[a].append(b)
            adj[b].append(a)
    disc = [-1] * m
    low = [0] * m
    cut = np.zeros(m, dtype=bool)
    out: list[NDArray[np.int64]] = []
    clock = 0
    for root in range(m):
        if disc[root] >= 0 or not adj[root]:
            continue
        disc[root] = low[root] = clock
        clock += 1
        root_children = 0
        stack = [(root, -1, 0)]
        edges: list[tuple[int, int]] = []
        while stack:
            v, parent, k = stack[-1]
            if k < len(adj[v]):
                stack[-1] = (v, parent, k + 1)
                w = adj[v][k]
                if disc[w] < 0:
                    disc[w] = low[w] = clock
                    clock += 1
                    edges.append((v, w))
                    stack.append((w, v, 0))
                elif w != parent and disc[w] < disc[v]:
                    edges.append((v, w))
                    low[v] = min(low[v], disc[w])
                continue
            stack.pop()
            if not stack:
                break
            u = stack[-1][0]
            low[u] = min(low[u], low[v])
            if low[v] >= disc[u]:
                nodes: set[int] = set()
                while True:
                    a, b = edges.pop()
                    nodes.update((a, b))
                    if (a, b) == (u, v):
                        break
                out.append(np.fromiter(sorted(nodes), dtype=np.int64, count=len(nodes)))
                if u == root:
                    root_children += 1
                else:
                    cut[u] = True
        if root_children > 1:
            cut[root] = True
    return out, cut


# Explicit signature: compiled (or loaded from the cache) at import, never inside a timed
# solve (a first compilation on the loaded machine took a 30-s test solve to 52 s).
@nb.njit("Tuple((int64[::1], float64, int64))(int64[::1], int64[::1], float64[::1], "
         "float64[::1], int64, boolean[::1], int64)", cache=True, nogil=True)
def _grow_tooth_kernel(indptr, indices, data, degree, v, blocked, max_nodes):  # pragma: no cover
    m = degree.size
    inside = np.zeros(m, dtype=np.bool_)
    in_front = np.zeros(m, dtype=np.bool_)
    join = np.zeros(m)
    front = np.empty(m, dtype=np.int64)
    n_front = 0
    members = np.empty(max_nodes, dtype=np.int64)
    members[0] = v
    size = 1
    inside[v] = True
    cut = degree[v]
    for p in range(indptr[v], indptr[v + 1]):
        w = indices[p]
        if not blocked[w]:
            join[w] += data[p]
            if not in_front[w]:
                in_front[w] = True
                front[n_front] = w
                n_front += 1
    best_cut = np.inf
    best_len = 0
    while n_front > 0 and size < max_nodes:
        k = 0
        for q in range(1, n_front):
            a = front[q]
            b = front[k]
            if join[a] > join[b] or (join[a] == join[b] and a < b):
                k = q
        w = front[k]
        n_front -= 1
        front[k] = front[n_front]
        in_front[w] = False
        inside[w] = True
        members[size] = w
        size += 1
        cut += degree[w] - 2.0 * join[w]
        if cut < best_cut - 1e-9:
            best_cut = cut
            best_len = size
        if cut <= 2.0 + 1e-9:
            break
        for p in range(indptr[w], indptr[w + 1]):
            u = indices[p]
            if inside[u] or blocked[u]:
                continue
            join[u] += data[p]
            if not in_front[u]:
                in_front[u] = True
                front[n_front] = u
                n_front += 1
    return members[:best_len].copy(), best_cut, best_len


def _grow_tooth(g: _Support, v: int, blocked: NDArray[np.bool_]) -> tuple[list[int], float]:
    """A tooth grown from v over unblocked nodes: the prefix of smallest cut value of the
    greedy order (always add the outside node most strongly joined to the tooth; ties go
    to the smallest node index).

    Compiled (numba): the tree separates combs at every node, and growing teeth in Python
    took a third of its comb separation time.  The frontier is scanned for its strongest
    node instead of kept in a heap: a tooth has at most :data:`MAX_TOOTH_NODES` nodes, so
    the frontier stays short.
    """
    members, best_cut, best_len = _grow_tooth_kernel(
        g.indptr, g.indices, g.adj.data, g.degree, int(v),
        np.ascontiguousarray(blocked, dtype=np.bool_), int(MAX_TOOTH_NODES))
    if best_len < 2:
        return [], np.inf
    return members.tolist(), float(best_cut)


def _comb_for_handle(g: _Support, handle: NDArray[np.bool_], cut_nodes: NDArray[np.bool_]
                     ) -> Comb | None:
    """The best comb the greedy teething finds for ``handle``, if violated."""
    m = g.m
    h_cut = g.cut_value(handle)
    # Candidates (c, handle nodes used, outside nodes used, mask).
    candidates: list[tuple[float, int, tuple[int, ...], NDArray[np.bool_]]] = []
    used_big = np.zeros(m, dtype=bool)
    for v in np.nonzero(handle & cut_nodes)[0].tolist():
        members, value = _grow_tooth(g, v, handle | used_big)
        if not members or value >= 3.0 - 1e-9:
            continue
        mask = np.zeros(m, dtype=bool)
        mask[members] = True
        used_big |= mask & ~handle
        candidates.append(((3.0 - value) / 2.0, v, tuple(members[1:]), mask))
    leaving = handle[g.ei] != handle[g.ej]
    for e in np.nonzero(leaving & (g.x > 0.25))[0].tolist():
        a, b = int(g.ei[e]), int(g.ej[e])
        u, w = (a, b) if handle[a] else (b, a)
        mask = np.zeros(m, dtype=bool)
        mask[[u, w]] = True
        # x(delta({u, w})) = deg(u) + deg(w) - 2 x_uw (deg = 2 unless u, w are shrunk sets).
        value = (3.0 - g.degree[u] - g.degree[w] + 2.0 * float(g.x[e])) / 2.0
        candidates.append((value, u, (w,), mask))
    if len(candidates) < 3:
        return None
    candidates.sort(key=lambda t: -t[0])
    taken: list[int] = []
    used = np.zeros(m, dtype=bool)
    spare: int | None = None  # the best fitting candidate of value <= 0
    for k, (value, u, outside, mask) in enumerate(candidates):
        if used[u] or used[list(outside)].any():
            continue
        if value <= 0.0:
            spare = k
            break
        taken.append(k)
        used |= mask
    if len(taken) % 2 == 0 and taken:
        # Drop the weakest tooth, or add the best remaining one, whichever keeps more.
        if spare is not None and candidates[spare][0] > -candidates[taken[-1]][0]:
            taken.append(spare)
        else:
            taken.pop()
    if len(taken) < 3:
        return None
    violation = 0.5 - h_cut / 2.0 + sum(candidates[k][0] for k in taken)
    if violation <= MIN_VIOLATION:
        return None
    teeth = np.array([candidates[k][3] for k in taken])
    return Comb(handle.copy(), teeth)


def comb_violation(comb: Comb, ei: NDArray[np.int64], ej: NDArray[np.int64],
                   x: NDArray[np.float64]) -> float:
    """``a x - b`` of the comb's ``<=`` row at x (positive when violated)."""
    return float(comb.coefficients(ei, ej) @ x - comb.rhs)


def _handles(m: int, g: _Support) -> tuple[list[NDArray[np.bool_]], NDArray[np.bool_]]:
    """Candidate handles (distinct masks) and the cut nodes of the fractional graph."""
    frac = (g.x > FRACTIONAL_EPS) & (g.x < 1.0 - FRACTIONAL_EPS)
    fi, fj = g.ei[frac], g.ej[frac]
    blocks, cut = blocks_and_cut_nodes(m, fi, fj)
    seen: set[bytes] = set()
    out: list[NDArray[np.bool_]] = []

    def offer(nodes: NDArray[np.int64]) -> None:
        if nodes.size < 3 or nodes.size > m - 3:
            return
        mask = np.zeros(m, dtype=bool)
        mask[nodes] = True
        key = np.packbits(mask).tobytes()
        if key not in seen:
            seen.add(key)
            out.append(mask)

    for b in blocks:
        offer(b)
    # Unions of two blocks at a shared cut node (consecutive pairs when there are many).
    at_node: dict[int, list[int]] = {}
    for k, b in enumerate(blocks):
        for v in b[cut[b]].tolist():
            at_node.setdefault(v, []).append(k)
    for ks in at_node.values():
        pairs = ([(a, b) for i, a in enumerate(ks) for b in ks[i + 1:]] if len(ks) < 6
                 else list(zip(ks, ks[1:])))
        for a, b in pairs:
            offer(np.union1d(blocks[a], blocks[b]))
    # Connected components of the fractional graph, also of its heavier edges only
    # (Grötschel and Holland's thresholds): handles that split a fractional region.
    for low in (FRACTIONAL_EPS, *HANDLE_THRESHOLDS):
        sel = (g.x > low) & (g.x < 1.0 - FRACTIONAL_EPS)
        count, labels = connected_components(
            coo_matrix((np.ones(int(sel.sum())), (g.ei[sel], g.ej[sel])), shape=(m, m)),
            directed=False)
        for k in range(count):
            offer(np.nonzero(labels == k)[0])
    if CLOSE_HANDLES_BY_ONE_PATHS:
        close = _one_path_closure(g)
        for mask in list(out):
            closed = close(mask)
            if closed is not None:
                offer(np.nonzero(closed)[0])
    return out, cut


def _one_path_closure(g: _Support) -> Callable[[NDArray[np.bool_]], NDArray[np.bool_] | None]:
    """A function that adds to a handle every path of edges at 1 whose two ends lie in it
    (None when there is none).

    The nodes inside such a path have both their edges on it, so adding the path removes
    from ``delta(H)`` the (an even number >= 2 of) path edges that crossed it and adds
    nothing: ``x(delta(H))`` drops by at least 2, and two single-edge teeth that would
    share an outside node of the path (not disjoint: no comb) become handle edges.
    Measured on uniform n = 500 (problem A, seed 2): the handle of 1/2-edges
    {421, 430, 221, 487, 273, 344} has the 1-edges 221-384 and 344-384; with 384 it is
    a violated blossom with the three teeth left.
    """
    ones = g.x >= 1.0 - FRACTIONAL_EPS
    m = g.m
    one_degree = np.bincount(g.ei[ones], minlength=m) + np.bincount(g.ej[ones], minlength=m)
    _count, label = connected_components(
        coo_matrix((np.ones(int(ones.sum())), (g.ei[ones], g.ej[ones])), shape=(m, m)),
        directed=False)
    ends = np.nonzero(one_degree == 1)[0]
    ends = ends[np.argsort(label[ends], kind="stable")]
    # A component of edges at 1 without a cycle is a path: exactly two ends, adjacent here.
    path_label = label[ends[0::2]]
    end_a, end_b = ends[0::2], ends[1::2]
    if end_a.size != end_b.size or np.any(label[end_b] != path_label):
        return lambda mask: None  # not a path system (x not a 2-matching point): skip
    counts = np.bincount(label)

    def close(mask: NDArray[np.bool_]) -> NDArray[np.bool_] | None:
        both = mask[end_a] & mask[end_b]
        if not both.any():
            return None
        add = np.zeros(counts.size, dtype=bool)
        add[path_label[both]] = True
        closed = mask | add[label]
        return closed if closed.sum() > mask.sum() else None

    return close


def _contracted(g: _Support, label: NDArray[np.int64], k: int) -> _Support:
    """The support graph with node groups ``label`` (0..k-1) contracted (parallel edges
    summed, inner edges dropped); cut values of unions of groups are unchanged."""
    la, lb = label[g.ei], label[g.ej]
    between = la != lb
    a, b = np.minimum(la[between], lb[between]), np.maximum(la[between], lb[between])
    code, inv = np.unique(a * k + b, return_inverse=True)
    x = np.bincount(inv, g.x[between], code.size)
    return _support(k, code // k, code % k, x)


def _groups_of_ones(g: _Support) -> tuple[NDArray[np.int64], int]:
    """Labels of the components of the edges at 1 (paths of the LP point)."""
    ones = g.x >= 1.0 - FRACTIONAL_EPS
    count, labels = connected_components(
        coo_matrix((np.ones(int(ones.sum())), (g.ei[ones], g.ej[ones])), shape=(g.m, g.m)),
        directed=False)
    return labels.astype(np.int64), int(count)


def _groups_of_inner_ones(g: _Support) -> tuple[NDArray[np.int64], int]:
    """Labels of the components of the edges at 1 whose two ends both meet fractional
    edges (the 1-edges *inside* a fractional region; the other 1-edges stay as teeth).

    Why a level of its own: when two nodes u, v joined at 1 both meet fractional edges,
    their half-edges to a common neighbour w add up to 1 once {u, v} is one node, and a
    blossom on the shrunk graph (a handle of 1/2-edges whose teeth are edges at 1) is a
    comb of the original one whose tooth {u, v, w} holds *two* handle nodes -- a tooth
    that growing teeth outside the handle from a single node never builds.  Shrinking
    every edge at 1 (:func:`_groups_of_ones`) would swallow the single-edge teeth too.
    Measured on uniform n = 500 (problem A, seed 2): the far node 482 (4,000 median edges
    from its nearest neighbour) sits on such a handle, {482, 180, 370, 118} with the 1-edge
    370-118 and the half-edges 370-403, 118-403.
    """
    ones = g.x >= 1.0 - FRACTIONAL_EPS
    fractional_degree = np.bincount(g.ei[~ones], minlength=g.m) + np.bincount(
        g.ej[~ones], minlength=g.m)
    inner = ones & (fractional_degree[g.ei] > 0) & (fractional_degree[g.ej] > 0)
    count, labels = connected_components(
        coo_matrix((np.ones(int(inner.sum())), (g.ei[inner], g.ej[inner])), shape=(g.m, g.m)),
        directed=False)
    return labels.astype(np.int64), int(count)


def _groups_of_tight_triangles(g: _Support) -> tuple[NDArray[np.int64], int]:
    """Labels after merging disjoint triangles {a, b, c} with x_ab + x_bc + x_ca = 2
    (tight: x(delta) = 2 when the degrees are 2), greedily."""
    m = g.m
    w: dict[tuple[int, int], float] = {}
    nbrs: list[list[int]] = [[] for _ in range(m)]
    for a, b, v in zip(g.ei.tolist(), g.ej.tolist(), g.x.tolist()):
        w[(a, b)] = w[(b, a)] = v
        nbrs[a].append(b)
        nbrs[b].append(a)
    label = np.arange(m, dtype=np.int64)
    merged = np.zeros(m, dtype=bool)
    for a in range(m):
        if merged[a]:
            continue
        for b in nbrs[a]:
            if merged[b] or b < a:
                continue
            for c in nbrs[b]:
                if c == a or merged[c] or (a, c) not in w:
                    continue
                if w[(a, b)] + w[(b, c)] + w[(a, c)] >= 2.0 - 1e-6:
                    label[[b, c]] = a
                    merged[[a, b, c]] = True
                    break
            if merged[a]:
                break
    _, label = np.unique(label, return_inverse=True)
    return label.astype(np.int64), int(label.max()) + 1


def _combs_on(g: _Support) -> list[Comb]:
    handles, cut = _handles(g.m, g)
    out = []
    for handle in handles:
        comb = _comb_for_handle(g, handle, cut)
        if comb is not None:
            out.append(comb)
    return out


def separate_combs(m: int, ei: NDArray[np.int64], ej: NDArray[np.int64],
                   x: NDArray[np.float64], *, coarse: bool = True) -> list[Comb]:
    """Violated combs of the LP point x on edges (ei, ej) (blossoms included), most
    violated first, at most :data:`MAX_COMBS`, without repeats.

    ``x`` should satisfy the degree equations (the violation is computed in tooth form,
    and the ``<=`` row's violation is checked again before a comb is returned).  With
    ``coarse=False`` only the support graph itself is searched, not its shrunk versions
    (:data:`COARSE_LEVELS`; about a quarter of the work).
    """
    g = _support(m, np.asarray(ei, np.int64), np.asarray(ej, np.int64),
                 np.asarray(x, np.float64))
    candidates = _combs_on(g)
    # The same on coarser graphs (after Concorde's shrinking levels): handles then run
    # through whole paths of edges at 1 or tight triangles.
    for grouping in COARSE_LEVELS if coarse else ():
        label, k = grouping(g)
        if 5 <= k < m and (grouping is _groups_of_inner_ones or k < 0.95 * m):
            for c in _combs_on(_contracted(g, label, k)):
                candidates.append(Comb(c.handle[label], c.teeth[:, label]))
    found: dict[bytes, tuple[float, Comb]] = {}
    for comb in candidates:
        viol = comb_violation(comb, g.ei, g.ej, g.x)
        if viol > MIN_VIOLATION:
            found.setdefault(comb.key(), (viol, comb))
    ranked = sorted(found.values(), key=lambda t: -t[0])
    return [c for _v, c in ranked[:MAX_COMBS]]


#: The shrunk graphs searched after the support graph itself (``coarse=True``).
COARSE_LEVELS = (_groups_of_ones, _groups_of_tight_triangles, _groups_of_inner_ones)
