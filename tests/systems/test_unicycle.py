"""Unicycle agents: Dubins-to-point closed forms, simulated meetings, and orderings."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from orderbench.generate import generate
from orderbench.instance import Instance
from orderbench.systems.dubins import (
    ForwardPath,
    PathSegment,
    Pose,
    advance,
    paths_to_point,
    shortest_path_to_point,
)
from orderbench.systems.unicycle import (
    build_tour,
    fold_legs,
    order_without_propagation,
    simulate_agents,
)

TWO_PI = 2 * math.pi


def _mod(a):
    return a % TWO_PI


def _dubins_pose_to_pose_lengths(d, alpha, beta):
    """Normalised lengths (t, p, q) of the six Dubins words (Shkel and Lumelsky)."""
    sa, sb, ca, cb = math.sin(alpha), math.sin(beta), math.cos(alpha), math.cos(beta)
    cab = math.cos(alpha - beta)
    out = {}
    p2 = 2 + d * d - 2 * cab + 2 * d * (sa - sb)
    if p2 >= 0:
        tmp = math.atan2(cb - ca, d + sa - sb)
        out["LSL"] = (_mod(-alpha + tmp), math.sqrt(p2), _mod(beta - tmp))
    p2 = 2 + d * d - 2 * cab + 2 * d * (sb - sa)
    if p2 >= 0:
        tmp = math.atan2(ca - cb, d - sa + sb)
        out["RSR"] = (_mod(alpha - tmp), math.sqrt(p2), _mod(-beta + tmp))
    p2 = -2 + d * d + 2 * cab + 2 * d * (sa + sb)
    if p2 >= 0:
        p = math.sqrt(p2)
        tmp = math.atan2(-ca - cb, d + sa + sb) - math.atan2(-2.0, p)
        out["LSR"] = (_mod(-alpha + tmp), p, _mod(-beta + tmp))
    p2 = d * d - 2 + 2 * cab - 2 * d * (sa + sb)
    if p2 >= 0:
        p = math.sqrt(p2)
        tmp = math.atan2(ca + cb, d - sa - sb) - math.atan2(2.0, p)
        out["RSL"] = (_mod(alpha - tmp), p, _mod(beta - tmp))
    tmp = (6 - d * d + 2 * cab + 2 * d * (sa - sb)) / 8
    if abs(tmp) <= 1:
        p = _mod(TWO_PI - math.acos(tmp))
        t = _mod(alpha - math.atan2(ca - cb, d - sa + sb) + p / 2)
        out["RLR"] = (t, p, _mod(alpha - beta - t + p))
    tmp = (6 - d * d + 2 * cab + 2 * d * (-sa + sb)) / 8
    if abs(tmp) <= 1:
        p = _mod(TWO_PI - math.acos(tmp))
        t = _mod(-alpha - math.atan2(ca - cb, d + sa - sb) + p / 2)
        out["LRL"] = (t, p, _mod(beta - alpha - t + p))
    return out


def reference_length_to_point(target, rho, headings=720):
    """Independent upper bound: full Dubins paths to (target, psi), minimised over a grid of
    final headings psi; every candidate is integrated and kept only if it ends at the
    target pose."""
    x, y = target
    D = math.hypot(x, y)
    phi = math.atan2(y, x)
    best = math.inf
    for psi in np.linspace(0, TWO_PI, headings, endpoint=False):
        alpha, beta = _mod(-phi), _mod(psi - phi)
        for word, (t, p, q) in _dubins_pose_to_pose_lengths(D / rho, alpha, beta).items():
            segs = tuple(PathSegment(k, rho * v) for k, v in zip(word, (t, p, q)))
            end = ForwardPath(Pose(0, 0, 0), rho, segs).end
            if math.hypot(end.x - x, end.y - y) < 1e-7 * max(1.0, D):
                best = min(best, rho * (t + p + q))
    return best


@pytest.mark.parametrize("distance", [0.5, 2.0, 100.0])
def test_straight_ahead_is_the_distance(distance):
    """A point straight ahead is reached by driving straight: length = distance."""
    path = shortest_path_to_point([distance, 0.0], 0.7)
    assert path.length == pytest.approx(distance, rel=1e-12)


@pytest.mark.parametrize("angle", [0.3, 1.0, math.pi / 2, 2.5])
@pytest.mark.parametrize("side", [1.0, -1.0])
def test_point_on_turning_circle_is_the_arc(angle, side):
    """A point on a turning circle (arc < pi) is reached along the circle: length rho * arc."""
    rho = 1.3
    target = [rho * math.sin(angle), side * rho * (1 - math.cos(angle))]
    path = shortest_path_to_point(target, rho)
    assert path.length == pytest.approx(rho * angle, rel=1e-9)
    assert path.word == ("L" if side > 0 else "R")


@pytest.mark.parametrize("seed", range(4))
def test_closed_forms_match_full_dubins_over_final_headings(seed):
    """CS/CC minimum equals the full Dubins length minimised over final headings (points
    outside and inside the turning circles)."""
    rng = np.random.default_rng(seed)
    rho = 1.0
    for target in rng.uniform(-3.0, 3.0, size=(6, 2)):
        exact = shortest_path_to_point(target, rho).length
        reference = reference_length_to_point(target, rho)
        assert exact <= reference + 1e-9
        assert reference <= exact + 2e-2 * rho  # heading grid of 0.5 degree


def test_every_candidate_ends_at_the_target():
    """Each CS and CC candidate, integrated, ends at the target; the first is the shortest."""
    rng = np.random.default_rng(3)
    for _ in range(30):
        start = Pose(*rng.normal(size=2), rng.uniform(-math.pi, math.pi))
        target = rng.normal(size=2) * 2
        cands = paths_to_point(target, 0.8, start)
        assert cands
        for path in cands:
            end = path.end
            assert math.hypot(end.x - target[0], end.y - target[1]) < 1e-9
            assert path.length >= math.hypot(*(target - start.position)) - 1e-12
        assert cands[0].length == min(p.length for p in cands)


def test_mirror_symmetry():
    """Reflecting the target across the heading line leaves the length unchanged."""
    for target in ([1.0, 0.4], [-0.5, 0.2], [0.1, 1.5]):
        a = shortest_path_to_point(target, 1.0).length
        b = shortest_path_to_point([target[0], -target[1]], 1.0).length
        assert a == pytest.approx(b, rel=1e-12)


def test_advance_matches_sampling():
    """Closed-form advance agrees with the sampled points of a path."""
    path = ForwardPath(Pose(0.0, 0.0, 0.3), 0.5, (PathSegment("L", 1.0), PathSegment("S", 0.7),
                                                   PathSegment("R", 2.0)))
    pts = path.sample(0.01)
    end = path.end
    np.testing.assert_allclose(pts[-1], [end.x, end.y], atol=1e-12)
    steps = np.hypot(*np.diff(pts, axis=0).T)
    assert np.sum(steps) == pytest.approx(path.length, rel=1e-4)
    assert advance(Pose(0, 0, 0), PathSegment("S", 2.0), 1.0) == Pose(2.0, 0.0, 0.0)


@pytest.mark.parametrize("family,seed", [("paper", 0), ("uniform", 2), ("clustered", 5)])
def test_simulated_agents_meet_at_meeting_places(family, seed):
    """Every agent simulated under the common turning rate: the pair meets at xhat_0j."""
    inst = generate(family, 4 if family == "paper" else 5, seed)
    for j in range(1, inst.n):
        for path in paths_to_point(inst.meeting_points[0, j], 0.2):
            (state,) = simulate_agents(inst, [path])
            place = inst.meeting_place(0, j)
            assert np.hypot(*(state.positions[0] - place)) < 1e-6
            assert np.hypot(*(state.positions[j] - place)) < 1e-6
            # Headings: theta_i + theta(t) for every agent.
            np.testing.assert_allclose(
                np.mod(state.headings - inst.orientations - path.end.heading + 1, TWO_PI), 1.0,
                atol=1e-9)


def test_final_heading_depends_on_the_path():
    """Different paths to one meeting point leave different headings (paper's Fig. 7)."""
    inst = generate("paper", 4, 0)
    cands = paths_to_point(inst.meeting_points[0, 2], 0.1)
    assert len(cands) >= 2
    heads = {round(math.remainder(p.end.heading, TWO_PI), 6) for p in cands}
    assert len(heads) == len(cands)


def _brute_force_order(inst, rho):
    pts = np.array(inst.meeting_points[0])
    pts[0] = 0
    return min((sum(leg.length for leg in fold_legs(pts, order, rho)), order)
               for order in itertools.permutations(range(1, inst.n)))


@pytest.mark.parametrize("seed", range(3))
def test_exact_order_matches_enumeration(seed):
    """The pruned search finds the minimum shortest-leg cost of plain enumeration."""
    inst = generate("uniform", 6, seed)
    tour = order_without_propagation(inst, 0.15, "exact")
    cost, _ = _brute_force_order(inst, 0.15)
    assert tour.exact
    assert tour.length == pytest.approx(cost, rel=1e-12)
    assert tour.length >= tour.euclidean_length - 1e-12
    assert tour.meeting_error < 1e-6


def test_heuristic_is_feasible_and_not_better_than_exact():
    """Heuristic tours visit everyone, meet within 1e-6, and cost >= the exact optimum."""
    inst = generate("uniform", 7, 4)
    exact = order_without_propagation(inst, 0.2, "exact")
    heur = order_without_propagation(inst, 0.2, "heuristic")
    assert sorted(heur.order) == list(range(1, inst.n))
    assert heur.length >= exact.length - 1e-12
    assert heur.meeting_error < 1e-6 and not heur.exact


def test_status_is_optimal_only_where_the_model_is_exact():
    """``optimal`` only for one exact leg (the true optimum); several legs optimal in the
    shortest-leg model are ``feasible`` for the unicycle problem, and the model is named."""
    one_leg = order_without_propagation(generate("uniform", 2, 1), 0.2, "exact")
    assert one_leg.to_dict()["status"] == "optimal"
    no_leg = order_without_propagation(generate("uniform", 1, 1), 0.2)
    assert no_leg.to_dict()["status"] == "optimal" and no_leg.length == 0.0
    legs = order_without_propagation(generate("uniform", 5, 2), 0.2, "exact")
    doc = legs.to_dict()
    assert legs.exact and doc["exact"] and doc["model"] == "shortest-leg"
    assert doc["status"] == "feasible"
    heuristic = order_without_propagation(generate("uniform", 2, 1), 0.2, "heuristic")
    assert heuristic.to_dict()["status"] == "feasible"


def test_small_turning_radius_approaches_point_agents():
    """As rho -> 0 the unicycle tour length approaches the straight-line length."""
    inst = generate("paper", 4, 0)
    tour = order_without_propagation(inst, 1e-6)
    assert tour.length == pytest.approx(tour.euclidean_length, rel=1e-4)


def test_infeasible_and_bad_arguments():
    """Unreachable agents, bad radius and bad method are ValueErrors."""
    inst = Instance.from_arrays([[0, 0], [1, 0]], [0.5, 0.5])
    with pytest.raises(ValueError, match="never meet"):
        order_without_propagation(inst, 0.1)
    good = generate("paper", 4, 0)
    with pytest.raises(ValueError, match="turning radius"):
        order_without_propagation(good, -1.0)
    with pytest.raises(ValueError, match="method"):
        order_without_propagation(good, 0.1, "magic")


def test_build_tour_with_given_paths():
    """A tour from non-shortest legs still meets (any forward path reaches u_ij)."""
    inst = generate("paper", 4, 0)
    cands = paths_to_point(inst.meeting_points[0, 1], 0.1)
    tour = build_tour(inst, 0.1, [1], [cands[-1]])
    assert tour.meeting_error < 1e-6
    assert tour.length == pytest.approx(cands[-1].length)
    assert tour.to_dict()["status"] == "feasible"
