"""The Instance type: validation, derived data, hashing and conditioning."""

from __future__ import annotations

import math

import numpy as np
import pytest

from orderbench.generate import generate
from orderbench.instance import Instance


@pytest.mark.parametrize("positions, orientations, match", [
    ([[0, 0]], [[0.0]], "orientations must have shape"),
    ([], [], "at least one agent"),
    ([[0, 0], [1, 1]], [0.0], r"positions must have shape \(n, 2\) = \(1, 2\)"),
    ([[0, 0, 0]], [0.0], "positions must have shape"),
    ([[0, math.nan]], [0.0], "positions contain NaN or inf"),
    ([[0, 0]], [math.inf], "orientations contain NaN or inf"),
    ([[0, 0]], ["north"], "numeric arrays"),
    ([[0, 0], [1]], [0.0, 1.0], "numeric arrays"),
])
def test_invalid_arrays_raise_value_error_saying_what(positions, orientations, match):
    """Shapes, finiteness and n >= 1 are checked on construction with a clear message."""
    with pytest.raises(ValueError, match=match):
        Instance(positions, orientations)


@pytest.mark.parametrize("kwargs, error, match", [
    ({"name": ""}, ValueError, "name must be a non-empty string"),
    ({"name": 3}, TypeError, "name must be a string"),
    ({"meta": [1]}, TypeError, "meta must be a dict"),
    ({"reference": "x"}, TypeError, "reference must be a dict"),
])
def test_invalid_name_meta_reference(kwargs, error, match):
    """The name is a non-empty string; meta and reference are dicts (they go to JSON)."""
    with pytest.raises(error, match=match):
        Instance([[0, 0]], [0.0], **kwargs)


def test_arrays_are_read_only_copies():
    """The instance owns read-only float64 copies: the caller's arrays cannot change it."""
    pos = np.array([[0.0, 0.0], [1.0, 0.0]])
    ori = np.array([0.0, 1.0])
    inst = Instance(pos, ori)
    pos[0, 0] = 5.0
    assert inst.positions[0, 0] == 0.0
    assert inst.positions.dtype == np.float64
    with pytest.raises(ValueError):
        inst.positions[0, 0] = 1.0
    with pytest.raises(ValueError):
        inst.meeting_points[0, 1, 0] = 1.0


def test_meeting_point_of_one_pair_and_errors():
    """meeting_point(i, j) is u_ij; a pair that cannot meet raises ValueError."""
    inst = Instance([[0, 0], [1, 0], [2, 0]], [0.0, 1.0, 0.0])
    u = inst.meeting_point(0, 1)
    np.testing.assert_array_equal(u, inst.meeting_points[0, 1])
    np.testing.assert_array_equal(inst.meeting_point(1, 0), u)
    with pytest.raises(ValueError, match="cannot meet"):
        inst.meeting_point(0, 2)
    np.testing.assert_allclose(inst.meeting_place(0, 1), inst.meeting_place(1, 0), atol=1e-15)


def test_cannot_meet_pairs_lists_parallel_pairs_once():
    """Pairs with equal orientations (mod 2 pi) at distinct places are listed with i < j."""
    inst = Instance([[0, 0], [1, 0], [2, 0], [0, 0]], [0.5, 0.5 + 2 * math.pi, 1.0, 0.5])
    # 0-3 are co-located and parallel: together for every input, so they can meet.
    assert inst.cannot_meet_pairs() == [(0, 1), (1, 3)]
    assert inst.conditioning()["colocated"] == [(0, 3)]


def test_content_hash_ignores_name_meta_and_reference():
    """Two files with the same agents share the content SHA-256; other agents do not."""
    a = Instance([[0, 0], [1, 0]], [0.0, 1.0], name="a", meta={"x": 1})
    b = Instance([[0, 0], [1, 0]], [0.0, 1.0], name="b", reference={"propagation": {"value": 1}})
    c = Instance([[0, 0], [1, 0]], [0.0, 1.0 + 1e-15])
    assert a.content_sha256() == b.content_sha256()
    assert a.content_sha256() != c.content_sha256()
    assert len(a.content_sha256()) == 64


def test_conditioning_reports_gap_norm_and_pairs():
    """conditioning() names the closest-heading pair, the farthest meeting point and the
    pairs that cannot meet."""
    inst = Instance([[0, 0], [1, 0], [0, 1], [3, 3]], [0.0, 1e-3, 2.0, 2e-3 + 2 * math.pi])
    c = inst.conditioning()
    assert c["n"] == 4
    assert c["smallest_orientation_gap_rad"] == pytest.approx(1e-3, rel=1e-9)
    assert c["smallest_orientation_gap_pair"] in ([0, 1], [1, 3])
    norms = {(i, j): np.linalg.norm(inst.meeting_points[i, j]) for i in range(4) for j in range(i + 1, 4)}
    best = max(norms, key=norms.get)
    assert c["largest_meeting_norm"] == pytest.approx(norms[best])
    assert tuple(c["largest_meeting_norm_pair"]) == best
    assert c["cannot_meet"] == []


def test_conditioning_of_one_agent_and_of_all_parallel_agents():
    """No pairs: None values; all parallel: a gap of 0 and no meeting norm."""
    one = Instance([[0, 0]], [0.0]).conditioning()
    assert one["smallest_orientation_gap_rad"] is None and one["cannot_meet"] == []
    par = Instance([[0, 0], [1, 0]], [0.3, 0.3]).conditioning()
    assert par["smallest_orientation_gap_rad"] == 0.0
    assert par["largest_meeting_norm"] is None
    assert par["cannot_meet"] == [(0, 1)]


def test_positions_at_meeting_point_brings_the_pair_together():
    """Instance.positions_at(u_ij) puts agents i and j at the same place."""
    inst = generate("clustered", 6, 2)
    at = inst.positions_at(inst.meeting_points[2, 5])
    assert np.linalg.norm(at[2] - at[5]) <= 1e-12 * (1 + np.linalg.norm(inst.meeting_points[2, 5]))


def test_repr_and_n():
    """n counts agents; the repr names the instance."""
    inst = generate("uniform", 7, 1)
    assert inst.n == 7
    assert repr(inst) == "Instance(name='uniform-n7-s1', n=7)"
