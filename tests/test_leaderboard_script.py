"""benchmarks/leaderboard.py: its tables cover the suite's instances and nothing else."""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd

from orderbench import library
from orderbench.library import SizeTier, Suite

BENCH_DIR = Path(__file__).resolve().parents[1] / "benchmarks"
sys.path.insert(0, str(BENCH_DIR))
import leaderboard  # noqa: E402  (a script of benchmarks/, not a package module)


def _tiny_suite(family: str, n: int) -> Suite:
    return Suite("tiny", "two quick instances", "quick", (SizeTier("all", 1, 20, 0.5),),
                 families=(family,), seeds=(0,), sizes=(n,))


def test_a_resumed_store_keeps_jobs_of_other_instances_out_of_the_tables(tmp_path, monkeypatch):
    """A store left by an earlier definition of the suite (other instances) is resumed, but
    the regenerated tables count only the jobs on the suite's current instances."""
    out = tmp_path / "lb"
    # The speed factor is not what this test is about: reuse the cached one (as the tests
    # configure calibration.for_run to) instead of timing the workload twice.
    monkeypatch.setattr(leaderboard.calibration, "calibrate",
                        lambda: leaderboard.calibration.for_run()[0])
    monkeypatch.setitem(library.SUITES, "tiny", _tiny_suite("paper", 4))
    assert leaderboard.main(["--suite", "tiny", "--out", str(out), "--workers", "1"]) == 0
    first = pd.read_csv(out / "leaderboard.csv")
    assert {"profile-no-propagation.svg", "profile-propagation.svg"} <= {
        p.name for p in out.iterdir()}
    # Reproducible figures (no date, no random clip-path ids): the same store draws the
    # same bytes, so a regenerated leaderboard's diff shows only what changed.
    from orderbench.report import analyse, load_results

    analysis = analyse(load_results(out / "store"))
    for again in (tmp_path / "a", tmp_path / "b"):
        again.mkdir()
        leaderboard._figures(analysis, again)
    for name in ("profile-no-propagation.svg", "profile-propagation.svg"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()
    assert "<dc:date>" not in (out / "profile-propagation.svg").read_text()
    monkeypatch.setattr(leaderboard, "_figures", lambda analysis, out: None)  # drawn above
    monkeypatch.setitem(library.SUITES, "tiny", _tiny_suite("uniform", 5))
    assert leaderboard.main(["--suite", "tiny", "--out", str(out), "--workers", "1"]) == 0
    second = pd.read_csv(out / "leaderboard.csv")
    # One instance per definition; the store now holds both, the tables only the second's.
    assert len(library.SUITES["tiny"].rows()) == 1
    assert (first["jobs"] >= 1).all() and (second["jobs"] >= 1).all()
    key = ["problem", "tier", "solver"]
    merged = first.merge(second, on=key, suffixes=("_first", "_second"))
    assert len(merged) == len(first) == len(second)
    assert (merged["jobs_second"] == merged["jobs_first"]).all()
