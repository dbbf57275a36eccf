"""Collision-free inputs: exact tangent-graph paths against a sampled visibility graph,
sampled clearance along returned paths, and the reasons for failure."""

from __future__ import annotations

import math

import networkx as nx
import numpy as np
import pytest

from orderbench.generate import generate
from orderbench.instance import Instance
from orderbench.systems.collision import (
    AvoidStatus,
    collision_discs,
    min_pair_distance_along,
    plan_collision_free_input,
)
from orderbench.systems.tangent_graph import shortest_path_among_discs


def _visible_matrix(nodes, centres, radii):
    """Independent segment test for all node pairs: the closest point of each segment to
    each disc centre must lie outside the open disc."""
    P = np.asarray(nodes)
    i, j = np.triu_indices(len(P), k=1)
    ok = np.ones(len(i), dtype=bool)
    for c, r in zip(centres, radii):
        p, d = P[i], P[j] - P[i]
        dd = np.sum(d * d, axis=1)
        t = np.clip(np.sum((c - p) * d, axis=1) / np.where(dd > 0, dd, 1.0), 0.0, 1.0)
        closest = p + t[:, None] * d
        ok &= np.hypot(closest[:, 0] - c[0], closest[:, 1] - c[1]) >= r * (1 - 1e-12)
    return i[ok], j[ok], np.hypot(*(P[j[ok]] - P[i[ok]]).T)


def sampled_visibility_length(start, goal, centres, radii, per_disc=96):
    """Upper bound: shortest path on the visibility graph of start, goal and the vertices
    of a polygon circumscribed about each disc (its edges touch the disc from outside)."""
    nodes = [np.asarray(start, float), np.asarray(goal, float)]
    grow = 1.0 / math.cos(math.pi / per_disc) * (1 + 1e-9)
    for c, r in zip(centres, radii):
        for a in np.linspace(0, 2 * math.pi, per_disc, endpoint=False):
            p = c + r * grow * np.array([math.cos(a), math.sin(a)])
            if all(math.hypot(*(p - c2)) >= r2 for c2, r2 in zip(centres, radii)):
                nodes.append(p)
    g = nx.Graph()
    g.add_weighted_edges_from(zip(*(a.tolist() for a in _visible_matrix(nodes, centres, radii))),
                              weight="w")
    try:
        return nx.dijkstra_path_length(g, 0, 1, weight="w")
    except (nx.NetworkXNoPath, nx.NodeNotFound):
        return math.inf


def _two_agent_instance():
    """Agents facing opposite ways 2 apart: one disc centred at u = (1, 0), radius rho."""
    return Instance.from_arrays([[0.0, 0.0], [2.0, 0.0]], [0.0, math.pi])


def test_single_disc_closed_form():
    """Around one disc: two tangents and the arc between them (closed form)."""
    inst = _two_agent_instance()
    res = plan_collision_free_input(inst, 1.0, [-2.0, 0.0], [4.0, 0.0])
    a, R = 3.0, 1.0
    expected = 2 * math.sqrt(a * a - R * R) + R * (math.pi - 2 * math.acos(R / a))
    assert res.status is AvoidStatus.FOUND
    assert res.length == pytest.approx(expected, rel=1e-12)
    assert [p.kind for p in res.pieces] == ["segment", "arc", "segment"]
    assert res.min_distance == pytest.approx(2.0, rel=1e-6)


def test_straight_line_when_nothing_blocks():
    """An unobstructed goal is reached along the straight segment."""
    res = plan_collision_free_input(_two_agent_instance(), 0.1, [0.0, 0.0], [0.0, 3.0])
    assert res.length == pytest.approx(3.0)
    assert [p.kind for p in res.pieces] == ["segment"]


def test_disc_radius_uses_the_pairs_own_orientations():
    """Disc radius is 2 rho / sqrt(2 - 2 cos(theta_i - theta_j)) for every pair."""
    inst = generate("uniform", 6, 3)
    rho = 0.05
    th = inst.orientations
    for d in collision_discs(inst, rho):
        expected = 2 * rho / math.sqrt(2 - 2 * math.cos(th[d.i] - th[d.j]))
        assert d.radius == pytest.approx(expected, rel=1e-9)
        np.testing.assert_allclose(d.centre, inst.meeting_point(d.i, d.j))


