"""Rotations and meeting points of agents that share one input (docs/spec.md §1).

Agent i is at ``x_i + R(theta_i) u``.  Identifying the plane with the complex numbers,
``R(theta) u`` is ``exp(i theta) * u`` and the meeting condition
``x_i + R_i u = x_j + R_j u`` becomes ``u = (z_j - z_i) / (exp(i theta_i) - exp(i theta_j))``.

The denominator is where precision is lost: for near-equal orientations the two unit
vectors are almost the same and their difference cancels.  Two steps keep full float64
relative accuracy however badly conditioned the pair is:

1. The orientation difference ``d = theta_i - theta_j`` is reduced to [-pi, pi] in
   double-double arithmetic (:func:`orientation_difference`).  Plain ``theta_i - theta_j``
   is exact for close angles (Sterbenz), but a pair such as ``pi - 1e-9`` and
   ``-pi + 1e-9`` is near-parallel *modulo 2 pi*: its difference is about ``2 pi`` and a
   float64 reduction would keep only ~6 correct digits of the tiny remainder.
2. ``exp(ia) - exp(ib) = exp(ib) (exp(id) - 1)`` and ``1 / (exp(id) - 1) =
   -(1 + i cot(d/2)) / 2``: the only large factor is ``cot(d/2)`` of an accurate ``d``,
   and there is no complex division (one tangent per pair, so it is fast too).

The all-pairs function evaluates each pair once, lower index first, and mirrors it, so
its matrix is bitwise symmetric; :meth:`orderbench.Instance.meeting_point` uses the same
order and formula, so the verifier and the solvers see the same bits.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

#: Two orientations closer than this (radians, modulo 2 pi) are treated as equal: such
#: agents move in formation and cannot meet (unless they start at the same place).  A pair
#: just above the tolerance meets about 1e12 times its start distance away.
ORIENTATION_TOLERANCE_RAD = 1e-12

# 2 pi as an unevaluated sum TWO_PI_HI + TWO_PI_LO (about 107 correct bits), and TWO_PI_HI
# split into two 26-bit halves for Dekker's exact product.
TWO_PI_HI = 6.283185307179586
TWO_PI_LO = 2.4492935982947064e-16
_TWO_PI_HI_H = 6.283185362815857
_TWO_PI_HI_L = -5.563627070159782e-08
_VELTKAMP = 134217729.0  # 2**27 + 1
_EXACT_K = 7  # k * TWO_PI_HI is exact for |k| <= 7 (its significand has 50 bits)


def rotation(theta: float | ArrayLike) -> NDArray[np.float64]:
    """Rotation matrix ``R(theta)``; for an array of angles a stack of shape ``(..., 2, 2)``."""
    t = np.asarray(theta, dtype=np.float64)
    c, s = np.cos(t), np.sin(t)
    return np.stack([np.stack([c, -s], axis=-1), np.stack([s, c], axis=-1)], axis=-2)


def _reduce_two_pi(s: NDArray[np.float64], e: NDArray[np.float64]) -> NDArray[np.float64]:
    """``(s + e) mod 2 pi`` in [-pi, pi] (up to rounding at the ends), for ``|e| <= ulp(s)``.

    ``k * 2 pi`` is subtracted as ``p + q + k * TWO_PI_LO`` with ``p + q == k * TWO_PI_HI``
    exactly, and ``s - p`` is exact by Sterbenz's lemma, so the remainder has an absolute
    error of about ``1e-31 * |k|`` instead of ``ulp(s)``.
    """
    k = np.rint(s * (1.0 / TWO_PI_HI))
    p = k * TWO_PI_HI
    if np.any(np.abs(k) > _EXACT_K):
        # Dekker's two-product for large k (angles of many turns); for |k| <= 7 the
        # product is already exact because TWO_PI_HI has three trailing zero bits.
        t = _VELTKAMP * k
        k_h = t - (t - k)
        k_l = k - k_h
        q = ((k_h * _TWO_PI_HI_H - p) + k_h * _TWO_PI_HI_L + k_l * _TWO_PI_HI_H) + k_l * _TWO_PI_HI_L
        return (s - p) + ((e - q) - k * TWO_PI_LO)
    return ((s - p) + e) - k * TWO_PI_LO


def orientation_difference(theta_i: float | ArrayLike, theta_j: float | ArrayLike) -> NDArray[np.float64]:
    """Signed difference ``theta_i - theta_j`` reduced modulo 2 pi to [-pi, pi].

    Accurate to float64 relative precision even when the difference is tiny modulo 2 pi
    but not as raw numbers (e.g. ``pi - 1e-9`` and ``-pi + 1e-9``): the subtraction is
    kept exact (two-sum) and the reduction uses a double-length 2 pi.  Antisymmetric
    bitwise: ``orientation_difference(a, b) == -orientation_difference(b, a)``.
    """
    a = np.asarray(theta_i, dtype=np.float64)
    b = np.asarray(theta_j, dtype=np.float64)
    s = a - b
    # Knuth's two-sum: s + e == a - b exactly.
    bv = s - a
    e = (a - (s - bv)) + (-b - bv)
    return _reduce_two_pi(s, e)


def wrap_angle(theta: float | ArrayLike) -> NDArray[np.float64]:
    """Map angles to (-pi, pi] (``-pi`` itself maps to ``pi``), accurate near multiples of 2 pi."""
    t = np.asarray(theta, dtype=np.float64)
    w = _reduce_two_pi(t, np.zeros_like(t))
    # rint(t / 2 pi) can be one off at the boundary; the true remainder is then just
    # beyond +-pi and one more full turn brings it into range.
    w = np.where(w > np.pi, w - 2.0 * np.pi, w)
    return np.where(w <= -np.pi, w + 2.0 * np.pi, w)


def orientation_gap(theta_i: float | ArrayLike, theta_j: float | ArrayLike) -> NDArray[np.float64]:
    """Absolute orientation difference modulo 2 pi, in [0, pi]; see :func:`orientation_difference`."""
    return np.abs(orientation_difference(theta_i, theta_j))


def _meeting_inputs(
    xi: NDArray, yi: NDArray, ti: NDArray, xj: NDArray, yj: NDArray, tj: NDArray,
    cj: NDArray, sj: NDArray,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_]]:
    """``u_ij`` componentwise for broadcastable arrays of pairs, plus the parallel mask.

    ``cj``, ``sj`` are ``cos(theta_j)``, ``sin(theta_j)`` (computed once per agent).
    With ``d = theta_i - theta_j`` (reduced) and ``h = d / 2``,
    ``1 / (exp(i d) - 1) = -(1 + i cot h) / 2``, so
    ``u = (z_j - z_i) exp(-i theta_j) / (exp(i d) - 1) = -(w / 2) (1 + i cot h)`` with
    ``w = (z_j - z_i) exp(-i theta_j)``: one tangent per pair, no complex division, and the
    only large factor ``cot h`` is accurate to a few ulps because ``h`` is.
    """
    d = orientation_difference(ti, tj)
    parallel = np.abs(d) <= ORIENTATION_TOLERANCE_RAD
    # Parallel pairs (masked by the caller) divide by zero or overflow: no warnings for them.
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        cot = 1.0 / np.tan(0.5 * d)
        dx = xj - xi
        dy = yj - yi
        wx = dx * cj + dy * sj
        wy = dy * cj - dx * sj
        ux = -0.5 * (wx - wy * cot)
        uy = -0.5 * (wy + wx * cot)
    return ux, uy, parallel


def pair_meeting_inputs(
    x_i: NDArray[np.float64], theta_i: NDArray[np.float64],
    x_j: NDArray[np.float64], theta_j: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_]]:
    """``u_ij`` componentwise for m pairs given as rows (``x`` shape (m, 2), ``theta`` (m,)).

    Returns ``(ux, uy, parallel)``; entries of parallel pairs are meaningless (the caller
    masks them).  Evaluate with the lower agent index as ``i`` to get the bits of
    :func:`all_meeting_points`.
    """
    return _meeting_inputs(x_i[:, 0], x_i[:, 1], theta_i, x_j[:, 0], x_j[:, 1], theta_j,
                           np.cos(theta_j), np.sin(theta_j))


def meeting_point(x_i: ArrayLike, theta_i: float, x_j: ArrayLike, theta_j: float) -> NDArray[np.float64]:
    """The input ``u_ij`` at which agents i and j are at the same place (docs/spec.md §1).

    Parameters
    ----------
    x_i, x_j : array_like, shape (2,)
        Start positions.
    theta_i, theta_j : float
        Orientations in radians.

    Returns
    -------
    ndarray, shape (2,)
        ``u_ij``.  Swapping the agents gives the same point to a few ulps;
        :meth:`orderbench.Instance.meeting_point` evaluates every pair with the lower
        index first, as :func:`all_meeting_points` does, so those two agree bitwise.

    Raises
    ------
    ValueError
        If the orientations are equal within :data:`ORIENTATION_TOLERANCE_RAD` and the
        agents start apart (they can never meet).  Co-located parallel agents are together
        for every input; their meeting point is taken to be ``u = 0``.
    """
    xi = np.asarray(x_i, dtype=np.float64).reshape(2)
    xj = np.asarray(x_j, dtype=np.float64).reshape(2)
    th = np.array([theta_i, theta_j], dtype=np.float64)
    c, s = np.cos(th), np.sin(th)
    ux, uy, parallel = _meeting_inputs(
        xi[0:1], xi[1:2], th[0:1], xj[0:1], xj[1:2], th[1:2], c[1:2], s[1:2]
    )
    if parallel[0]:
        if np.array_equal(xi, xj):
            return np.zeros(2)
        raise ValueError("agents with equal orientations cannot meet")
    return np.array([ux[0], uy[0]])


#: Rows per block in :func:`all_meeting_points`: small enough that a block's temporaries
#: stay in cache, large enough that the Python loop costs nothing.
_BLOCK_ROWS = 64


def all_meeting_points(
    positions: ArrayLike, orientations: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Meeting points of every pair at once (vectorised; n = 2000 in about 0.2 s).

    Each pair is evaluated once, lower index first, and mirrored, so the result is bitwise
    symmetric and bitwise equal to :meth:`orderbench.Instance.meeting_point`.

    Returns
    -------
    points : ndarray, shape (n, n, 2)
        ``points[i, j] = u_ij`` (zero on the diagonal and for pairs that cannot meet).
    can_meet : ndarray of bool, shape (n, n)
        ``True`` where ``i != j`` and the pair has a meeting point: the orientations
        differ by more than :data:`ORIENTATION_TOLERANCE_RAD` modulo 2 pi, or the agents
        start at the same place (then ``u_ij = 0``).
    """
    x = np.asarray(positions, dtype=np.float64)
    th = np.asarray(orientations, dtype=np.float64)
    n = len(th)
    px, py = x[:, 0], x[:, 1]
    c, s = np.cos(th), np.sin(th)
    # Complex storage viewed as (n, n, 2) floats: one write per block instead of two
    # strided ones.
    z = np.zeros((n, n), dtype=np.complex128)
    can_meet = np.zeros((n, n), dtype=np.bool_)
    for r0 in range(0, n, _BLOCK_ROWS):
        r1 = min(n, r0 + _BLOCK_ROWS)
        rows, cols = slice(r0, r1), slice(r0, n)
        ux, uy, parallel = _meeting_inputs(
            px[rows, None], py[rows, None], th[rows, None],
            px[None, cols], py[None, cols], th[None, cols], c[None, cols], s[None, cols],
        )
        block = np.empty(ux.shape, dtype=np.complex128)
        block.real = ux
        block.imag = uy
        meet = ~parallel
        if not meet.all():
            block[parallel] = 0.0
            pi, pj = np.nonzero(parallel)
            meet[pi, pj] = (px[r0 + pi] == px[r0 + pj]) & (py[r0 + pi] == py[r0 + pj])
        # Upper part of the block rows, then its mirror; the square on the diagonal gets
        # its lower triangle from its own upper triangle.
        z[rows, cols] = block
        z[cols, rows] = block.T
        can_meet[rows, cols] = meet
        can_meet[cols, rows] = meet.T
        m = r1 - r0
        upper = np.triu(np.ones((m, m), dtype=np.bool_), k=1)
        square = block[:, :m]
        z[rows, rows] = np.where(upper, square, square.T)
        sq_meet = meet[:, :m]
        can_meet[rows, rows] = np.where(upper, sq_meet, sq_meet.T)
    np.fill_diagonal(z, 0.0)
    np.fill_diagonal(can_meet, False)
    points = z.view(np.float64).reshape(n, n, 2)
    return points, can_meet


