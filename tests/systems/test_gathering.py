"""Gathering: the SOCP against the certified cutting-plane method, and Welzl's circle."""

from __future__ import annotations

import math

import numpy as np
import pytest

from orderbench.generate import generate
from orderbench.instance import Instance
from orderbench.systems.enclosing_circle import smallest_enclosing_circle
from orderbench.systems.gathering import enclosing_circle_at, gather

RANDOM_CASES = [("uniform", 5, s) for s in range(4)] + [
    ("uniform", 40, 1), ("clustered", 30, 2), ("ring", 12, 3), ("near-parallel", 15, 4),
    ("paper", 4, 0), ("paper", 4, 7)]


def _brute_force_circle(points: np.ndarray) -> float:
    """Smallest enclosing radius by trying every pair and triple of points."""
    best = math.inf
    n = len(points)
    cands = []
    for i in range(n):
        for j in range(i + 1, n):
            cands.append(0.5 * (points[i] + points[j]))
            for k in range(j + 1, n):
                a, b, c = points[i], points[j], points[k]
                d = 2 * ((b - a)[0] * (c - a)[1] - (b - a)[1] * (c - a)[0])
                if abs(d) > 1e-12:
                    b2, c2 = np.sum((b - a) ** 2), np.sum((c - a) ** 2)
                    ux = ((c - a)[1] * b2 - (b - a)[1] * c2) / d
                    uy = ((b - a)[0] * c2 - (c - a)[0] * b2) / d
                    cands.append(a + np.array([ux, uy]))
    for centre in cands:
        best = min(best, float(np.max(np.hypot(*(points - centre).T))))
    return best


@pytest.mark.parametrize("seed", range(5))
def test_welzl_matches_brute_force(seed):
    """Welzl's radius equals the best circle over all pairs and triples (random points)."""
    rng = np.random.default_rng(seed)
    pts = rng.random((12, 2))
    circle = smallest_enclosing_circle(pts, rng=np.random.default_rng(seed + 100))
    assert circle.radius == pytest.approx(_brute_force_circle(pts), rel=1e-12)
    assert np.all(np.hypot(*(pts - circle.centre).T) <= circle.radius)


def test_welzl_degenerate_inputs():
    """One point, repeated points and collinear points give the obvious circles."""
    assert smallest_enclosing_circle([[1.0, 2.0]]).radius == 0.0
    assert smallest_enclosing_circle([[1.0, 2.0]] * 5).radius == 0.0
    line = smallest_enclosing_circle([[0, 0], [1, 0], [3, 0], [2, 0]])
    assert line.radius == pytest.approx(1.5)
    np.testing.assert_allclose(line.centre, [1.5, 0.0])
    with pytest.raises(ValueError):
        smallest_enclosing_circle(np.zeros((0, 2)))


@pytest.mark.parametrize("family,n,seed", RANDOM_CASES)
def test_socp_and_cutting_plane_agree(family, n, seed):
    """Both methods reach the same radius (rel. 1e-6), r <= r0, and the SOCP respects the
    cutting-plane method's certified lower bound."""
    inst = generate(family, n, seed)
    socp = gather(inst, "socp")
    cuts = gather(inst, "cutting-plane")
    assert socp.radius <= socp.radius_at_zero * (1 + 1e-12)
    assert cuts.radius <= cuts.radius_at_zero * (1 + 1e-12)
    assert abs(socp.radius - cuts.radius) <= 1e-6 * cuts.radius
    assert cuts.lower_bound is not None
    assert socp.radius >= cuts.lower_bound * (1 - 1e-9)
    assert cuts.radius - cuts.lower_bound <= 1e-8 * cuts.radius


def test_radius_is_the_disc_at_the_returned_input():
    """The reported disc contains every agent at u and its radius is Welzl's at u."""
    inst = generate("uniform", 30, 5)
    res = gather(inst)
    after = res.positions_after
    assert np.all(np.hypot(*(after - res.centre).T) <= res.radius * (1 + 1e-12))
    assert res.radius == pytest.approx(enclosing_circle_at(inst, res.u).radius, rel=1e-12)
    assert res.ratio == pytest.approx(res.radius / res.radius_at_zero)


def test_gathering_beats_nearby_inputs():
    """No input near the optimum gives a smaller disc (local check of optimality)."""
    inst = generate("paper", 4, 0)
    res = gather(inst)
    rng = np.random.default_rng(0)
    for du in rng.normal(scale=1e-3, size=(200, 2)):
        assert enclosing_circle_at(inst, res.u + du).radius >= res.radius * (1 - 1e-9)


def test_paper_example_shrinks_the_disc():
    """The paper's example gathers into a smaller disc (the paper reports r / r0 ~ 0.9)."""
    res = gather(generate("paper", 4, 0))
    assert 0.5 < res.ratio < 1.0


def test_two_opposite_agents_meet():
    """Two agents with different orientations can be brought together: r = 0."""
    inst = Instance.from_arrays([[0.0, 0.0], [1.0, 0.0]], [0.0, 2.0])
    for method in ("socp", "cutting-plane"):
        res = gather(inst, method)
        assert res.radius <= 1e-6 * res.radius_at_zero
        np.testing.assert_allclose(res.u, inst.meeting_point(0, 1), atol=1e-5)


def test_parallel_agents_cannot_gather():
    """Agents with one orientation move in formation: r = r0 and u is irrelevant."""
    inst = Instance.from_arrays([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]], [0.3, 0.3, 0.3])
    for method in ("socp", "cutting-plane"):
        res = gather(inst, method)
        assert res.radius == pytest.approx(res.radius_at_zero, rel=1e-9)
        assert res.ratio == pytest.approx(1.0, rel=1e-9)


def test_single_agent_and_bad_method():
    """n = 1 has r = r0 = 0 and ratio 1; an unknown method is a ValueError."""
    inst = Instance.from_arrays([[0.5, 0.5]], [0.0])
    res = gather(inst)
    assert (res.radius, res.radius_at_zero, res.ratio) == (0.0, 0.0, 1.0)
    with pytest.raises(ValueError, match="unknown gathering method"):
        gather(inst, "magic")


def test_socp_scales_to_thousands_of_agents():
    """n = 3,000 solves (vectorised model) and agrees with the cutting-plane method."""
    inst = generate("uniform", 3000, 0)
    socp = gather(inst, "socp")
    cuts = gather(inst, "cutting-plane")
    assert abs(socp.radius - cuts.radius) <= 1e-6 * cuts.radius


def test_to_dict_is_json_ready():
    """The JSON record has the numbers the CLI promises."""
    import json

    doc = gather(generate("paper", 4, 0)).to_dict()
    text = json.dumps(doc, allow_nan=False)
    for key in ("u", "centre", "radius", "radius_at_zero", "ratio", "status"):
        assert key in json.loads(text)