def _random_case(seed):
    """A small instance, a radius that leaves u = 0 free, and a free goal behind discs."""
    inst = generate("uniform", 4 if seed % 2 else 5, seed)
    x = inst.positions
    gaps = [math.hypot(*(x[i] - x[j])) for i in range(inst.n) for j in range(i + 1, inst.n)]
    rho = 0.35 * min(gaps)
    discs = collision_discs(inst, rho)
    rng = np.random.default_rng(seed)
    centres = np.array([d.centre for d in discs])
    for _ in range(1000):
        goal = centres[rng.integers(len(centres))] * 2.0 + rng.normal(scale=0.2, size=2)
        if all(math.hypot(*(goal - d.centre)) > d.radius for d in discs):
            return inst, rho, goal
    raise AssertionError("no free goal found")


@pytest.mark.parametrize("seed", range(6))
def test_exact_path_against_sampled_visibility_graph(seed):
    """Exact length <= the sampled visibility-graph length, which approaches it."""
    inst, rho, goal = _random_case(seed)
    res = plan_collision_free_input(inst, rho, [0.0, 0.0], goal)
    centres = [d.centre for d in res.discs]
    radii = [d.radius for d in res.discs]
    upper = sampled_visibility_length(np.zeros(2), goal, centres, radii)
    if res.status is AvoidStatus.UNREACHABLE:
        assert upper == math.inf
        return
    assert res.status is AvoidStatus.FOUND
    assert res.length <= upper + 1e-9
    assert upper <= res.length * (1 + 5e-3)
    assert res.length >= math.hypot(*goal) - 1e-12


@pytest.mark.parametrize("seed", range(6))
def test_returned_paths_keep_agents_apart(seed):
    """Dense sampling of every returned path: no two agents closer than 2 x radius."""
    inst, rho, goal = _random_case(seed)
    res = plan_collision_free_input(inst, rho, [0.0, 0.0], goal)
    # Every one of these fixed cases has a path (a skip here hid a planner that stopped
    # finding them: the test then passed on nothing).
    assert res.found, res.reason
    assert min_pair_distance_along(inst, res.pieces, samples=20000) >= 2 * rho * (1 - 1e-7)
    poly = res.polyline()
    np.testing.assert_allclose(poly[0], [0.0, 0.0])
    np.testing.assert_allclose(poly[-1], goal, atol=1e-12)
    assert sum(p.length for p in res.pieces) == pytest.approx(res.length, rel=1e-12)


def test_some_random_cases_need_detours():
    """The random cases exercise arcs (the straight segment is blocked in some)."""
    kinds = set()
    for seed in range(6):
        inst, rho, goal = _random_case(seed)
        res = plan_collision_free_input(inst, rho, [0.0, 0.0], goal)
        kinds.update(p.kind for p in res.pieces)
    assert kinds == {"segment", "arc"}


def test_overlapping_discs_against_visibility_graph():
    """Overlapping discs (boundary partly covered) still give the exact shortest path."""
    centres = np.array([[0.0, 0.0], [0.9, 0.5], [0.2, -1.1], [2.5, 0.3]])
    radii = np.array([0.8, 0.7, 0.6, 0.5])
    for goal in ([3.5, 0.0], [1.2, -2.0], [0.5, 1.8]):
        res = shortest_path_among_discs([-2.0, 0.1], goal, centres, radii)
        upper = sampled_visibility_length(np.array([-2.0, 0.1]), np.array(goal), centres, radii)
        assert res.length <= upper + 1e-9
        assert upper <= res.length * (1 + 5e-3)


def test_enclosed_goal_is_unreachable():
    """A goal inside a ring of overlapping discs cannot be reached."""
    ang = np.linspace(0, 2 * math.pi, 10, endpoint=False)
    centres = 3.0 * np.column_stack([np.cos(ang), np.sin(ang)])
    res = shortest_path_among_discs([0.0, 0.0], [8.0, 1.0], centres, np.full(10, 1.2))
    assert not res.found


