"""Seeded instance families: determinism (golden file hashes), family shapes, the quick set."""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path

import numpy as np
import pytest

from orderbench.brute_force import brute_force
from orderbench.generate import (
    FAMILIES,
    GENERATOR_VERSION,
    PAPER_ORIENTATIONS,
    PAPER_POSITIONS,
    generate,
)
from orderbench.geometry import orientation_gap
from orderbench.instance_io import dumps_instance, read_instance

QUICK_DIR = Path(__file__).resolve().parents[1] / "instances" / "quick"

#: SHA-256 of the file bytes of a few generated instances.  A change here means every
#: published instance of that family changed: bump GENERATOR_VERSION and say so.
GOLDEN_SHA256 = {
    ("uniform", 5, 0, ()): "3bfb12d8ebcd84a90f7267c94fa407f5f28f565a6a1a4177d6d7ed9e94a55a79",
    ("clustered", 8, 1, ()): "c736528f3f02f9529d76ae664032cbc1c1b0fd8e6d822bb0c156d5cb92b95a26",
    ("near-parallel", 8, 1, ()): "4212eb10610c7dcd4f4c640caa3b795f1d8550b123a3344e568f742fb4110200",
    ("ring", 12, 0, ()): "b34782eecc622a2a3bf485ef81830acc308d8b91dee77b458c4e3b40b2a27f9e",
    ("paper", 4, 0, ()): "e58706e2cbaa23ef608dc3ce6a77540b9bfb00376ccd5c87cc0831c04b1a09a5",
    ("paper", 4, 2, ()): "3a03c16ad12ff21e24623de62d67dd2c7134e3b8a150a367e197d341d7737a89",
    ("near-parallel", 6, 3, (("band_rad", 0.001),)):
        "be609754169767fe8d240f9f3dead411df369dfb19ee2145f249ec5b441c1066",
}


@pytest.mark.parametrize("key", list(GOLDEN_SHA256), ids=lambda k: f"{k[0]}-n{k[1]}-s{k[2]}")
def test_golden_file_hashes(key):
    """The same (family, n, seed, options) gives these exact file bytes on any machine."""
    family, n, seed, options = key
    text = dumps_instance(generate(family, n, seed, **dict(options)))
    assert hashlib.sha256(text.encode("utf-8")).hexdigest() == GOLDEN_SHA256[key]


@pytest.mark.parametrize("family", sorted(FAMILIES))
def test_equal_arguments_equal_output_and_seeds_differ(family):
    """Two calls with equal arguments agree bitwise; another seed gives other agents."""
    n = 4 if family == "paper" else 9
    a, b, c = generate(family, n, 5), generate(family, n, 5), generate(family, n, 6)
    assert dumps_instance(a) == dumps_instance(b)
    assert a.content_sha256() != c.content_sha256()


def test_families_do_not_share_random_draws():
    """Same seed, different family: independent orientations (one stream per family)."""
    u, r = generate("uniform", 8, 3), generate("ring", 8, 3)
    assert not np.intersect1d(u.orientations, r.orientations).size


def test_names_and_provenance():
    """Names are family-nN-sS (plus options); meta records family, n, seed, generator."""
    inst = generate("clustered", 7, 2)
    assert inst.name == "clustered-n7-s2"
    assert inst.meta == {"family": "clustered", "n": 7, "seed": 2,
                         "generator": f"orderbench.generate/{GENERATOR_VERSION}"}
    opt = generate("clustered", 7, 2, spread=0.02, clusters=3)
    assert opt.name == "clustered-n7-s2-clusters3-spread0.02"
    assert opt.meta["options"] == {"clusters": 3, "spread": 0.02}


def test_default_n():
    """Without n, each family uses its default size."""
    assert generate("uniform").n == FAMILIES["uniform"].default_n
    assert generate("paper").n == 4


@pytest.mark.parametrize("kwargs, match", [
    ({"family": "grid", "n": 5}, "unknown family 'grid'"),
    ({"family": "uniform", "n": 0}, "n must be >= 1"),
    ({"family": "uniform", "n": 5, "seed": -1}, "seed must be >= 0"),
    ({"family": "paper", "n": 5}, "n = 4"),
    ({"family": "uniform", "n": 5, "spread": 0.1}, "bad option"),
    ({"family": "near-parallel", "n": 5, "band_rad": 4.0}, "band_rad"),
    ({"family": "clustered", "n": 5, "clusters": 0}, "clusters must be >= 1"),
    ({"family": "ring", "n": 5, "radius": -1.0}, "radius must be positive"),
])
def test_bad_arguments_raise_value_error(kwargs, match):
    """Unknown families and options, n < 1, negative seeds and bad parameters are refused."""
    with pytest.raises(ValueError, match=match):
        generate(**kwargs)


def test_uniform_ranges():
    """uniform: positions in the unit square, orientations in (-pi, pi]."""
    inst = generate("uniform", 200, 1)
    assert np.all((inst.positions >= 0) & (inst.positions < 1))
    assert np.all((inst.orientations > -math.pi) & (inst.orientations <= math.pi))


