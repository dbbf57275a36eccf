"""Rotations, orientation arithmetic and meeting points (docs/spec.md §1 and §7)."""

from __future__ import annotations

import math
from decimal import Decimal, localcontext
from functools import lru_cache

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from orderbench import geometry
from orderbench.generate import FAMILIES, generate
from orderbench.instance import Instance

# --- an independent high-precision reference ---------------------------------------------
# Decimal arithmetic at 60 digits with its own pi and Taylor series, and the *matrix* form
# of docs/spec.md §1, u = (R_i - R_j)^-1 (x_j - x_i), with no half-angle identity: agreement with it
# shows that the float64 code is accurate, not merely self-consistent.

_DIGITS = 60


@lru_cache(maxsize=1)
def _decimal_pi() -> Decimal:
    with localcontext() as ctx:
        ctx.prec = _DIGITS + 10
        lasts, t, s, n, na, d, da = Decimal(0), Decimal(3), Decimal(3), 1, 0, 0, 24
        while s != lasts:  # the series from the decimal module's documentation
            lasts = s
            n, na = n + na, na + 8
            d, da = d + da, da + 32
            t = (t * n) / d
            s += t
        return +s


def _decimal_sin_cos(x: Decimal) -> tuple[Decimal, Decimal]:
    with localcontext() as ctx:
        ctx.prec = _DIGITS + 10
        two_pi = 2 * _decimal_pi()
        x = x - (x / two_pi).to_integral_value() * two_pi
        s, c = Decimal(0), Decimal(0)
        ts, tc, k = x, Decimal(1), 1
        while True:
            s2, c2 = s + ts, c + tc
            if s2 == s and c2 == c:
                return +s, +c
            s, c = s2, c2
            ts = -ts * x * x / ((2 * k) * (2 * k + 1))
            tc = -tc * x * x / ((2 * k - 1) * (2 * k))
            k += 1


def reference_meeting_point(xi, ti: float, xj, tj: float) -> np.ndarray:
    """``u_ij`` from the 2 x 2 linear system in 60-digit decimal arithmetic."""
    with localcontext() as ctx:
        ctx.prec = _DIGITS
        si, ci = _decimal_sin_cos(Decimal(float(ti)))
        sj, cj = _decimal_sin_cos(Decimal(float(tj)))
        a, b = ci - cj, si - sj  # R_i - R_j = [[a, -b], [b, a]]
        det = a * a + b * b
        dx = Decimal(float(xj[0])) - Decimal(float(xi[0]))
        dy = Decimal(float(xj[1])) - Decimal(float(xi[1]))
        return np.array([float((a * dx + b * dy) / det), float((-b * dx + a * dy) / det)])


def rel_error(u: np.ndarray, ref: np.ndarray) -> float:
    # math.hypot scales internally: no underflow for tiny points (np.linalg.norm squares).
    return math.hypot(*(u - ref)) / math.hypot(*ref)


# --- strategies ----------------------------------------------------------------------------

coords = st.floats(-10.0, 10.0, allow_nan=False, allow_infinity=False, allow_subnormal=False)
angles = st.floats(-20.0, 20.0, allow_nan=False, allow_infinity=False)
# Gaps from 1e-11 rad (far above the 1e-12 tolerance) to about a radian, either sign.
log_gaps = st.floats(-11.0, 0.0)
turns = st.integers(-3, 3)


@st.composite
def near_parallel_pairs(draw):
    """Two agents whose orientations differ by a tiny gap plus whole turns."""
    xi = (draw(coords), draw(coords))
    xj = (draw(coords), draw(coords))
    if xi == xj:
        xj = (xj[0] + 1.0, xj[1])
    ti = draw(angles)
    gap = draw(st.sampled_from([-1.0, 1.0])) * 10.0 ** draw(log_gaps)
    tj = ti + gap + 2.0 * math.pi * draw(turns)
    return xi, ti, xj, tj


