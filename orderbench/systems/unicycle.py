"""Unicycle agents (docs/spec.md §6.3, paper V): one turning-rate input for every agent.

Every agent drives forward at unit speed and receives the same turning rate ``v(t)``.
The reference unicycle (start ``u = 0``, heading 0) traces the input curve ``u(t)``; agent
i, starting at ``x_i`` with heading ``theta_i``, is at ``x_i + R(theta_i) u(t)`` with
heading ``theta_i + theta(t)`` (invariance of unicycle motion under rigid motions), so
agents still meet at the inputs ``u_ij``; only the input must now be a forward path with
turning radius at least ``rho``.

Ordering without propagation under this model
---------------------------------------------
Agent 0 must meet agents 1..n-1 at ``u_01, ..., u_0(n-1)``.  The *shortest-leg model*
drives each leg as the shortest forward path from the pose left by the previous leg to
the next meeting point (:func:`~orderbench.systems.dubins.shortest_path_to_point`); the
heading at a point therefore depends on the whole order so far, and the cost of an order
is a fold over its legs.

What is exact, precisely:

* each leg is the exact shortest path from its start pose to its point (CS/CC closed
  forms);
* ``method="exact"`` enumerates every order (depth-first with shared prefixes and a
  cost-so-far bound) and returns a minimum over orders **of the shortest-leg cost**: it
  is optimal in the shortest-leg model, and in that model only;
* that minimum is an upper bound on the true optimum over all curvature-bounded inputs,
  which may drive a leg longer than necessary to arrive with a better heading;
* the Euclidean (point-agent) optimum over all orders, problem A's optimum, is a lower
  bound on both.  The straight-line length of the *returned* order
  (``euclidean_length``) is a lower bound on that tour's length only, not on the optimum:
  another order may be longer for point agents and still shorter for unicycles.

The JSON record (:meth:`UnicycleTour.to_dict`) therefore names the model (``"model":
"shortest-leg"``), says with ``exact`` whether the order is optimal in it, and keeps the
status words of solve results for the unicycle problem itself: ``optimal`` only for a tour
of at most one leg found by the exact method (one shortest forward path to one point is
the true optimum), ``feasible`` otherwise (a verified input, optimality not proven).

``method="heuristic"``: nearest neighbour by leg length, then 2-opt and or-opt moves,
each move re-evaluating the whole fold (headings change downstream of a move).
"""

from __future__ import annotations

import itertools
import logging
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from orderbench.instance import Instance
from orderbench.systems.dubins import ORIGIN_POSE, ForwardPath, Pose, shortest_path_to_point

logger = logging.getLogger(__name__)

#: ``method="auto"`` enumerates orders up to this n ((n-1)! orders: 40,320 at n = 9).
MAX_EXACT_N = 9

UnicycleMethod = Literal["auto", "exact", "heuristic"]

#: The cost model the orders are optimised in (each leg the shortest forward path from the
#: pose the previous legs left); named in every JSON record.
SHORTEST_LEG_MODEL = "shortest-leg"


@dataclass(frozen=True)
class AgentStates:
    """Positions (n, 2) and headings (n,) of every agent at one moment."""

    positions: NDArray[np.float64]
    headings: NDArray[np.float64]


