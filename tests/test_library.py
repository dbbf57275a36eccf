"""The instance library: manifests match the files, suites select what they say, the
shipped files are exactly what the generator makes."""

from __future__ import annotations

import json

import pytest

from orderbench import library
from orderbench.cli import main
from orderbench.generate import generate
from orderbench.instance_io import dumps_instance, read_instance
from orderbench.library import LibraryError, SizeRange, get_suite

SHIPPED = [library.INSTANCES_DIR / "quick", library.INSTANCES_DIR / "standard"]


@pytest.mark.parametrize("folder", SHIPPED, ids=lambda p: p.name)
def test_shipped_manifest_is_the_manifest_of_the_files(folder):
    """manifest.csv is byte-identical to the one rebuilt from the instance files."""
    expected = library.manifest_text(library.build_manifest(folder))
    assert (folder / library.MANIFEST_NAME).read_text(encoding="utf-8") == expected


def test_standard_library_has_every_family_size_and_seed():
    """Every (family, n, seed) of the design is present, plus the paper's example."""
    rows = library.load_manifest(library.INSTANCES_DIR / "standard")
    have = {(r.family, r.n, r.seed) for r in rows}
    for family in library.STANDARD_FAMILIES:
        for n in library.STANDARD_SIZES:
            for seed in library.STANDARD_SEEDS:
                assert (family, n, seed) in have
    assert {("paper", 4, s) for s in library.PAPER_SEEDS} <= have
    assert len(rows) == len(have) == 4 * 10 * 3 + 3


@pytest.mark.parametrize("family, n, seed", [("uniform", 10, 0), ("clustered", 25, 2),
                                             ("near-parallel", 100, 1), ("ring", 1000, 2),
                                             ("paper", 4, 1)])
def test_shipped_agents_are_regenerated_bit_for_bit(family, n, seed):
    """The generator remakes the shipped agents exactly (references aside)."""
    shipped = read_instance(library.INSTANCES_DIR / "standard" / f"{family}-n{n}-s{seed}.json")
    fresh = generate(family, n, seed=seed)
    assert fresh.content_sha256() == shipped.content_sha256()
    assert dumps_instance(fresh) == dumps_instance(
        type(shipped)(shipped.positions, shipped.orientations, name=shipped.name, meta=shipped.meta))


@pytest.mark.parametrize("text, lo, hi", [("50", 50, 50), ("50..200", 50, 200), ("..30", None, 30),
                                          ("500..", 500, None), (" 10 .. 20 ", 10, 20)])
def test_size_ranges_parse(text, lo, hi):
    """Sizes and ranges, open at either end."""
    assert SizeRange.parse(text) == SizeRange(lo, hi)


@pytest.mark.parametrize("text", ["", "..", "x", "20..10", "1.5", "-3"])
def test_bad_size_ranges_are_one_line_errors(text):
    """A malformed or empty range names the option."""
    with pytest.raises(LibraryError, match="^n: "):
        SizeRange.parse(text)


def test_suites_select_their_tiers_families_seeds_and_sizes():
    """main: 4 families x 5 sizes x seed 0; small: n <= 30; large: n >= 500; limits by tier."""
    main_rows = get_suite("main").rows()
    assert len(main_rows) == 20 and {r.seed for r in main_rows} == {0}
    assert sorted({r.n for r in main_rows}) == [10, 20, 30, 100, 500]
    assert get_suite("main").time_limit_for(500) == 10.0
    assert all(r.n <= 30 for r in get_suite("small").rows())
    assert {r.n for r in get_suite("large").rows()} == {500, 1000}
    std = get_suite("standard")
    assert std.time_limit_for(30) == 10.0 and std.time_limit_for(200) == 60.0
    assert std.time_limit_for(1000) == 300.0
    assert len(get_suite("quick").files()) == 20
    with pytest.raises(LibraryError, match="no suite named 'nope'; known suites: quick"):
        get_suite("nope")


def test_a_damaged_manifest_is_named(tmp_path):
    """Missing manifests, other columns and bad cells give one line naming the file."""
    with pytest.raises(LibraryError, match="no manifest"):
        library.load_manifest(tmp_path)
    (tmp_path / "manifest.csv").write_text("name,n\nx,1\n")
    with pytest.raises(LibraryError, match="columns are not those of a manifest"):
        library.load_manifest(tmp_path)
    text = (library.INSTANCES_DIR / "quick" / "manifest.csv").read_text().splitlines()
    cells = text[1].split(",")
    cells[3] = "many"
    (tmp_path / "manifest.csv").write_text("\n".join([text[0], ",".join(cells)]) + "\n")
    with pytest.raises(LibraryError, match="line 2: column 'n'"):
        library.load_manifest(tmp_path)


def test_cli_lists_filters_and_indexes(tmp_path, capsys):
    """instances --suite/--n/--family/--status/--files/--json, and --write-manifest."""
    assert main(["instances", "--suite", "quick", "--n", "8..12", "--family", "ring", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [r["name"] for r in rows] == ["ring-n8-s0", "ring-n8-s1", "ring-n12-s0"]
    assert rows[0]["references"]["propagation"]["status"] == "optimal"
    assert main(["instances", "--suite", "quick", "--status", "best-known", "--files"]) == 0
    assert capsys.readouterr().out == ""
    from orderbench.instance_io import write_instance

    write_instance(generate("uniform", 5, seed=0), tmp_path / "a.json")
    assert main(["instances", "--write-manifest", str(tmp_path)]) == 0
    assert library.load_manifest(tmp_path)[0].name == "uniform-n5-s0"
    assert main(["instances", "--suite", "quick", "--n", "9..3"]) == 2
    assert "the range '9..3' is empty" in capsys.readouterr().err