def meeting_place(x_i: ArrayLike, theta_i: float, u_ij: ArrayLike) -> NDArray[np.float64]:
    """Where in the workspace agent i is at input ``u_ij``: ``xhat_ij = x_i + R_i u_ij``."""
    return np.asarray(x_i, dtype=np.float64) + rotation(theta_i) @ np.asarray(u_ij, dtype=np.float64)


def positions_at(positions: ArrayLike, orientations: ArrayLike, u: ArrayLike) -> NDArray[np.float64]:
    """Every agent's position for one input ``u`` (shape (2,)) or many (shape (m, 2)).

    Returns shape (n, 2) for one input and (m, n, 2) for m inputs.
    """
    x = np.asarray(positions, dtype=np.float64)
    R = rotation(np.asarray(orientations, dtype=np.float64))  # (n, 2, 2)
    uu = np.asarray(u, dtype=np.float64)
    if uu.ndim == 1:
        return x + np.einsum("nab,b->na", R, uu)
    return x[None] + np.einsum("nab,mb->mna", R, uu)


def positions_along(
    positions: ArrayLike, orientations: ArrayLike, polyline: ArrayLike, samples_per_leg: int = 32
) -> NDArray[np.float64]:
    """Agent positions along a polyline of inputs, sampled ``samples_per_leg`` times a leg.

    Returns shape (m, n, 2) with ``m = (len(polyline) - 1) * samples_per_leg + 1``; the
    first sample of each leg is its start vertex and the last sample is the final vertex.

    Raises
    ------
    ValueError
        If the polyline is not of shape (k, 2) with k >= 1, or ``samples_per_leg < 1``.
    """
    P = np.asarray(polyline, dtype=np.float64)
    if P.ndim != 2 or P.shape[1] != 2 or len(P) < 1:
        raise ValueError(f"polyline must have shape (k, 2) with k >= 1, got {P.shape}")
    if samples_per_leg < 1:
        raise ValueError(f"samples_per_leg must be >= 1, got {samples_per_leg}")
    if len(P) == 1:
        return positions_at(positions, orientations, P)
    t = np.linspace(0.0, 1.0, samples_per_leg, endpoint=False)
    legs = P[:-1, None, :] + t[None, :, None] * (P[1:] - P[:-1])[:, None, :]
    inputs = np.concatenate([legs.reshape(-1, 2), P[-1:]], axis=0)
    return positions_at(positions, orientations, inputs)