def simulate_agents(instance: Instance, paths: Sequence[ForwardPath],
                    steps_per_radian: int = 400) -> list[AgentStates]:
    """Integrate every agent's own unicycle ODE under the common turning rate.

    Each agent starts at ``(x_i, theta_i)``; the turning rate of the concatenated paths is
    applied to all of them and the equations ``x' = (cos h, sin h), h' = v`` are
    integrated with classical Runge-Kutta (the rate is constant on each segment, so RK4
    is applied segment by segment and converges at fourth order).  Nothing here uses the
    identity ``x_i + R(theta_i) u``; that is what makes it a check.

    Returns
    -------
    list of AgentStates
        The states at the end of each path.
    """
    pos = np.array(instance.positions, dtype=np.float64)
    head = np.array(instance.orientations, dtype=np.float64)
    out = []
    for path in paths:
        for seg in path.segments:
            if seg.length <= 0:
                continue
            k = seg.curvature(path.turning_radius)
            # A straight is integrated exactly in one step; arcs get steps per radian.
            steps = 1 if k == 0.0 else max(8, math.ceil(abs(k) * seg.length * steps_per_radian))
            h = seg.length / steps
            for _ in range(steps):
                # RK4 for (p, heading) with constant rate k; k1..k4 of the position part.
                k1 = np.column_stack([np.cos(head), np.sin(head)])
                hm = head + 0.5 * h * k
                k2 = np.column_stack([np.cos(hm), np.sin(hm)])
                he = head + h * k
                k4 = np.column_stack([np.cos(he), np.sin(he)])
                pos = pos + (h / 6.0) * (k1 + 4.0 * k2 + k4)  # k3 == k2 for a constant rate
                head = he
        out.append(AgentStates(pos.copy(), head.copy()))
    return out


@dataclass(frozen=True, eq=False)
class UnicycleTour:
    """Agent 0 meets every other agent; each leg a forward path of bounded curvature.

    Attributes
    ----------
    instance : Instance
    turning_radius : float
    order : tuple of int
        Informees in visiting order.
    legs : tuple of ForwardPath
        ``legs[k]`` drives from the previous meeting point to ``u_0,order[k]``.
    method : str
    exact : bool
        True when the order is a proven minimum of the shortest-leg cost (optimal in the
        shortest-leg model; an upper bound on the true unicycle optimum).
    euclidean_length : float
        Length of the straight-line polyline through the same points in the same order
        (point agents): a lower bound on this tour's length, not on the optimum.
    meeting_error : float
        Largest distance, over the legs, between agent 0, agent ``order[k]`` and the
        meeting place ``xhat_0j`` after simulating the agents (:func:`simulate_agents`).
    final_headings : ndarray, shape (n,)
        Every agent's heading at the end.
    runtime_s : float
    """

    instance: Instance
    turning_radius: float
    order: tuple[int, ...]
    legs: tuple[ForwardPath, ...]
    method: str
    exact: bool
    euclidean_length: float
    meeting_error: float
    final_headings: NDArray[np.float64]
    runtime_s: float

    @property
    def length(self) -> float:
        return math.fsum(leg.length for leg in self.legs)

    def input_curve(self, spacing: float | None = None) -> NDArray[np.float64]:
        """The input ``u(t)`` as points, shape (m, 2)."""
        step = spacing if spacing is not None else self.turning_radius / 20.0
        parts = [leg.sample(step) for leg in self.legs]
        if not parts:
            return np.zeros((1, 2))
        return np.concatenate([parts[0]] + [p[1:] for p in parts[1:]], axis=0)

    @property
    def status(self) -> str:
        """``optimal`` or ``feasible`` for the unicycle problem itself (not for the model).

        Only a single leg of the exact method is proven optimal: the shortest forward path
        from the start pose to one point.  With two or more legs the shortest-leg optimum
        is an upper bound on the true optimum, so the tour is only ``feasible``.
        """
        return "optimal" if self.exact and len(self.legs) <= 1 else "feasible"

    def to_dict(self) -> dict[str, object]:
        """Numbers for ``orderbench unicycle --json``."""
        return {
            "instance": self.instance.name,
            "n": self.instance.n,
            "turning_radius": self.turning_radius,
            "model": SHORTEST_LEG_MODEL,
            "status": self.status,
            "method": self.method,
            "exact": self.exact,
            "order": list(self.order),
            "meetings": [[0, j] for j in self.order],
            "length": self.length,
            "euclidean_length": self.euclidean_length,
            "meeting_error": self.meeting_error,
            "legs": [leg.to_dict() for leg in self.legs],
            "final_headings": self.final_headings.tolist(),
            "runtime_s": self.runtime_s,
            "path": self.input_curve().tolist(),
        }


