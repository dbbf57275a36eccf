"""Collision-free inputs (docs/spec.md §6.2, paper IV-D).

Agents are discs of radius ``rho``.  Agents i and j are ``d_ij(u) = ||(R_i - R_j) u + x_i -
x_j|| = s_ij ||u - u_ij||`` apart, with ``s_ij = 2 |sin((theta_i - theta_j) / 2)|``, so they
overlap exactly for u in the open disc centred at ``u_ij`` with radius
``2 rho / s_ij = 2 rho / sqrt(2 - 2 cos(theta_i - theta_j))`` (the pair's own
orientations; docs/spec.md §6.2 corrects the paper's typo).  Pairs with equal orientations have no
disc: their distance never changes, and if it is below ``2 rho`` they always overlap.

:func:`plan_collision_free_input` finds the exact shortest input path between a start and a
goal input that avoids every such disc (the tangent graph of
:mod:`orderbench.systems.tangent_graph`), or says why there is none, and checks the path by
sampling every agent's position densely along it.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from enum import Enum

import numpy as np
from numpy.typing import ArrayLike, NDArray

from orderbench import geometry
from orderbench.instance import Instance
from orderbench.systems.tangent_graph import (
    RELATIVE_CONTACT_TOLERANCE,
    PathPiece,
    shortest_path_among_discs,
)

logger = logging.getLogger(__name__)

#: The sampled check accepts agents this much closer than ``2 rho`` (relative): a path
#: that touches a collision disc brings two agents exactly into contact.
RELATIVE_CLEARANCE_TOLERANCE = 1e-7


class AvoidStatus(str, Enum):
    """Outcome of planning a collision-free input."""

    FOUND = "found"
    START_IN_COLLISION = "start-in-collision"
    GOAL_IN_COLLISION = "goal-in-collision"
    ALWAYS_IN_COLLISION = "always-in-collision"
    UNREACHABLE = "unreachable"

    def __str__(self) -> str:
        return self.value


@dataclass(frozen=True)
class CollisionDisc:
    """The open disc of inputs that put agents i and j (i < j) in collision."""

    i: int
    j: int
    centre: NDArray[np.float64]
    radius: float


@dataclass(frozen=True, eq=False)
class CollisionFreePath:
    """A shortest collision-free input path, or the reason there is none.

    Attributes
    ----------
    instance : Instance
    agent_radius : float
    start, goal : ndarray, shape (2,)
    status : AvoidStatus
    reason : str or None
        Why there is no path (None when found).
    discs : tuple of CollisionDisc
    pieces : tuple of PathPiece
        Segments and arcs in u-space (empty unless found).
    length : float or None
        Exact length in u-space (the distance every agent travels).
    min_distance : float or None
        Smallest distance between two agents over the dense samples of the path.
    colliding_pairs : tuple of (int, int)
        Pairs responsible for a start, goal or always-in-collision status.
    """

    instance: Instance
    agent_radius: float
    start: NDArray[np.float64]
    goal: NDArray[np.float64]
    status: AvoidStatus
    reason: str | None
    discs: tuple[CollisionDisc, ...]
    pieces: tuple[PathPiece, ...]
    length: float | None
    min_distance: float | None
    colliding_pairs: tuple[tuple[int, int], ...] = ()

    @property
    def found(self) -> bool:
        return self.status is AvoidStatus.FOUND

    def polyline(self, points_per_radian: float = 20.0) -> NDArray[np.float64]:
        """The path as points in u-space (arcs sampled), shape (m, 2)."""
        if not self.found:
            return np.empty((0, 2))
        pts = [self.start[None, :]]
        for piece in self.pieces:
            count = 2 if piece.kind == "segment" else max(3, int(abs(piece.sweep or 0.0)
                                                                 * points_per_radian) + 2)
            pts.append(piece.sample(count)[1:])
        return np.concatenate(pts, axis=0)

    def to_dict(self) -> dict[str, object]:
        """Numbers for ``orderbench avoid --json``."""
        return {
            "instance": self.instance.name,
            "n": self.instance.n,
            "agent_radius": self.agent_radius,
            "start": self.start.tolist(),
            "goal": self.goal.tolist(),
            "status": self.status.value,
            "reason": self.reason,
            "length": self.length,
            "min_distance": self.min_distance,
            "colliding_pairs": [list(p) for p in self.colliding_pairs],
            "discs": [{"pair": [d.i, d.j], "centre": d.centre.tolist(), "radius": d.radius}
                      for d in self.discs],
            "pieces": [p.to_dict() for p in self.pieces],
            "path": self.polyline().tolist(),
        }


def _parallel_mask(instance: Instance) -> NDArray[np.bool_]:
    """Pairs with equal orientations (within the core's tolerance): no collision disc."""
    th = instance.orientations
    return geometry.orientation_gap(th[:, None], th[None, :]) <= geometry.ORIENTATION_TOLERANCE_RAD


def collision_discs(instance: Instance, agent_radius: float) -> tuple[CollisionDisc, ...]:
    """The collision disc of every pair with different orientations (i < j)."""
    out = []
    th = instance.orientations
    pts = instance.meeting_points
    parallel = _parallel_mask(instance)
    for i, j in zip(*np.triu_indices(instance.n, k=1)):
        if parallel[i, j]:
            continue
        half_sin = abs(math.sin(0.5 * (th[i] - th[j])))
        out.append(CollisionDisc(int(i), int(j), np.array(pts[i, j]), agent_radius / half_sin))
    return tuple(out)


def _parallel_overlaps(instance: Instance, agent_radius: float) -> list[tuple[int, int]]:
    """Pairs with equal orientations closer than ``2 rho``: they overlap for every input."""
    x = instance.positions
    parallel = _parallel_mask(instance)
    return [(int(i), int(j)) for i, j in zip(*np.triu_indices(instance.n, k=1))
            if parallel[i, j] and math.hypot(*(x[i] - x[j])) < 2.0 * agent_radius]


def pairs_in_collision(discs: tuple[CollisionDisc, ...], u: NDArray) -> list[tuple[int, int]]:
    """Pairs whose (open) collision disc contains the input ``u``."""
    return [(d.i, d.j) for d in discs
            if math.hypot(*(u - d.centre)) < d.radius * (1.0 - RELATIVE_CONTACT_TOLERANCE)]


def min_pair_distance_along(instance: Instance, pieces: tuple[PathPiece, ...],
                            samples: int = 4000) -> float:
    """Smallest distance between any two agents at dense samples of the path.

    Uses the agents' positions ``x_i + R_i u`` directly (not the disc model), so it checks
    the planner independently.  Samples are spread over the pieces by length.
    """
    if instance.n < 2:
        return math.inf
    total = sum(p.length for p in pieces)
    inputs = []
    for p in pieces:
        share = max(16, math.ceil(samples * p.length / total)) if total > 0 else 16
        inputs.append(p.sample(share))
    if not inputs:
        return math.inf
    u = np.concatenate(inputs, axis=0)
    iu, ju = np.triu_indices(instance.n, k=1)
    best = math.inf
    for lo in range(0, len(u), 512):  # bound memory: chunk of inputs x all pairs
        pos = instance.positions_at(u[lo:lo + 512])  # (m, n, 2)
        d = pos[:, iu, :] - pos[:, ju, :]
        best = min(best, float(np.min(np.hypot(d[..., 0], d[..., 1]))))
    return best


def plan_collision_free_input(instance: Instance, agent_radius: float, start: ArrayLike,
                              goal: ArrayLike) -> CollisionFreePath:
    """The shortest collision-free input path from ``start`` to ``goal`` (both inputs).

    Parameters
    ----------
    instance : Instance
    agent_radius : float
        ``rho > 0``: every agent is a disc of this radius.
    start, goal : array_like, shape (2,)
        Inputs ``u(0)`` and ``u(1)``.

    Returns
    -------
    CollisionFreePath
        Status ``found`` with the exact shortest path (segments and arcs), or one of
        ``always-in-collision``, ``start-in-collision``, ``goal-in-collision``,
        ``unreachable`` with a reason.

    Raises
    ------
    ValueError
        If ``agent_radius`` is not positive and finite or start/goal are not 2-vectors.
    RuntimeError
        If the sampled check finds two agents overlapping on a returned path (a bug).
    """
    if not (math.isfinite(agent_radius) and agent_radius > 0):
        raise ValueError(f"agent radius must be positive and finite, got {agent_radius}")
    S = np.asarray(start, dtype=np.float64).reshape(-1)
    G = np.asarray(goal, dtype=np.float64).reshape(-1)
    if S.shape != (2,) or G.shape != (2,) or not (np.all(np.isfinite(S)) and np.all(np.isfinite(G))):
        raise ValueError("start and goal must be finite 2-vectors")
    discs = collision_discs(instance, agent_radius)

    def fail(status: AvoidStatus, reason: str, pairs: list[tuple[int, int]]) -> CollisionFreePath:
        logger.info("avoid: %s (%s)", status, reason)
        return CollisionFreePath(instance, agent_radius, S, G, status, reason, discs, (), None,
                                 None, tuple(pairs))

    always = _parallel_overlaps(instance, agent_radius)
    if always:
        return fail(AvoidStatus.ALWAYS_IN_COLLISION,
                    f"agents {_pairs_text(always)} have equal orientations and are closer than "
                    f"2 x radius = {2 * agent_radius:g}: they overlap for every input", always)
    for status, u, word in ((AvoidStatus.START_IN_COLLISION, S, "start"),
                            (AvoidStatus.GOAL_IN_COLLISION, G, "goal")):
        hit = pairs_in_collision(discs, u)
        if hit:
            return fail(status, f"the {word} input puts agents {_pairs_text(hit)} in collision",
                        hit)
    centres = np.array([d.centre for d in discs]).reshape(-1, 2)
    radii = np.array([d.radius for d in discs])
    result = shortest_path_among_discs(S, G, centres, radii)
    if not result.found:
        return fail(AvoidStatus.UNREACHABLE, "the goal is unreachable: overlapping collision "
                    "discs separate it from the start in u-space", [])
    assert result.pieces is not None and result.length is not None
    min_distance = min_pair_distance_along(instance, result.pieces)
    if min_distance < 2.0 * agent_radius * (1.0 - RELATIVE_CLEARANCE_TOLERANCE):
        raise RuntimeError(f"planned path brings two agents to {min_distance:.12g} < 2 x radius "
                           f"= {2 * agent_radius:.12g} (tangent graph bug)")
    logger.info("avoid: length %.12g over %d pieces, tangent graph %d nodes / %d edges",
                result.length, len(result.pieces), result.graph_nodes, result.graph_edges)
    return CollisionFreePath(instance, agent_radius, S, G, AvoidStatus.FOUND, None, discs,
                             result.pieces, result.length,
                             min_distance if math.isfinite(min_distance) else None)


def _pairs_text(pairs: list[tuple[int, int]], limit: int = 5) -> str:
    text = ", ".join(f"{i}-{j}" for i, j in pairs[:limit])
    return text + (f" (and {len(pairs) - limit} more pairs)" if len(pairs) > limit else "")
