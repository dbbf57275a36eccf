"""Partition crossover (GPX) of two tours: the best of both, region by region (numba).

Two good tours of the same instance agree on most edges.  Remove the shared edges from
their union: what is left splits into connected components (each a region where the two
tours differ).  The two tours share, between components, paths of shared edges (through
nodes where they agree); a shared path that leaves a component and comes back to it is
part of it.  A component is left by shared paths to other components at its *portals*;
both tours run through it as paths between portals.  When the two tours pair the
portals the same way (always so with two portals: a Hamiltonian cycle restricted to a
node set with two boundary edges is a single path), the tour is the same cyclic sequence
of outside paths and portal-to-portal inside paths in both, so replacing one tour's
inside paths by the other's gives a Hamiltonian cycle again, and the choice can be made
independently in every such component (GPX2's test of "simplified" components): the child takes, in each,
the shorter of the two paths.  The child is never longer than either parent and is
usually shorter than both when each is better in some regions -- which local optima from
different runs are.  Components whose portals the tours pair differently are kept from the first tour
(GPX2 also fuses neighbouring ones into feasible unions; not done here).

The cost is O(m): a walk over both tours, a breadth-first labelling of the components and
one walk of the child (which also checks that it is a Hamiltonian cycle; should it not be,
the first tour is returned unchanged).

References
----------
D. Whitley, D. Hains, A. Howe, "Tunneling between optima: partition crossover for the
traveling salesman problem", GECCO 2009.  R. Tinós, D. Whitley, G. Ochoa, "A new
generalized partition crossover for the traveling salesman problem: tunneling between
local optima", Evolutionary Computation 28, 2020.
"""

from __future__ import annotations

import numba as nb
import numpy as np

#: Rounds of fusing infeasible neighbouring components (GPX2's fusion, simplified).
FUSION_ROUNDS = 3


@nb.njit(cache=True)
def _neighbours(t):
    """Previous and next node of every node in tour ``t``, shape (m, 2)."""
    m = t.shape[0]
    out = np.empty((m, 2), dtype=np.int64)
    for i in range(m):
        out[t[i], 0] = t[i - 1] if i > 0 else t[m - 1]
        out[t[i], 1] = t[i + 1] if i + 1 < m else t[0]
    return out


@nb.njit(cache=True)
def _shared(na, nb_, v, u):
    """Whether the edge (v, u) of one tour is also in the other (``nb_`` its neighbours)."""
    return nb_[v, 0] == u or nb_[v, 1] == u


@nb.njit(cache=True)
def _path_end(na, comp, v, u):
    """Component at the far end of the shared path that leaves node ``v`` by edge (v, u).

    Nodes of no component have both tour edges shared, so the path is followed along
    either tour until it reaches a node of some component.
    """
    prev = v
    while comp[u] < 0:
        nxt = na[u, 1] if na[u, 0] == prev else na[u, 0]
        prev = u
        u = nxt
    return comp[u]


@nb.njit(cache=True)
def _inside_walk(adj, exit_, p):
    """The portal reached from portal ``p`` along one tour (``adj``) inside p's component."""
    prev = exit_[p]
    cur = p
    while True:
        nxt = adj[cur, 1] if adj[cur, 0] == prev else adj[cur, 0]
        prev = cur
        cur = nxt
        if exit_[cur] >= 0:
            return cur


@nb.njit(cache=True)
def _find(root, c):
    while root[c] != c:
        root[c] = root[root[c]]
        c = root[c]
    return c


@nb.njit(cache=True)
def _portals(na, nbb, comp, ncomp, exit_):
    """Fill ``exit_`` (per node: the neighbour across its shared path to another
    component, -1 for none) and return which components both tours pair the same way."""
    m = comp.shape[0]
    exit_[:] = -1
    for v in range(m):
        c = comp[v]
        if c < 0:
            continue
        for k in range(2):
            u = na[v, k]
            if comp[u] != c and _shared(na, nbb, v, u) and _path_end(na, comp, v, u) != c:
                exit_[v] = u
    feasible = np.ones(ncomp, dtype=np.bool_)
    mate = np.full(m, -1, dtype=np.int64)
    for v in range(m):
        if exit_[v] >= 0 and mate[v] < 0:
            qa = _inside_walk(na, exit_, v)
            qb = _inside_walk(nbb, exit_, v)
            if qa != qb:
                feasible[comp[v]] = False
            mate[v] = qa
            mate[qa] = v
    return feasible