@st.composite
def seam_pairs(draw):
    """Near-parallel across the +-pi seam, with independently drawn low-order bits."""
    xi = (draw(coords), draw(coords))
    xj = (xi[0] + 1.0, draw(coords))
    d1 = 10.0 ** draw(st.floats(-11.0, -2.0))
    d2 = 10.0 ** draw(st.floats(-11.0, -2.0))
    return xi, math.pi - d1 + 2 * math.pi * draw(turns), xj, -math.pi + d2


@st.composite
def family_instances(draw, min_n: int = 2, max_n: int = 12):
    family = draw(st.sampled_from(sorted(FAMILIES)))
    n = 4 if family == "paper" else draw(st.integers(min_n, max_n))
    return generate(family, n, draw(st.integers(0, 10_000)))


@st.composite
def raw_instances(draw, min_n: int = 2, max_n: int = 8):
    """Arbitrary finite positions and orientations (any number of turns), not a family."""
    n = draw(st.integers(min_n, max_n))
    xs = draw(st.lists(st.tuples(coords, coords), min_size=n, max_size=n))
    ths = draw(st.lists(angles, min_size=n, max_size=n))
    return Instance(np.array(xs, dtype=float).reshape(n, 2), ths, name="raw")


def any_instances(min_n: int = 2, max_n: int = 12):
    return st.one_of(family_instances(min_n, max_n), raw_instances(min_n, min(max_n, 8)))


# --- rotation and angles -----------------------------------------------------------------


def test_rotation_matrix_values_and_stacking():
    """R(t) is [[cos, -sin], [sin, cos]], and an array of angles gives a stack."""
    np.testing.assert_allclose(geometry.rotation(math.pi / 2), [[0, -1], [1, 0]], atol=1e-16)
    stack = geometry.rotation([0.0, math.pi])
    assert stack.shape == (2, 2, 2)
    np.testing.assert_allclose(stack[1], -np.eye(2), atol=1e-15)


@pytest.mark.parametrize("theta, expected", [
    (0.0, 0.0), (math.pi, math.pi), (-math.pi, math.pi), (3 * math.pi, math.pi),
    (2 * math.pi, 0.0), (-0.5, -0.5), (7.0, 7.0 - 2 * math.pi), (-7.0, -7.0 + 2 * math.pi),
])
def test_wrap_angle_range(theta, expected):
    """wrap_angle maps into (-pi, pi], with -pi going to pi."""
    w = float(geometry.wrap_angle(theta))
    assert -math.pi < w <= math.pi
    assert w == pytest.approx(expected, abs=1e-15)


@settings(deadline=None)
@given(angles)
def test_wrap_angle_is_congruent(theta):
    """The wrapped angle differs from the input by a whole number of turns."""
    w = float(geometry.wrap_angle(theta))
    assert -math.pi < w <= math.pi
    turns_ = (theta - w) / (2 * math.pi)
    assert abs(turns_ - round(turns_)) < 1e-13


def test_wrap_angle_keeps_tiny_remainders():
    """Just below a full turn the remainder keeps its relative accuracy (no 1e-16 floor)."""
    t = 2 * math.pi - 1e-10  # a float; its exact remainder is -(2 pi - t)
    exact = float(Decimal(t) - 2 * _decimal_pi())
    assert float(geometry.wrap_angle(t)) == pytest.approx(exact, rel=1e-12)


@settings(deadline=None)
@given(st.one_of(near_parallel_pairs(), seam_pairs()))
def test_orientation_difference_accurate_modulo_two_pi(pair):
    """The reduced difference agrees with a 60-digit computation to 1e-12 relative."""
    _, ti, _, tj = pair
    with localcontext() as ctx:
        ctx.prec = _DIGITS
        two_pi = 2 * _decimal_pi()
        d = Decimal(ti) - Decimal(tj)
        d -= (d / two_pi).to_integral_value() * two_pi
    got = float(geometry.orientation_difference(ti, tj))
    assert got == pytest.approx(float(d), rel=1e-12)
    assert float(geometry.orientation_difference(tj, ti)) == -got


