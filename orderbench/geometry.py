"""Rotations and meeting points of agents that share one input (SPEC 1).

Agent i is at ``x_i + R(theta_i) u``.  Identifying the plane with the complex numbers,
``R(theta) u`` is ``exp(i theta) * u`` and the meeting condition
``x_i + R_i u = x_j + R_j u`` becomes ``u = (z_j - z_i) / (exp(i theta_i) - exp(i theta_j))``.

The denominator is where precision is lost: for near-equal orientations the two unit
vectors are almost the same and their difference cancels.  We use the exact identity
``exp(ia) - exp(ib) = 2i sin((a - b)/2) exp(i (a + b)/2)``; ``a - b`` of two close floats
is exact (Sterbenz), so the meeting point keeps full float64 relative accuracy however
badly conditioned the pair is.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

#: Two orientations closer than this (radians, after wrapping to (-pi, pi]) are treated as
#: equal: such agents move in formation and cannot meet (unless they start at the same
#: place).  A pair just above the tolerance meets about 1e12 x its distance away.
ORIENTATION_TOLERANCE_RAD = 1e-12


def rotation(theta: float | ArrayLike) -> NDArray[np.float64]:
    """Rotation matrix ``R(theta)``; for an array of angles a stack of shape ``(..., 2, 2)``."""
    t = np.asarray(theta, dtype=np.float64)
    c, s = np.cos(t), np.sin(t)
    return np.stack([np.stack([c, -s], axis=-1), np.stack([s, c], axis=-1)], axis=-2)


def wrap_angle(theta: float | ArrayLike) -> NDArray[np.float64]:
    """Map angles to (-pi, pi]."""
    t = np.asarray(theta, dtype=np.float64)
    w = np.remainder(t + np.pi, 2.0 * np.pi) - np.pi
    return np.where(w == -np.pi, np.pi, w)


def orientation_gap(theta_i: float | ArrayLike, theta_j: float | ArrayLike) -> NDArray[np.float64]:
    """Absolute orientation difference wrapped to [0, pi]."""
    d = np.asarray(theta_i, dtype=np.float64) - np.asarray(theta_j, dtype=np.float64)
    return np.abs(wrap_angle(d))


def _meeting_denominator(theta_i: NDArray[np.float64], theta_j: NDArray[np.float64]) -> NDArray:
    """``exp(i theta_i) - exp(i theta_j)`` computed without cancellation."""
    half_diff = 0.5 * (theta_i - theta_j)
    mean = 0.5 * (theta_i + theta_j)
    return 2j * np.sin(half_diff) * np.exp(1j * mean)


def meeting_point(x_i: ArrayLike, theta_i: float, x_j: ArrayLike, theta_j: float) -> NDArray[np.float64]:
    """The input ``u_ij`` at which agents i and j are at the same place (SPEC 1).

    Raises
    ------
    ValueError
        If the orientations are equal within :data:`ORIENTATION_TOLERANCE_RAD` and the
        agents start apart (they can never meet).  Co-located parallel agents are together
        for every input; their meeting point is taken to be ``u = 0``.
    """
    xi = np.asarray(x_i, dtype=np.float64)
    xj = np.asarray(x_j, dtype=np.float64)
    if orientation_gap(theta_i, theta_j) <= ORIENTATION_TOLERANCE_RAD:
        if np.array_equal(xi, xj):
            return np.zeros(2)
        raise ValueError("agents with equal orientations cannot meet")
    dz = complex(xj[0] - xi[0], xj[1] - xi[1])
    u = dz / complex(_meeting_denominator(np.float64(theta_i), np.float64(theta_j)))
    return np.array([u.real, u.imag])


def all_meeting_points(
    positions: ArrayLike, orientations: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Meeting points of every pair at once.

    Returns
    -------
    points : ndarray, shape (n, n, 2)
        ``points[i, j] = u_ij`` (symmetric; zero on the diagonal and for pairs that
        cannot meet).
    can_meet : ndarray of bool, shape (n, n)
        ``True`` where ``i != j`` and the pair has a meeting point.
    """
    x = np.asarray(positions, dtype=np.float64)
    th = np.asarray(orientations, dtype=np.float64)
    z = x[:, 0] + 1j * x[:, 1]
    n = len(th)
    parallel = orientation_gap(th[:, None], th[None, :]) <= ORIENTATION_TOLERANCE_RAD
    colocated = (x[:, None, 0] == x[None, :, 0]) & (x[:, None, 1] == x[None, :, 1])
    denom = _meeting_denominator(th[:, None], th[None, :])
    with np.errstate(divide="ignore", invalid="ignore"):
        u = (z[None, :] - z[:, None]) / np.where(parallel, 1.0, denom)
    u = np.where(parallel, 0.0, u)
    can_meet = ~parallel | colocated
    np.fill_diagonal(can_meet, False)
    points = np.empty((n, n, 2))
    points[..., 0] = u.real
    points[..., 1] = u.imag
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

    Returns shape (m, n, 2) with ``m = (len(polyline) - 1) * samples_per_leg + 1``.
    """
    P = np.asarray(polyline, dtype=np.float64)
    if len(P) == 1:
        return positions_at(positions, orientations, P)
    t = np.linspace(0.0, 1.0, samples_per_leg, endpoint=False)
    legs = P[:-1, None, :] + t[None, :, None] * (P[1:] - P[:-1])[:, None, :]
    inputs = np.concatenate([legs.reshape(-1, 2), P[-1:]], axis=0)
    return positions_at(positions, orientations, inputs)
