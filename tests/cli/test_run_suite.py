"""``orderbench run --suite``: each size tier of a suite with its own time limit."""

from __future__ import annotations

import sqlite3

import pytest

from orderbench import library
from orderbench.cli import main
from orderbench.generate import generate
from orderbench.instance_io import write_instance


@pytest.fixture
def tiny_suite(tmp_path, monkeypatch):
    """A suite 'tiny' over two instances, n = 5 (limit 3 s) and n = 9 (limit 4 s)."""
    folder = tmp_path / "instances" / "lib"
    for n in (5, 9):
        write_instance(generate("uniform", n, seed=0), folder / f"uniform-n{n}-s0.json")
    library.write_manifest(folder)
    suite = library.Suite("tiny", "two tiers", "lib", (library.SizeTier("a", 1, 6, 3.0),
                                                       library.SizeTier("b", 7, 99, 4.0)))
    monkeypatch.setattr(library, "INSTANCES_DIR", tmp_path / "instances")
    monkeypatch.setitem(library.SUITES, "tiny", suite)
    return tmp_path


def test_each_tier_runs_with_its_limit(tiny_suite, capsys):
    """Jobs of n = 5 get 3 s, of n = 9 get 4 s; one summary line per tier."""
    results = tiny_suite / "res"
    assert main(["run", "--suite", "tiny", "--solver", "greedy", "--results", str(results),
                 "--no-progress", "--workers", "1"]) == 0
    with sqlite3.connect(results / "orderbench.sqlite") as db:
        limits = dict(db.execute("SELECT DISTINCT n, time_limit_s FROM jobs").fetchall())
    assert limits == {5: 3.0, 9: 4.0}
    assert capsys.readouterr().out.count("orderbench run: ran") == 2


@pytest.mark.parametrize("extra, words", [(["--time-limit", "2"], "does not go with --suite"),
                                          (["--instances", "x.json"], "not both"),
                                          (["--suite", "nope"], "no suite named 'nope'")])
def test_conflicting_or_unknown_suite_arguments(tiny_suite, capsys, extra, words):
    """One line, exit 2, nothing run."""
    argv = ["run", "--suite", "tiny", "--results", str(tiny_suite / "r")] + extra
    assert main(argv) == 2
    assert words in capsys.readouterr().err
    assert not (tiny_suite / "r" / "orderbench.sqlite").exists()