def test_orientation_gap_is_symmetric_and_in_range():
    """The gap is |difference| modulo 2 pi, in [0, pi]."""
    a = np.array([0.0, 3.0, -3.0, 10.0])
    b = np.array([2 * math.pi, -3.0, 3.0, -10.0])
    g = geometry.orientation_gap(a, b)
    assert np.all((0 <= g) & (g <= math.pi))
    np.testing.assert_array_equal(g, geometry.orientation_gap(b, a))
    assert g[0] == pytest.approx(0.0, abs=1e-15)
    assert g[1] == pytest.approx(2 * math.pi - 6.0)


# --- meeting points: the facts of docs/spec.md §7 --------------------------------------------------


def _residual_ok(inst: Instance, i: int, j: int) -> bool:
    u = inst.meeting_points[i, j]
    R = geometry.rotation(inst.orientations)
    gap = inst.positions[i] + R[i] @ u - (inst.positions[j] + R[j] @ u)
    scale = 1.0 + np.linalg.norm(u) + np.linalg.norm(inst.positions[i]) + np.linalg.norm(inst.positions[j])
    return bool(np.linalg.norm(gap) <= 1e-13 * scale)


@settings(max_examples=80, deadline=None)
@given(any_instances())
def test_agents_meet_at_u_ij_every_family(inst):
    """x_i + R_i u_ij == x_j + R_j u_ij for every pair (to float64 rounding of |u_ij|)."""
    for i in range(inst.n):
        for j in range(inst.n):
            if inst.can_meet[i, j]:
                assert _residual_ok(inst, i, j), (inst.name, i, j)


@settings(max_examples=60, deadline=None)
@given(any_instances())
def test_meeting_matrix_symmetric_and_equal_to_one_pair_path(inst):
    """u_ij == u_ji bitwise, and Instance.meeting_point gives the matrix's bits."""
    P = inst.meeting_points
    np.testing.assert_array_equal(P, P.transpose(1, 0, 2))
    np.testing.assert_array_equal(inst.can_meet, inst.can_meet.T)
    assert not inst.can_meet.diagonal().any()
    for i in range(inst.n):
        for j in range(inst.n):
            if i != j and inst.can_meet[i, j]:
                np.testing.assert_array_equal(inst.meeting_point(i, j), P[i, j])


@settings(max_examples=80, deadline=None)
@given(any_instances(min_n=4))
def test_four_term_cycle_identity(inst):
    """R_01 u_01 + R_12 u_12 + R_23 u_23 + R_30 u_30 = 0 (relative to the terms' size)."""
    R = geometry.rotation(inst.orientations)
    cycle = [(0, 1), (1, 2), (2, 3), (3, 0)]
    if not all(inst.can_meet[i, j] for i, j in cycle):
        return
    terms = [(R[i] - R[j]) @ inst.meeting_points[i, j] for i, j in cycle]
    scale = sum(np.linalg.norm(inst.meeting_points[i, j]) for i, j in cycle)
    scale += sum(np.linalg.norm(inst.positions[k]) for k in range(4))
    assert np.linalg.norm(np.sum(terms, axis=0)) <= 1e-13 * scale


@settings(max_examples=150, deadline=None)
@given(st.one_of(near_parallel_pairs(), seam_pairs()))
def test_meeting_point_matches_high_precision_for_near_parallel_pairs(pair):
    """Relative error <= 1e-12 (contract: 1e-9) against a 60-digit solve, gaps down to 1e-11
    rad and across the +-pi seam, where plain float64 keeps only a few digits."""
    xi, ti, xj, tj = pair
    ref = reference_meeting_point(xi, ti, xj, tj)
    assert rel_error(geometry.meeting_point(xi, ti, xj, tj), ref) <= 1e-12
    assert rel_error(geometry.meeting_point(xj, tj, xi, ti), ref) <= 1e-12