def fold_legs(points: NDArray, order: Sequence[int], turning_radius: float,
              start: Pose = ORIGIN_POSE) -> list[ForwardPath]:
    """The shortest-leg paths visiting ``points[order[0]], points[order[1]], ...``."""
    legs = []
    pose = start
    for j in order:
        leg = shortest_path_to_point(points[j], turning_radius, pose)
        legs.append(leg)
        pose = leg.end
    return legs


def _order_cost(points: NDArray, order: Sequence[int], rho: float) -> float:
    return math.fsum(leg.length for leg in fold_legs(points, order, rho))


def _exact_order(points: NDArray, rho: float) -> tuple[int, ...]:
    """Minimum shortest-leg cost over all orders: DFS sharing prefixes, pruned by cost."""
    targets = list(range(1, len(points)))
    best_cost = math.inf
    best: tuple[int, ...] = ()
    # A good first incumbent makes the cost bound prune from the start.
    seed_order = _nearest_neighbour(points, rho)
    best_cost, best = _order_cost(points, seed_order, rho), tuple(seed_order)

    def dfs(pose: Pose, cost: float, prefix: list[int], left: set[int]) -> None:
        nonlocal best_cost, best
        if not left:
            if cost < best_cost:
                best_cost, best = cost, tuple(prefix)
            return
        # Every remaining point must still be reached: at least the farthest straight line.
        far = max(math.hypot(points[j][0] - pose.x, points[j][1] - pose.y) for j in left)
        if cost + far >= best_cost:
            return
        for j in sorted(left):
            leg = shortest_path_to_point(points[j], rho, pose)
            prefix.append(j)
            left.remove(j)
            dfs(leg.end, cost + leg.length, prefix, left)
            left.add(j)
            prefix.pop()

    dfs(ORIGIN_POSE, 0.0, [], set(targets))
    return best


def _nearest_neighbour(points: NDArray, rho: float) -> list[int]:
    pose = ORIGIN_POSE
    left = set(range(1, len(points)))
    order = []
    while left:
        legs = {j: shortest_path_to_point(points[j], rho, pose) for j in left}
        j = min(legs, key=lambda k: (legs[k].length, k))
        order.append(j)
        left.remove(j)
        pose = legs[j].end
    return order


def _prefix_states(points: NDArray, order: Sequence[int], rho: float) -> tuple[list[Pose], list[float]]:
    """Pose before leg k and cost of legs 0..k-1, for k = 0..len(order)."""
    poses, costs = [ORIGIN_POSE], [0.0]
    for j in order:
        leg = shortest_path_to_point(points[j], rho, poses[-1])
        poses.append(leg.end)
        costs.append(costs[-1] + leg.length)
    return poses, costs


def _cost_from(points: NDArray, order: Sequence[int], first: int, pose: Pose, cost: float,
               bound: float, rho: float) -> float:
    """Cost of ``order`` given the pose and cost before leg ``first``; stops (returning
    inf) as soon as the partial cost reaches ``bound``."""
    for j in order[first:]:
        leg = shortest_path_to_point(points[j], rho, pose)
        cost += leg.length
        if cost >= bound:
            return math.inf
        pose = leg.end
    return cost


def _improve(points: NDArray, order: list[int], rho: float, max_passes: int = 50) -> list[int]:
    """2-opt (reverse a block) and or-opt (move a block of 1-3) until no move improves.

    A move changes the order from some position on; the legs before it are reused, and a
    candidate is abandoned once its partial cost reaches the incumbent's.
    """
    best = list(order)
    m = len(best)
    for _ in range(max_passes):
        poses, costs = _prefix_states(points, best, rho)
        best_cost = costs[-1]
        bound = best_cost - 1e-12 * max(1.0, best_cost)
        moves: list[tuple[int, list[int]]] = [
            (i, best[:i] + best[i:j + 1][::-1] + best[j + 1:])
            for i, j in itertools.combinations(range(m), 2)]
        for size in (1, 2, 3):
            for i in range(m - size + 1):
                block, rest = best[:i] + best[i + size:], best[i:i + size]
                moves += [(min(i, k), block[:k] + rest + block[k:])
                          for k in range(len(block) + 1) if k != i]
        improved = False
        for first, cand in moves:
            if _cost_from(points, cand, first, poses[first], costs[first], bound, rho) < bound:
                best, improved = cand, True
                break
        if not improved:
            break
    return best


