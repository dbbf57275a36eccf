"""Exports and figures are written whole or not at all (issue 11, point 10)."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest
from matplotlib.figure import Figure
from report_helpers import write_store

from orderbench.generate import generate
from orderbench.plots.instance import save_instance_plot
from orderbench.report import analyse, export_analysis, load_results


class _Killed(Exception):
    """Stands for the process dying in the middle of writing."""


def test_a_parquet_export_that_dies_midway_keeps_the_previous_file(tmp_path, monkeypatch):
    store = write_store(tmp_path / "results")
    analysis = analyse(load_results(store))
    export_analysis(analysis, store, ["parquet"])
    before = (store / "jobs.parquet").read_bytes()

    def dies_midway(self, target, *args, **kwargs):
        if hasattr(target, "write"):
            target.write(b"PAR1 half a file")
        else:
            Path(target).write_bytes(b"PAR1 half a file")
        raise _Killed

    monkeypatch.setattr(pd.DataFrame, "to_parquet", dies_midway)
    with pytest.raises(_Killed):
        export_analysis(analysis, store, ["parquet"])
    assert (store / "jobs.parquet").read_bytes() == before
    assert not list(store.glob(".*.tmp"))


def test_a_figure_that_dies_midway_keeps_the_previous_file(tmp_path, monkeypatch):
    inst = generate("uniform", 5, seed=0)
    path = save_instance_plot(inst, tmp_path / "inst.png")
    before = path.read_bytes()

    def dies_midway(self, target, *args, **kwargs):
        if hasattr(target, "write"):
            target.write(b"\x89PNG half")
        else:
            Path(target).write_bytes(b"\x89PNG half")
        raise _Killed

    monkeypatch.setattr(Figure, "savefig", dies_midway)
    with pytest.raises(_Killed):
        save_instance_plot(inst, path)
    assert path.read_bytes() == before


def test_a_planted_symlink_at_a_figure_is_replaced_not_followed(tmp_path):
    outside = tmp_path / "outside.txt"
    outside.write_text("keep me")
    (tmp_path / "figs").mkdir()
    (tmp_path / "figs" / "inst.png").symlink_to(outside)
    save_instance_plot(generate("uniform", 5, seed=0), tmp_path / "figs" / "inst.png")
    assert outside.read_text() == "keep me"
    assert not (tmp_path / "figs" / "inst.png").is_symlink()


def test_results_returned_past_the_time_limit_are_counted(tmp_path):
    """Issue 11, point 7: an answer at twice the limit shows in the summary's over_limit."""
    from report_helpers import entry, outcome

    from orderbench.harness.store import ResultStore
    from orderbench.report import build_report

    a = entry("inst-a", 5, 0)
    with ResultStore(tmp_path / "r") as store:
        run = store.start_run("hand", 1, {})
        store.add_instances([a])
        store.add_outcome(run, outcome(a, "late", "feasible", 5.0, 20.0))   # limit 10 s
        store.add_outcome(run, outcome(a, "prompt", "feasible", 5.0, 1.0))
        store.finish_run(run, {})
    summary = build_report(analyse(load_results(tmp_path / "r"))).summary.set_index("solver")
    assert summary.loc["late", "over_limit"] == 1
    assert summary.loc["prompt", "over_limit"] == 0