@pytest.mark.parametrize("turns_i, turns_j", [(0, 1000), (-5000, 3), (12, -12)])
def test_meeting_point_accurate_for_angles_of_many_turns(turns_i, turns_j):
    """Orientations thousands of turns apart (the exact two-product path) stay accurate."""
    xi, xj = (0.1, 0.2), (0.7, 0.4)
    ti = 0.4 + 2 * math.pi * turns_i
    tj = 0.4 + 3.7e-10 + 2 * math.pi * turns_j
    ref = reference_meeting_point(xi, ti, xj, tj)
    assert rel_error(geometry.meeting_point(xi, ti, xj, tj), ref) <= 1e-12
    points, _ = geometry.all_meeting_points([xi, xj], [ti, tj])
    assert rel_error(points[0, 1], ref) <= 1e-12


def _complex_formula(xi, ti, xj, tj, denominator) -> np.ndarray:
    u = (complex(*xj) - complex(*xi)) / denominator(ti, tj)
    return np.array([u.real, u.imag])


def test_textbook_formulas_would_fail_the_precision_test():
    """The precision test is sharp: two plain float64 formulas miss it where ours passes.

    ``exp(i a) - exp(i b)`` cancels for close angles (here around pi/4); the half-angle
    form ``2i sin((a - b)/2) exp(i (a + b)/2)`` fixes that but loses the tiny remainder of
    ``a - b`` when the pair is near-parallel across the +-pi seam.
    """
    def textbook(a, b):
        return complex(math.cos(a), math.sin(a)) - complex(math.cos(b), math.sin(b))

    def half_angle(a, b):
        return 2j * math.sin((a - b) / 2) * complex(math.cos((a + b) / 2), math.sin((a + b) / 2))

    xi, ti, xj, tj = (0.1, 0.2), 0.7853981, (0.7, 0.4), 0.7853981 + 3e-11
    ref = reference_meeting_point(xi, ti, xj, tj)
    assert rel_error(_complex_formula(xi, ti, xj, tj, textbook), ref) > 1e-9
    assert rel_error(geometry.meeting_point(xi, ti, xj, tj), ref) <= 1e-12
    # 1.6e-10 rad apart modulo 2 pi; ti - tj is not representable, so it rounds.
    ti, tj = 3.1415926534989898, -3.1415926535689254
    ref = reference_meeting_point(xi, ti, xj, tj)
    assert rel_error(_complex_formula(xi, ti, xj, tj, half_angle), ref) > 1e-9
    assert rel_error(geometry.meeting_point(xi, ti, xj, tj), ref) <= 1e-12


@settings(max_examples=40, deadline=None)
@given(family_instances(max_n=8))
def test_all_pairs_match_high_precision(inst):
    """Every u_ij of generated instances (near-parallel included) within 1e-12 relative."""
    for i in range(inst.n):
        for j in range(i + 1, inst.n):
            if inst.can_meet[i, j]:
                ref = reference_meeting_point(inst.positions[i], inst.orientations[i],
                                              inst.positions[j], inst.orientations[j])
                if np.linalg.norm(ref) > 0:
                    assert rel_error(inst.meeting_points[i, j], ref) <= 1e-12


# --- equal orientations ---------------------------------------------------------------------


def test_parallel_pairs_cannot_meet_modulo_two_pi():
    """Equal orientations (also a whole turn apart, or within the tolerance) cannot meet."""
    pos = [[0, 0], [1, 0], [2, 0], [3, 0], [4, 1]]
    tol = geometry.ORIENTATION_TOLERANCE_RAD
    ori = [0.3, 0.3 + 2 * math.pi, 0.3 + 0.5 * tol, 0.3 + 5 * tol, 1.0]
    points, can = geometry.all_meeting_points(pos, ori)
    assert not can[0, 1] and not can[0, 2] and not can[1, 2]
    assert can[0, 3] and can[0, 4]
    np.testing.assert_array_equal(points[0, 1], [0.0, 0.0])
    with pytest.raises(ValueError, match="cannot meet"):
        geometry.meeting_point(pos[0], ori[0], pos[1], ori[1])


