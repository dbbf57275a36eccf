"""Forward-only paths with a minimum turning radius (Dubins car) to a point, final heading free.

A unicycle moves forward at unit speed; its turning rate is bounded by ``1 / rho``.  The
shortest such path from a pose to a *point* (any final heading) is of type CS (a turn,
then straight) or CC (two turns in opposite directions) [1]_.  :func:`paths_to_point`
evaluates every CS and CC candidate in closed form (left or right first), and
:func:`shortest_path_to_point` returns the shortest, which is the exact optimum.

In the start pose's frame with the target at ``P``, the left turning circle is centred at
``c_L = (0, rho)``:

* **LS** (P outside the left circle, ``d = ||P - c_L|| >= rho``): the straight part is
  tangent to the circle, length ``sqrt(d^2 - rho^2)``; the turn ends at polar angle
  ``atan2(P - c_L) - acos(rho / d)`` about ``c_L``.
* **LR** (``rho <= d <= 3 rho``): after turning left by ``a`` the right circle's centre is
  ``c_L + 2 rho (sin a, -cos a)``, which must lie at distance ``rho`` from ``P``: the
  intersection of two circles gives ``a``, then the right turn ends at ``P``.
* **RS**, **RL**: the mirror images (``y -> -y``).

References
----------
.. [1] X.-N. Bui, P. Soueres, J.-D. Boissonnat, J.-P. Laumond, "Shortest path synthesis
   for Dubins non-holonomic robot", ICRA 1994 (paths to a point with free final heading
   are CS or CC).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class Pose:
    """A position and a heading (radians)."""

    x: float
    y: float
    heading: float

    @property
    def position(self) -> NDArray[np.float64]:
        return np.array([self.x, self.y])


#: The reference unicycle's start: ``u(0) = 0`` with heading 0.
ORIGIN_POSE = Pose(0.0, 0.0, 0.0)


@dataclass(frozen=True)
class PathSegment:
    """One piece of a forward path: a left turn, a right turn or a straight, by arc length."""

    kind: Literal["L", "R", "S"]
    length: float

    def curvature(self, turning_radius: float) -> float:
        """Signed turning rate at unit speed (left positive)."""
        return {"L": 1.0, "R": -1.0, "S": 0.0}[self.kind] / turning_radius


def advance(pose: Pose, segment: PathSegment, turning_radius: float,
            distance: float | None = None) -> Pose:
    """The pose after driving ``distance`` (default: all) along one segment, in closed form."""
    s = segment.length if distance is None else distance
    k = segment.curvature(turning_radius)
    h = pose.heading
    if k == 0.0:
        return Pose(pose.x + s * math.cos(h), pose.y + s * math.sin(h), h)
    h2 = h + k * s
    return Pose(pose.x + (math.sin(h2) - math.sin(h)) / k,
                pose.y + (math.cos(h) - math.cos(h2)) / k, h2)


@dataclass(frozen=True)
class ForwardPath:
    """A forward-only, curvature-bounded path of a unicycle from ``start``.

    Attributes
    ----------
    start : Pose
    turning_radius : float
    segments : tuple of PathSegment
    """

    start: Pose
    turning_radius: float
    segments: tuple[PathSegment, ...]

    @property
    def word(self) -> str:
        """Segment types, e.g. ``"LS"`` (zero-length segments dropped)."""
        return "".join(s.kind for s in self.segments if s.length > 0) or "-"

    @property
    def length(self) -> float:
        return math.fsum(s.length for s in self.segments)

    @property
    def end(self) -> Pose:
        pose = self.start
        for seg in self.segments:
            pose = advance(pose, seg, self.turning_radius)
        return pose

    def sample(self, spacing: float) -> NDArray[np.float64]:
        """Points along the path about ``spacing`` apart (start and end included), (m, 2)."""
        pts = [self.start.position[None, :]]
        pose = self.start
        for seg in self.segments:
            if seg.length <= 0:
                continue
            m = max(2, math.ceil(seg.length / spacing) + 1)
            for d in np.linspace(0.0, seg.length, m)[1:]:
                p = advance(pose, seg, self.turning_radius, float(d))
                pts.append(np.array([[p.x, p.y]]))
            pose = advance(pose, seg, self.turning_radius)
        return np.concatenate(pts, axis=0)

    def to_dict(self) -> dict[str, object]:
        end = self.end
        return {"word": self.word, "length": self.length,
                "segments": [[s.kind, s.length] for s in self.segments],
                "start": [self.start.x, self.start.y, self.start.heading],
                "end": [end.x, end.y, end.heading]}


def _ls_local(px: float, py: float, rho: float) -> tuple[float, float] | None:
    """Left-turn angle and straight length of the LS path to (px, py), heading 0 at origin."""
    vx, vy = px, py - rho
    d = math.hypot(vx, vy)
    if d < rho * (1.0 - 1e-12):
        return None
    d = max(d, rho)
    beta = math.atan2(vy, vx) - math.acos(min(1.0, rho / d))
    turn = (beta + 0.5 * math.pi) % TWO_PI
    return turn, math.sqrt(max(d * d - rho * rho, 0.0))


def _lr_local(px: float, py: float, rho: float) -> list[tuple[float, float]]:
    """Left then right turn angles of every LR path to (px, py).

    Plain floats, no numpy: this runs once per leg evaluation in the ordering searches.
    """
    vx, vy = px, py - rho  # P - c1 with c1 = (0, rho)
    d = math.hypot(vx, vy)
    if d < rho * (1.0 - 1e-12) or d > 3.0 * rho * (1.0 + 1e-12) or d == 0.0:
        return []
    d = min(max(d, rho), 3.0 * rho)
    # Intersections c2 of circle(c1, 2 rho) and circle(P, rho).
    along = (3.0 * rho * rho + d * d) / (2.0 * d)
    off = math.sqrt(max(4.0 * rho * rho - along * along, 0.0))
    ex, ey = vx / d, vy / d
    out = []
    for sign in ((1.0, -1.0) if off > 0 else (1.0,)):
        dx = along * ex - sign * off * ey  # c2 - c1
        dy = along * ey + sign * off * ex
        a = math.atan2(dx, -dy) % TWO_PI
        # Switch point q = c1 + rho (sin a, -cos a) = c2 - (c2 - c1) / 2.
        phi_q = math.atan2(-0.5 * dy, -0.5 * dx)
        phi_p = math.atan2(py - (rho + dy), px - dx)
        b = (phi_q - phi_p) % TWO_PI  # clockwise sweep about c2
        out.append((a, b))
    return out


def paths_to_point(target: ArrayLike, turning_radius: float,
                   start: Pose = ORIGIN_POSE) -> list[ForwardPath]:
    """Every CS and CC path from ``start`` to ``target`` (final heading free), shortest first.

    Raises
    ------
    ValueError
        If the turning radius is not positive and finite.
    """
    rho = float(turning_radius)
    if not (math.isfinite(rho) and rho > 0):
        raise ValueError(f"turning radius must be positive and finite, got {turning_radius}")
    tx, ty = float(target[0]), float(target[1])  # type: ignore[index]
    c, s = math.cos(start.heading), math.sin(start.heading)
    dx, dy = tx - start.x, ty - start.y
    px, py = c * dx + s * dy, -s * dx + c * dy  # target in the start pose's frame
    if px == 0.0 and py == 0.0:
        return [ForwardPath(start, rho, ())]
    out = []
    for mirror, first, second in ((1.0, "L", "R"), (-1.0, "R", "L")):
        cs = _ls_local(px, mirror * py, rho)
        if cs is not None:
            out.append(ForwardPath(start, rho, (PathSegment(first, rho * cs[0]),
                                                PathSegment("S", cs[1]))))
        for a, b in _lr_local(px, mirror * py, rho):
            out.append(ForwardPath(start, rho, (PathSegment(first, rho * a),
                                                PathSegment(second, rho * b))))
    out.sort(key=lambda p: p.length)
    return out


def shortest_path_to_point(target: ArrayLike, turning_radius: float,
                           start: Pose = ORIGIN_POSE) -> ForwardPath:
    """The shortest forward path with minimum turning radius to a point, heading free.

    Examples
    --------
    >>> round(shortest_path_to_point([2.0, 0.0], 1.0).length, 12)
    2.0
    >>> round(shortest_path_to_point([1.0, 1.0], 1.0).length / math.pi, 12)  # quarter turn
    0.5
    """
    return paths_to_point(target, turning_radius, start)[0]