@nb.njit(cache=True)
def partition_crossover(dist, a, b, eps):
    """The GPX child of tours ``a`` and ``b`` (module docstring), and its gain over ``a``.

    Returns ``(child, gain, components)``: ``child`` a new tour array (``a``'s copy when no
    component is better in ``b``), ``gain`` = length(a) - length(child) >= 0, and the
    number of components where ``b``'s path was taken.  A component switches only when
    ``b``'s path is shorter by more than ``eps``.
    """
    m = a.shape[0]
    na = _neighbours(a)
    nbb = _neighbours(b)
    comp = np.full(m, -1, dtype=np.int64)
    stack = np.empty(m, dtype=np.int64)
    ncomp = 0
    for s in range(m):
        if comp[s] >= 0:
            continue
        # Nodes whose four tour edges are all shared belong to no component.
        differs = False
        for k in range(2):
            if not _shared(na, nbb, s, na[s, k]) or not _shared(nbb, na, s, nbb[s, k]):
                differs = True
        if not differs:
            continue
        comp[s] = ncomp
        top = 0
        stack[0] = s
        while top >= 0:
            v = stack[top]
            top -= 1
            for k in range(4):
                u = na[v, k] if k < 2 else nbb[v, k - 2]
                own, other = (na, nbb) if k < 2 else (nbb, na)
                if comp[u] < 0 and not _shared(own, other, v, u):
                    comp[u] = ncomp
                    top += 1
                    stack[top] = u
        ncomp += 1
    exit_ = np.full(m, -1, dtype=np.int64)
    feasible = _portals(na, nbb, comp, ncomp, exit_)
    for _ in range(FUSION_ROUNDS):
        if feasible.all():
            break
        # Fuse every infeasible component with the infeasible ones its exits lead to.
        root = np.arange(ncomp)
        for v in range(m):
            if exit_[v] >= 0 and not feasible[comp[v]]:
                c2 = _path_end(na, comp, v, exit_[v])
                if not feasible[c2]:
                    r1 = _find(root, comp[v])
                    r2 = _find(root, c2)
                    if r1 != r2:
                        root[max(r1, r2)] = min(r1, r2)
        label = np.full(ncomp, -1, dtype=np.int64)
        fused = 0
        for c in range(ncomp):
            r = _find(root, c)
            if label[r] < 0:
                label[r] = fused
                fused += 1
            label[c] = label[r]
        if fused == ncomp:
            break
        for v in range(m):
            if comp[v] >= 0:
                comp[v] = label[comp[v]]
        ncomp = fused
        feasible = _portals(na, nbb, comp, ncomp, exit_)
    cost_a = np.zeros(ncomp)
    cost_b = np.zeros(ncomp)
    for v in range(m):
        c = comp[v]
        if c < 0:
            continue
        for k in range(2):
            if comp[na[v, k]] == c:
                cost_a[c] += 0.5 * dist[v, na[v, k]]  # each inside edge seen from both ends
            if comp[nbb[v, k]] == c:
                cost_b[c] += 0.5 * dist[v, nbb[v, k]]
    take_b = np.zeros(ncomp, dtype=np.bool_)
    gain = 0.0
    switched = 0
    for c in range(ncomp):
        if feasible[c] and cost_b[c] < cost_a[c] - eps:
            take_b[c] = True
            gain += cost_a[c] - cost_b[c]
            switched += 1
    if switched == 0:
        return a.copy(), 0.0, 0
    child = np.empty(m, dtype=np.int64)
    seen = np.zeros(m, dtype=np.bool_)
    prev = -1
    cur = a[0]
    for i in range(m):
        if seen[cur]:
            return a.copy(), 0.0, 0
        seen[cur] = True
        child[i] = cur
        adj = nbb if comp[cur] >= 0 and take_b[comp[cur]] else na
        if i == 0:
            nxt = adj[cur, 1]
        elif adj[cur, 0] == prev:
            nxt = adj[cur, 1]
        elif adj[cur, 1] == prev:
            nxt = adj[cur, 0]
        else:
            return a.copy(), 0.0, 0  # inconsistent adjacency: cannot happen (docstring)
        prev = cur
        cur = nxt
    if cur != a[0]:
        return a.copy(), 0.0, 0
    return child, gain, switched