def order_without_propagation(instance: Instance, turning_radius: float,
                              method: UnicycleMethod = "auto") -> UnicycleTour:
    """Order in which agent 0 meets everyone, for unicycle agents (shortest-leg model).

    Parameters
    ----------
    instance : Instance
    turning_radius : float
        Minimum turning radius ``rho > 0`` of every agent (= of the input curve).
    method : {"auto", "exact", "heuristic"}
        ``auto`` is exact for n <= :data:`MAX_EXACT_N`.

    Raises
    ------
    ValueError
        Bad turning radius or method; some agent cannot meet agent 0 (equal orientations);
        ``exact`` asked for n > :data:`MAX_EXACT_N` + 1.
    """
    if not (math.isfinite(turning_radius) and turning_radius > 0):
        raise ValueError(f"turning radius must be positive and finite, got {turning_radius}")
    if method not in ("auto", "exact", "heuristic"):
        raise ValueError(f"unknown method {method!r}; choose auto, exact or heuristic")
    n = instance.n
    unreachable = [j for j in range(1, n) if not instance.can_meet[0, j]]
    if unreachable:
        raise ValueError(f"agents {unreachable} have agent 0's orientation and start elsewhere: "
                         "they can never meet agent 0")
    if method == "exact" and n > MAX_EXACT_N + 1:
        raise ValueError(f"exact enumeration is for n <= {MAX_EXACT_N + 1}, got n = {n}")
    exact = method == "exact" or (method == "auto" and n <= MAX_EXACT_N)
    start = time.perf_counter()
    points = np.array(instance.meeting_points[0], dtype=np.float64)
    points[0] = 0.0
    if n == 1:
        order: tuple[int, ...] = ()
    elif exact:
        order = _exact_order(points, turning_radius)
    else:
        order = tuple(_improve(points, _nearest_neighbour(points, turning_radius), turning_radius))
    legs = fold_legs(points, order, turning_radius)
    tour = build_tour(instance, turning_radius, order, legs,
                      method="exact-enumeration" if exact else "nearest-neighbour+2opt+oropt",
                      exact=exact, runtime_s=time.perf_counter() - start)
    logger.info("unicycle %s: length %.9g (Euclidean %.9g), order %s", tour.method, tour.length,
                tour.euclidean_length, tour.order)
    return tour


def build_tour(instance: Instance, turning_radius: float, order: Sequence[int],
               legs: Sequence[ForwardPath], method: str = "given", exact: bool = False,
               runtime_s: float = 0.0) -> UnicycleTour:
    """Assemble a tour from given legs and check it by simulating the agents.

    ``legs[k]`` must end at ``u_0,order[k]``; any forward paths will do (used to draw
    different ways of meeting, as in the paper's Fig. 7).
    """
    order = tuple(int(j) for j in order)
    states = simulate_agents(instance, legs)
    error = 0.0
    for j, state in zip(order, states):
        place = instance.meeting_place(0, j)
        error = max(error, float(np.hypot(*(state.positions[0] - place))),
                    float(np.hypot(*(state.positions[j] - place))))
    pts = [np.zeros(2)] + [instance.meeting_points[0, j] for j in order]
    euclid = math.fsum(float(np.hypot(*(b - a))) for a, b in itertools.pairwise(pts))
    headings = states[-1].headings if states else np.array(instance.orientations)
    return UnicycleTour(instance=instance, turning_radius=float(turning_radius), order=order,
                        legs=tuple(legs), method=method, exact=exact, euclidean_length=euclid,
                        meeting_error=error, final_headings=headings, runtime_s=runtime_s)