def test_clustered_positions_form_tight_groups():
    """clustered with one cluster: every agent within one small square of side spread."""
    inst = generate("clustered", 30, 4, clusters=1, spread=0.05)
    assert np.ptp(inst.positions, axis=0).max() <= 0.05
    spread_default = generate("clustered", 60, 4)
    assert np.all((spread_default.positions > -0.05) & (spread_default.positions < 1.05))


def test_near_parallel_band_and_conditioning():
    """near-parallel: all headings within band_rad; meeting points far beyond uniform's."""
    inst = generate("near-parallel", 12, 2, band_rad=0.01)
    i, j = np.triu_indices(12, k=1)
    assert orientation_gap(inst.orientations[i], inst.orientations[j]).max() <= 0.01
    far = inst.conditioning().largest_meeting_norm
    near = generate("uniform", 12, 2).conditioning().largest_meeting_norm
    assert far > 100 * near


def test_ring_positions_on_the_circle():
    """ring: every agent at distance radius from (1/2, 1/2)."""
    inst = generate("ring", 50, 3, radius=0.25)
    np.testing.assert_allclose(np.linalg.norm(inst.positions - 0.5, axis=1), 0.25, rtol=1e-14)


def test_paper_seed_0_is_the_example_and_other_seeds_jitter_it():
    """paper: seed 0 reproduces the stored example; seed k > 0 stays within jitter / 2."""
    base = generate("paper", 4, 0)
    np.testing.assert_array_equal(base.positions, PAPER_POSITIONS)
    np.testing.assert_array_equal(base.orientations, PAPER_ORIENTATIONS)
    moved = generate("paper", 4, 1, jitter=0.02)
    assert 0 < np.abs(moved.positions - base.positions).max() <= 0.01
    assert 0 < np.abs(moved.orientations - base.orientations).max() <= 0.01


def test_paper_example_has_the_structure_of_figs_3_and_4():
    """Optimal without propagation: agent 0 meets 2, 1, 3 (Fig. 3); with propagation:
    (0, 2), (2, 1), (2, 3), about 10 % shorter (Fig. 4)."""
    inst = generate("paper", 4, 0)
    a, b = brute_force(inst, "no-propagation"), brute_force(inst, "propagation")
    assert a.solution.meetings == ((0, 2), (0, 1), (0, 3))
    assert b.solution.meetings == ((0, 2), (2, 1), (2, 3))
    assert 0.05 < 1 - b.cost / a.cost < 0.15


def test_quick_set_matches_the_generator():
    """Each shipped quick-set file holds exactly what its recorded (family, n, seed) make."""
    files = sorted(QUICK_DIR.glob("*.json"))
    assert 15 <= len(files) <= 25
    families = set()
    for path in files:
        inst = read_instance(path)
        meta = inst.meta
        regenerated = generate(meta["family"], meta["n"], meta["seed"], **meta.get("options", {}))
        assert inst.name == regenerated.name == path.stem
        assert inst.content_sha256() == regenerated.content_sha256(), path.name
        assert 4 <= inst.n <= 12
        doc = json.loads(path.read_text())
        doc.pop("reference", None)  # reference values may be added to shipped files later
        assert doc == json.loads(dumps_instance(regenerated)), path.name
        families.add(meta["family"])
    assert families == set(FAMILIES)


@pytest.mark.parametrize("family, option", [("paper", "jitter"), ("ring", "radius"),
                                            ("clustered", "spread"), ("near-parallel", "band_rad")])
@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_non_finite_options_are_rejected(family, option, value):
    """A NaN/inf family option is a ValueError naming it (it used to reach meta and break JSON)."""
    with pytest.raises(ValueError, match=f"{family}: option {option} must be a finite number"):
        generate(family, 4, seed=0, **{option: value})


def test_unknown_option_names_the_option_and_the_known_ones():
    """An unknown option is named with the family's real parameters, not a Python TypeError."""
    with pytest.raises(ValueError, match=r"clustered: bad option: unknown 'cluster' \(this family takes "
                                         r"clusters, spread\)"):
        generate("clustered", 6, seed=0, cluster=3)


def test_cli_generate_with_a_nan_option_is_one_line(tmp_path, capsys):
    """generate --option jitter=NaN: exit 2 and one error line, no file written."""
    from orderbench.cli import main

    out = tmp_path / "p.json"
    assert main(["generate", "--family", "paper", "-o", str(out), "--option", "jitter=NaN"]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert "jitter" in err
    assert not out.exists()


def test_generate_refuses_absurd_sizes_with_a_clear_error(capsys):
    """n above MAX_AGENTS is a one-line error (exit 2), not an out-of-memory kill."""
    from orderbench.cli import main
    from orderbench.generate import MAX_AGENTS

    with pytest.raises(ValueError, match="n must be <="):
        generate("uniform", MAX_AGENTS + 1, 0)
    assert main(["generate", "--family", "uniform", "--n", "100000000", "-o", "/nonexistent/x.json"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "n must be <=" in err[0]
