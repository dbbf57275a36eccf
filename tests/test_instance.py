"""The Instance type: validation, derived data, hashing and conditioning."""

from __future__ import annotations

import json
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
    assert inst.conditioning().colocated == ((0, 3),)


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
    assert c.n == 4
    assert c.smallest_orientation_gap_rad == pytest.approx(1e-3, rel=1e-9)
    assert c.smallest_orientation_gap_pair in ((0, 1), (1, 3))
    norms = {(i, j): np.linalg.norm(inst.meeting_points[i, j]) for i in range(4) for j in range(i + 1, 4)}
    best = max(norms, key=norms.get)
    assert c.largest_meeting_norm == pytest.approx(norms[best])
    assert c.largest_meeting_norm_pair == best
    assert c.cannot_meet == ()


def test_conditioning_of_one_agent_and_of_all_parallel_agents():
    """No pairs: None values; all parallel: a gap of 0 and no meeting norm."""
    one = Instance([[0, 0]], [0.0]).conditioning()
    assert one.smallest_orientation_gap_rad is None and one.cannot_meet == ()
    par = Instance([[0, 0], [1, 0]], [0.3, 0.3]).conditioning()
    assert par.smallest_orientation_gap_rad == 0.0
    assert par.largest_meeting_norm is None
    assert par.cannot_meet == ((0, 1),)


def test_conditioning_as_json_has_lists_for_pairs():
    """to_dict is what `orderbench info --json` prints: every field, pairs as lists."""
    inst = Instance([[0, 0], [1, 0], [2, 0], [0, 0]], [0.5, 0.5, 1.0, 0.5])
    d = inst.conditioning().to_dict()
    assert d["cannot_meet"] == [[0, 1], [1, 3]] and d["colocated"] == [[0, 3]]
    assert d["smallest_orientation_gap_pair"] == [0, 1] and d["pairs_measured"] is True
    assert json.loads(json.dumps(d)) == d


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


def _all_pairs_twin(instance: Instance) -> Instance:
    """The same agents with the all-pairs arrays computed (the reference path)."""
    twin = Instance(instance.positions, instance.orientations, name=instance.name)
    twin.meeting_points  # noqa: B018 - computes and caches the all-pairs arrays
    return twin


@pytest.mark.parametrize("family, n", [("uniform", 9), ("clustered", 12), ("near-parallel", 12),
                                       ("ring", 10), ("paper", 4), ("near-parallel", 60)])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_pair_scans_without_the_all_pairs_arrays_agree(family, n, seed):
    """Conditioning and cannot-meet pairs found blockwise / by sorting equal the all-pairs ones."""
    from orderbench.generate import generate

    inst = generate(family, n, seed=seed)
    twin = _all_pairs_twin(inst)
    assert inst.cannot_meet_pairs() == twin.cannot_meet_pairs()
    assert inst.conditioning() == twin.conditioning()


def test_parallel_groups_across_plus_minus_pi_are_found():
    """Orientations equal modulo 2 pi, written as pi and -pi or a turn apart, cannot meet."""
    ori = [np.pi, -np.pi, 0.5, 0.5 + 2 * np.pi, 0.5 + 1e-13, 3.0, -1.0]
    pos = [[0, 0], [1, 0], [2, 0], [3, 0], [4, 0], [5, 0], [5, 0]]
    inst = Instance(pos, ori)
    assert inst.cannot_meet_pairs() == _all_pairs_twin(inst).cannot_meet_pairs()
    assert {(0, 1), (2, 3), (2, 4), (3, 4)} <= set(inst.cannot_meet_pairs())
    assert inst.conditioning() == _all_pairs_twin(inst).conditioning()


def test_feasibility_needs_no_all_pairs_arrays():
    """Both problems decide feasibility from the cannot-meet pairs alone (info at large n)."""
    from orderbench.problems import make_problem

    ori = [0.0, 0.0, 1.0, 1.0, 2.0]
    inst = Instance([[0, 0], [1, 0], [2, 0], [3, 0], [4, 0]], ori)
    assert make_problem(inst, "no-propagation").unreachable_agents() == [1]
    assert make_problem(inst, "propagation").unreachable_agents() == []
    assert "_pairs" not in inst.__dict__
    # All three move in formation from different places: nobody ever meets agent 0.
    inst2 = Instance([[0, 0], [1, 0], [2, 0]], [0.0, 0.0, 0.0])
    assert make_problem(inst2, "propagation").unreachable_agents() == [1, 2]


def test_large_instances_are_described_without_the_pair_arrays(monkeypatch):
    """Above CONDITIONING_MAX_N, conditioning returns at once with what needs no pair scan."""
    from orderbench import instance as instance_module

    monkeypatch.setattr(instance_module, "CONDITIONING_MAX_N", 3)
    inst = Instance([[0, 0], [1, 0], [1, 0], [2, 2], [3, 1]], [0.0, 0.0, 1.0, 2.0, 3.0])
    c = inst.conditioning()
    assert c.pairs_measured is False and c.largest_meeting_norm is None
    assert c.cannot_meet == ((0, 1),) and c.colocated == ((1, 2),)
    assert c.smallest_orientation_gap_rad == 0.0
    assert "_pairs" not in inst.__dict__


@pytest.mark.parametrize("positions, orientations, words", [
    ([[0, 0], [1e101, 0]], [0.0, 1.0], "positions row 1"),
    ([[0, 0], [1, 0]], [0.0, -2e9], "orientations entry 1"),
    ([[0, 0], [1, 0]], [0.0, 1.0], None),
])
def test_magnitudes_beyond_the_model_are_refused(positions, orientations, words):
    """Coordinates beyond 1e100 and orientations beyond 1e9 rad are a ValueError naming them."""
    if words is None:
        Instance(positions, orientations)
        return
    with pytest.raises(ValueError, match=words):
        Instance(positions, orientations)


def test_a_name_with_a_lone_surrogate_is_refused():
    """A name that cannot be encoded (a lone surrogate) cannot be printed or stored."""
    with pytest.raises(ValueError, match="not valid Unicode"):
        Instance([[0, 0]], [0.0], name="\ud800")