def _enclosing_triangle_instance():
    """Three agents whose discs overlap pairwise around a hole (found by a seeded search)."""
    rng = np.random.default_rng(0)
    th = np.array([0.0, 2 * math.pi / 3, 4 * math.pi / 3])
    for _ in range(10000):
        inst = Instance.from_arrays(rng.random((3, 2)), th)
        c = np.array([inst.meeting_point(0, 1), inst.meeting_point(0, 2), inst.meeting_point(1, 2)])
        a, b, d = c
        den = 2 * ((b - a)[0] * (d - a)[1] - (b - a)[1] * (d - a)[0])
        if abs(den) < 1e-9:
            continue
        b2, d2 = np.sum((b - a) ** 2), np.sum((d - a) ** 2)
        cc = a + np.array([(d - a)[1] * b2 - (b - a)[1] * d2, (b - a)[0] * d2 - (d - a)[0] * b2]) / den
        circum = math.hypot(*(cc - a))
        sides = [math.hypot(*(a - b)), math.hypot(*(a - d)), math.hypot(*(b - d))]
        R = 0.5 * (max(sides) / 2 + circum)  # overlap pairwise, miss the circumcentre
        if max(sides) / 2 < R < circum and min(math.hypot(*(x - y)) for x, y in
                                                ((inst.positions[0], inst.positions[1]),)) > 0:
            rho = R * math.sin(math.pi / 3)
            if all(math.hypot(*(inst.positions[i] - inst.positions[j])) > 2 * rho
                   for i in range(3) for j in range(i + 1, 3)):
                return inst, rho, cc
    raise AssertionError("no enclosing configuration found")


def test_instance_with_enclosed_goal_reports_unreachable():
    """Three discs enclosing the goal: status unreachable with a reason."""
    inst, rho, goal = _enclosing_triangle_instance()
    res = plan_collision_free_input(inst, rho, [0.0, 0.0], goal)
    assert res.status is AvoidStatus.UNREACHABLE
    assert "unreachable" in res.reason
    assert res.pieces == () and res.length is None


def test_start_and_goal_in_collision():
    """A start or goal inside a disc is reported with the colliding pair."""
    inst = _two_agent_instance()
    res = plan_collision_free_input(inst, 0.5, [1.0, 0.1], [5.0, 0.0])
    assert res.status is AvoidStatus.START_IN_COLLISION and res.colliding_pairs == ((0, 1),)
    res = plan_collision_free_input(inst, 0.5, [5.0, 0.0], [1.2, 0.0])
    assert res.status is AvoidStatus.GOAL_IN_COLLISION and "0-1" in res.reason


def test_touching_start_is_allowed():
    """Discs are open: a start on a disc's boundary (agents in contact) is fine."""
    res = plan_collision_free_input(_two_agent_instance(), 0.5, [1.5, 0.0], [1.0, 3.0])
    assert res.status is AvoidStatus.FOUND


def test_parallel_agents_too_close_always_collide():
    """Equal orientations closer than 2 x radius: no input separates them."""
    inst = Instance.from_arrays([[0.0, 0.0], [0.1, 0.0], [1.0, 1.0]], [0.4, 0.4, 2.0])
    res = plan_collision_free_input(inst, 0.1, [0.0, 0.0], [1.0, 0.0])
    assert res.status is AvoidStatus.ALWAYS_IN_COLLISION
    assert res.colliding_pairs == ((0, 1),)
    ok = plan_collision_free_input(inst, 0.04, [0.0, 0.0], [1.0, 0.0])
    assert ok.found and len(ok.discs) == 2  # the parallel pair has no disc


def test_bad_radius_is_rejected():
    """A non-positive radius is a ValueError."""
    with pytest.raises(ValueError, match="radius"):
        plan_collision_free_input(_two_agent_instance(), 0.0, [0, 0], [1, 1])


def test_sampled_bound_converges_to_exact():
    """Finer polygons give visibility-graph lengths that shrink towards the exact length."""
    centres = np.array([[0.0, 0.0], [1.6, 0.9]])
    radii = np.array([1.0, 0.6])
    exact = shortest_path_among_discs([-3.0, 0.0], [3.5, 1.0], centres, radii).length
    gaps = [sampled_visibility_length(np.array([-3.0, 0.0]), np.array([3.5, 1.0]), centres,
                                      radii, per_disc=k) - exact for k in (16, 64, 256)]
    assert gaps[0] > gaps[1] > gaps[2] >= -1e-9
    assert gaps[2] < 1e-4 * exact
