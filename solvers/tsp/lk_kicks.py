"""Kicks of the iterated local search: double-bridge segment swaps (numba).

A kick cuts three tour edges and swaps two of the three paths between them without
reversing either (``X Y Z -> Y X Z``), the segment-swap form of the double bridge of
Martin, Otto and Felten: the three new edges cannot be undone by one 2-opt or LK flip, so
the local search that follows settles in a different local optimum.  For three cuts,
swapping any two adjacent paths gives the same cyclic tour, so the two shortest are
moved (at most 2m/3 writes).

Two ways to choose the cuts:

- ``segment``: two adjacent paths of 1..``seg_max`` nodes at a random place of the tour;
- ``walk``: three nodes near each other in space (short random walks from a random node
  on the candidate graph), wherever they are in the tour.  This is the random-walk kick
  that Applegate, Cook and Rohe found the best for chained Lin-Kernighan: it disturbs one
  small region of the plane (so few nodes need re-optimising) while reconnecting parts of
  the tour that may be far apart along it.

References
----------
D. Applegate, W. Cook, A. Rohe, "Chained Lin-Kernighan for large traveling salesman
problems", INFORMS Journal on Computing 15, 2003.
"""

from __future__ import annotations

import numba as nb

#: Random-walk steps from the kick's first node to each of the other two (at most).
WALK_STEPS_MAX = 8
#: A walk step goes to one of this many nearest candidates.
WALK_WIDTH = 5
#: Random numbers one kick consumes (the caller draws them from its Generator).
KICK_RANDOMS = 3 + 2 * WALK_STEPS_MAX


@nb.njit(cache=True)
def swap_after_cuts(t, pos, buf, i1, i2, i3):
    """Swap paths after cyclic positions i1 < i2 < i3 (cut after each); returns the six ends.

    The tour ``.. a | b .. c | d .. e | f ..`` becomes ``.. a | d .. e | b .. c | f ..``:
    edges (a, b), (c, d), (e, f) are replaced by (a, d), (e, b), (c, f).
    """
    m = t.shape[0]
    a = t[i1]
    b = t[(i1 + 1) % m]
    c = t[i2]
    d = t[(i2 + 1) % m]
    e = t[i3]
    f = t[(i3 + 1) % m]
    lx = i2 - i1
    ly = i3 - i2
    lz = m - lx - ly
    # Rotate the three paths so that the pair to move is the shortest one.
    if lx + ly <= ly + lz and lx + ly <= lz + lx:
        first, l1, l2 = i1 + 1, lx, ly
    elif ly + lz <= lz + lx:
        first, l1, l2 = i2 + 1, ly, lz
    else:
        first, l1, l2 = i3 + 1, lz, lx
    for s in range(l1 + l2):
        buf[s] = t[(first + s) % m]
    w = 0
    for s in range(l1, l1 + l2):
        q = (first + w) % m
        t[q] = buf[s]
        pos[buf[s]] = q
        w += 1
    for s in range(l1):
        q = (first + w) % m
        t[q] = buf[s]
        pos[buf[s]] = q
        w += 1
    return a, b, c, d, e, f


@nb.njit(cache=True)
def _walk(neigh, v, steps, choices):
    width = min(WALK_WIDTH, neigh.shape[1])
    for s in range(steps):
        v = neigh[v, int(choices[s] * width) % width]
    return v


@nb.njit(cache=True)
def kick_positions(t, pos, neigh, randoms, walk, seg_max):
    """Three sorted cut positions for one kick, or (-1, -1, -1) when they coincide."""
    m = t.shape[0]
    if walk:
        v1 = int(randoms[0] * m) % m
        s2 = 1 + int(randoms[1] * WALK_STEPS_MAX) % WALK_STEPS_MAX
        s3 = 1 + int(randoms[2] * WALK_STEPS_MAX) % WALK_STEPS_MAX
        v2 = _walk(neigh, v1, s2, randoms[3:3 + WALK_STEPS_MAX])
        v3 = _walk(neigh, v1, s3, randoms[3 + WALK_STEPS_MAX:])
        p1 = pos[v1]
        p2 = pos[v2]
        p3 = pos[v3]
        if p1 == p2 or p2 == p3 or p1 == p3:
            return -1, -1, -1
        # Sort the three positions.
        if p1 > p2:
            p1, p2 = p2, p1
        if p2 > p3:
            p2, p3 = p3, p2
        if p1 > p2:
            p1, p2 = p2, p1
        return p1, p2, p3
    lmax = min(seg_max, (m - 2) // 2)
    p1 = int(randoms[0] * m) % m
    l1 = 1 + int(randoms[1] * lmax) % lmax
    l2 = 1 + int(randoms[2] * lmax) % lmax
    # Positions p1, p1 + l1, p1 + l1 + l2 (cyclic), sorted by rotating the tour's origin.
    q2 = p1 + l1
    q3 = p1 + l1 + l2
    if q3 < m:
        return p1, q2, q3
    if q2 < m:
        return q3 - m, p1, q2
    return q2 - m, q3 - m, p1
