"""Array tour with a position index, and the work queue of the local search (numba).

A tour on m nodes is an array ``t`` with its inverse ``pos`` (``t[pos[c]] == c``).  Every
change of the tour is a 2-opt move, carried out by reversing the shorter of the two paths
it may reverse (the other gives the same cyclic tour, walked the other way), so a move
costs at most m / 2 swaps.  Moves therefore never assume an orientation: they ask
:func:`succ` for the current one.

The queue is a ring buffer of "active" nodes (the don't-look bits of Bentley and of
Johnson and McGeoch): a node is searched only when an edge at it changed since it was
last searched without success.
"""

from __future__ import annotations

import numba as nb


@nb.njit(cache=True, inline="always")
def succ(t, pos, a):
    """The node after ``a`` in the array's direction."""
    p = pos[a] + 1
    return t[0] if p == t.shape[0] else t[p]


@nb.njit(cache=True, inline="always")
def pred(t, pos, a):
    """The node before ``a`` in the array's direction."""
    p = pos[a] - 1
    return t[t.shape[0] - 1] if p < 0 else t[p]


@nb.njit(cache=True)
def reverse_path(t, pos, x, y):
    """Reverse the forward path x..y, or its complement when that is shorter (same tour)."""
    m = t.shape[0]
    i = pos[x]
    j = pos[y]
    length = (j - i) % m + 1
    if 2 * length > m:
        i = (pos[y] + 1) % m
        j = (pos[x] - 1) % m
        length = m - length
    for s in range(length // 2):
        ii = (i + s) % m
        jj = (j - s) % m
        ci = t[ii]
        cj = t[jj]
        t[ii] = cj
        pos[cj] = ii
        t[jj] = ci
        pos[ci] = jj


@nb.njit(cache=True)
def move2(t, pos, a, b, c, d):
    """Replace tour edges (a, b), (c, d) by (a, c), (b, d); a->b ... c->d in one direction."""
    if succ(t, pos, a) == b:
        reverse_path(t, pos, b, c)
    else:
        reverse_path(t, pos, c, b)


@nb.njit(cache=True, inline="always")
def push(queue, inq, state, c):
    """Queue node ``c`` unless it is queued (state[0] = head, state[1] = count)."""
    if not inq[c]:
        m = queue.shape[0]
        queue[(state[0] + state[1]) % m] = c
        state[1] += 1
        inq[c] = True


@nb.njit(cache=True, inline="always")
def pop(queue, inq, state):
    """Take the oldest queued node."""
    a = queue[state[0]]
    state[0] = (state[0] + 1) % queue.shape[0]
    state[1] -= 1
    inq[a] = False
    return a
