"""The smallest circle enclosing a set of points (Welzl's randomised incremental algorithm).

Used for the gathering radius ``r0`` at ``u = 0``, for the exact radius of the disc at any
given input, and inside the cutting-plane method of :mod:`orderbench.systems.gathering`.

The classic three nested loops of Welzl's algorithm (in its iterative, Seidel-style form)
run in expected O(n) time once the points are in random order.  Each loop here searches
for the *next* point outside the current circle with one vectorised numpy scan, so Python
only runs once per change of circle (expected O(log n) times per level), which keeps
n = 10,000 points at a few milliseconds.

References
----------
E. Welzl, "Smallest enclosing disks (balls and ellipsoids)", LNCS 555, 1991.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

#: A point counts as inside a circle when its distance exceeds the radius by at most this
#: fraction of the point set's extent: the circles are built from float64 coordinates, so
#: a point on the boundary may come out a few ulps outside.
RELATIVE_INCLUSION_TOLERANCE = 1e-12


@dataclass(frozen=True)
class Circle:
    """A circle enclosing a point set.

    Attributes
    ----------
    centre : ndarray, shape (2,)
    radius : float
        The largest distance from ``centre`` to any of the points (recomputed, so the
        circle provably contains them all).
    support : tuple of int
        Indices (into the input) of the 1-3 points that define the circle.
    """

    centre: NDArray[np.float64]
    radius: float
    support: tuple[int, ...]


def _circle_two(a: NDArray, b: NDArray) -> tuple[NDArray, float]:
    c = 0.5 * (a + b)
    return c, float(np.hypot(*(a - c)))


def _circle_three(a: NDArray, b: NDArray, c: NDArray) -> tuple[NDArray, float]:
    """Circumcircle; for (nearly) collinear points the circle on the farthest pair."""
    bx, by = b - a
    cx, cy = c - a
    d = 2.0 * (bx * cy - by * cx)
    scale = max(bx * bx + by * by, cx * cx + cy * cy)
    if abs(d) <= 1e-14 * scale:
        pairs = [(a, b), (a, c), (b, c)]
        return max((_circle_two(p, q) for p, q in pairs), key=lambda cr: cr[1])
    b2 = bx * bx + by * by
    c2 = cx * cx + cy * cy
    ux = (cy * b2 - by * c2) / d
    uy = (bx * c2 - cx * b2) / d
    centre = a + np.array([ux, uy])
    return centre, float(np.hypot(ux, uy))


def _first_outside(points: NDArray, start: int, stop: int, centre: NDArray, radius: float,
                   tol: float) -> int:
    """Index of the first point in ``points[start:stop]`` outside the circle, or -1."""
    if start >= stop:
        return -1
    d = points[start:stop] - centre
    outside = np.hypot(d[:, 0], d[:, 1]) > radius + tol
    k = int(np.argmax(outside))
    return start + k if outside[k] else -1


def smallest_enclosing_circle(points: ArrayLike, rng: np.random.Generator | None = None) -> Circle:
    """The smallest circle containing every point.

    Parameters
    ----------
    points : array_like, shape (n, 2)
        n >= 1 points.
    rng : numpy.random.Generator, optional
        Source of the random order (expected linear time needs it); a fixed PCG64(0)
        generator if omitted, so results are reproducible.

    Returns
    -------
    Circle

    Raises
    ------
    ValueError
        If ``points`` is empty or not of shape (n, 2).

    Examples
    --------
    >>> c = smallest_enclosing_circle([[0, 0], [2, 0], [1, 0.5]])
    >>> float(c.radius)
    1.0
    """
    P0 = np.asarray(points, dtype=np.float64)
    if P0.ndim != 2 or P0.shape[1] != 2 or len(P0) == 0:
        raise ValueError(f"points must have shape (n, 2) with n >= 1, got {P0.shape}")
    rng = rng if rng is not None else np.random.Generator(np.random.PCG64(0))
    perm = rng.permutation(len(P0))
    P = P0[perm]
    extent = float(np.max(np.abs(P - P[0]))) if len(P) > 1 else 0.0
    tol = RELATIVE_INCLUSION_TOLERANCE * max(extent, np.finfo(float).tiny)
    n = len(P)
    centre, radius, support = P[0].copy(), 0.0, (0,)
    i = _first_outside(P, 1, n, centre, radius, tol)
    while i >= 0:
        # Point i lies on the boundary of the smallest circle of P[:i + 1].
        centre, radius, support = P[i].copy(), 0.0, (i,)
        j = _first_outside(P, 0, i, centre, radius, tol)
        while j >= 0:
            centre, radius = _circle_two(P[i], P[j])
            support = (i, j)
            k = _first_outside(P, 0, j, centre, radius, tol)
            while k >= 0:
                centre, radius = _circle_three(P[i], P[j], P[k])
                support = (i, j, k)
                k = _first_outside(P, k + 1, j, centre, radius, tol)
            j = _first_outside(P, j + 1, i, centre, radius, tol)
        i = _first_outside(P, i + 1, n, centre, radius, tol)
    d = P - centre
    radius = float(np.max(np.hypot(d[:, 0], d[:, 1])))
    return Circle(centre=centre, radius=radius, support=tuple(int(perm[s]) for s in support))
