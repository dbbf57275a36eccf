"""Reference entries: validation, the library's merge rules, conflicts that are bugs."""

from __future__ import annotations

import pytest

from orderbench.reference_values import (
    Provenance,
    ReferenceConflict,
    ReferenceEntry,
    ReferenceStatus,
    merge_entry,
)

LS = Provenance("local-search", {"restarts": 2}, time_limit_s=60.0, seed=3, date="2026-12-15",
                orderbench="0.2.0")
MILP = Provenance("milp", time_limit_s=600.0)


def best(value, bound=None, by=LS):
    return ReferenceEntry(ReferenceStatus.BEST_KNOWN, value=value, bound=bound,
                          meetings=[[0, 1], [0, 2]], found_by=by, bound_by=MILP if bound else None)


def test_round_trip_keeps_every_field():
    """to_dict / from_dict are inverse, and absent fields are left out of the JSON."""
    entry = best(2.5, 2.25)
    doc = entry.to_dict()
    assert doc["status"] == "best-known" and doc["found_by"]["seed"] == 3
    assert ReferenceEntry.from_dict(doc) == entry
    assert "bound" not in best(2.5).to_dict()


def test_legacy_blocks_read_as_they_are():
    """Blocks written by earlier versions (status optimal/infeasible, source text) still read."""
    old = {"value": 1.5, "bound": 1.5, "status": "optimal", "source": "held-karp (orderbench 0.1.0)",
           "meetings": [[0, 1]]}
    entry = ReferenceEntry.from_dict(old)
    assert entry.status is ReferenceStatus.OPTIMAL and entry.gap == 0.0
    assert entry.source_label() == "held-karp (orderbench 0.1.0)"
    inf = ReferenceEntry.from_dict({"value": None, "bound": None, "status": "infeasible",
                                    "source": "exact-dp"})
    assert inf.status is ReferenceStatus.INFEASIBLE and inf.value is None


@pytest.mark.parametrize("doc, words", [
    ({"status": "good", "value": 1.0}, "status: 'good' is not one of"),
    ({"status": "best-known"}, "needs a value"),
    ({"status": "best-known", "value": "1"}, "finite number"),
    ({"status": "best-known", "value": 1.0, "meetings": [[0, 1.5]]}, "meetings"),
    ({"status": "best-known", "value": 1.0, "found_by": {"options": {}}}, "found_by"),
    ({"status": "infeasible", "value": 2.0}, "no value"),
    # Hand-written provenance (a contributed result): caught here, not when a table prints it.
    ({"status": "best-known", "value": 1.0, "found_by": {"solver": "me", "time_limit_s": "x"}},
     r"found_by\.time_limit_s: must be a positive number"),
    ({"status": "best-known", "value": 1.0, "found_by": {"solver": "me", "seed": 1.5}},
     r"found_by\.seed: must be an integer"),
    ({"status": "best-known", "value": 1.0, "bound_by": {"solver": "me", "date": 20261218}},
     r"bound_by\.date: must be a string"),
    ({"status": "best-known", "value": 1.0, "source": 5}, r"source: must be a string"),
])
def test_malformed_blocks_name_the_field(doc, words):
    """Each malformed block is a ValueError whose message names the field."""
    with pytest.raises(ValueError, match=words):
        ReferenceEntry.from_dict(doc, "reference.propagation")


def test_a_bound_above_the_value_is_a_conflict():
    """A stored bound above its own value is a ReferenceConflict, never an entry."""
    with pytest.raises(ReferenceConflict, match="exceeds"):
        ReferenceEntry.from_dict({"status": "best-known", "value": 1.0, "bound": 1.1})


def test_best_known_is_replaced_only_by_a_strictly_lower_value():
    """Equal or higher values keep the old entry (and its finder); lower ones replace it."""
    old = best(2.0)
    assert merge_entry(old, best(2.0, by=MILP)).changed is False
    assert merge_entry(old, best(2.1)).entry == old
    new = merge_entry(old, best(1.9, by=MILP))
    assert new.changed and new.entry.value == 1.9 and new.entry.found_by == MILP


def test_the_higher_bound_is_kept_and_closing_the_gap_proves_optimality():
    """Bounds only rise; a bound that meets the value makes the entry optimal."""
    merged = merge_entry(best(2.0, 1.5), best(2.2, 1.8)).entry
    assert merged.value == 2.0 and merged.bound == 1.8 and merged.status is ReferenceStatus.BEST_KNOWN
    proven = merge_entry(merged, best(2.3, 2.0)).entry
    assert proven.status is ReferenceStatus.OPTIMAL and proven.gap == 0.0


def test_a_proven_entry_is_never_replaced():
    """An optimum stays; a consistent finding is ignored, a contradicting one is a conflict."""
    opt = ReferenceEntry(ReferenceStatus.OPTIMAL, value=2.0, found_by=MILP)
    assert merge_entry(opt, best(2.5)).entry == opt
    with pytest.raises(ReferenceConflict, match="stored bound exceeds the new value"):
        merge_entry(opt, best(1.5))
    with pytest.raises(ReferenceConflict, match="new bound exceeds"):
        merge_entry(opt, best(3.0, 2.5))
    inf = ReferenceEntry(ReferenceStatus.INFEASIBLE)
    with pytest.raises(ReferenceConflict, match="infeasibility"):
        merge_entry(inf, best(1.0))


def test_a_new_optimum_must_not_exceed_the_best_known_value():
    """Proving an optimum above a verified cost is a bug somewhere."""
    with pytest.raises(ReferenceConflict, match="exceeds the stored value"):
        merge_entry(best(2.0), ReferenceEntry(ReferenceStatus.OPTIMAL, value=2.5))
    ok = merge_entry(best(2.0), ReferenceEntry(ReferenceStatus.OPTIMAL, value=1.9))
    assert ok.entry.status is ReferenceStatus.OPTIMAL and ok.entry.value == 1.9