def test_colocated_parallel_agents_meet_at_origin():
    """Two parallel agents at the same place are together for every input: u = 0."""
    pos = [[0.5, 0.5], [0.5, 0.5], [0.0, 1.0]]
    ori = [1.0, 1.0 - 2 * math.pi, -1.0]
    points, can = geometry.all_meeting_points(pos, ori)
    assert can[0, 1] and can[1, 0]
    np.testing.assert_array_equal(points[0, 1], [0.0, 0.0])
    np.testing.assert_array_equal(geometry.meeting_point(pos[0], ori[0], pos[1], ori[1]), [0, 0])


def test_colocated_non_parallel_agents_meet_at_origin():
    """Agents that start together meet at u = 0 whatever their orientations."""
    u = geometry.meeting_point([1.0, 2.0], 0.1, [1.0, 2.0], 2.0)
    np.testing.assert_array_equal(u, [0.0, 0.0])


def test_single_agent_has_no_pairs():
    """n = 1: a (1, 1, 2) zero matrix and nobody to meet."""
    points, can = geometry.all_meeting_points([[0.2, 0.3]], [0.4])
    assert points.shape == (1, 1, 2) and not can.any()


def test_blocked_all_pairs_equals_pairwise_for_odd_sizes():
    """The blocked all-pairs code is right across block edges (n not a multiple of 64)."""
    rng = np.random.default_rng(7)
    for n in (63, 65, 130):
        x, t = rng.random((n, 2)), rng.uniform(-4, 4, n)
        points, can = geometry.all_meeting_points(x, t)
        assert can.sum() == n * (n - 1)
        for i, j in rng.integers(0, n, size=(40, 2)):
            if i != j:
                a, b = min(i, j), max(i, j)
                np.testing.assert_array_equal(points[i, j], geometry.meeting_point(x[a], t[a], x[b], t[b]))


def test_meeting_place_is_common_to_both_agents():
    """xhat_ij = x_i + R_i u_ij = x_j + R_j u_ij."""
    xi, ti, xj, tj = np.array([0.0, 0.0]), 0.0, np.array([1.0, 0.0]), math.pi / 2
    u = geometry.meeting_point(xi, ti, xj, tj)
    np.testing.assert_allclose(geometry.meeting_place(xi, ti, u), geometry.meeting_place(xj, tj, u),
                               atol=1e-15)


# --- positions for inputs -----------------------------------------------------------------


def test_positions_at_one_and_many_inputs():
    """positions_at gives (n, 2) for one input and (m, n, 2) for m inputs."""
    x = np.array([[0.0, 0.0], [1.0, 1.0]])
    th = np.array([0.0, math.pi / 2])
    np.testing.assert_allclose(geometry.positions_at(x, th, [1.0, 0.0]), [[1, 0], [1, 2]], atol=1e-15)
    many = geometry.positions_at(x, th, [[0.0, 0.0], [1.0, 0.0]])
    assert many.shape == (2, 2, 2)
    np.testing.assert_allclose(many[0], x)


def test_positions_along_samples_each_leg_and_ends_at_last_vertex():
    """m = legs * samples + 1 samples, from the first vertex to the last."""
    x, th = np.array([[0.0, 0.0]]), np.array([0.0])
    path = geometry.positions_along(x, th, [[0, 0], [1, 0], [1, 1]], samples_per_leg=4)
    assert path.shape == (9, 1, 2)
    np.testing.assert_allclose(path[0, 0], [0, 0])
    np.testing.assert_allclose(path[4, 0], [1, 0])
    np.testing.assert_allclose(path[-1, 0], [1, 1])
    with pytest.raises(ValueError):
        geometry.positions_along(x, th, [[0, 0], [1, 0]], samples_per_leg=0)
    with pytest.raises(ValueError):
        geometry.positions_along(x, th, [0.0, 1.0])


def test_agents_coincide_along_a_path_through_their_meeting_point():
    """Driving the input to u_ij brings agents i and j to the same place."""
    inst = generate("uniform", 5, 3)
    u = inst.meeting_points[1, 3]
    at = inst.positions_along([[0.0, 0.0], u], samples_per_leg=8)[-1]
    assert np.linalg.norm(at[1] - at[3]) <= 1e-12 * (1 + np.linalg.norm(u))
