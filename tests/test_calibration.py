"""Machine-speed calibration: a positive factor, stored and found again on this machine."""

from __future__ import annotations

import json

import pytest

from orderbench import calibration
from orderbench.cli import main


def test_calibration_gives_a_positive_factor_and_normalises():
    """The factor is the geometric mean of reference/measured; normalised = raw * factor."""
    cal = calibration.calibrate(repeats=1)
    ratios = [cal.reference_seconds[k] / cal.kernel_seconds[k] for k in cal.kernel_seconds]
    assert set(cal.kernel_seconds) == {"scalar", "vector"}
    assert cal.speed_factor == pytest.approx((ratios[0] * ratios[1]) ** 0.5)
    assert cal.normalised(2.0) == pytest.approx(2.0 * cal.speed_factor)


#: The workload's answers (WORKLOAD_VERSION 1): the 2-opt tour length after one pass and
#: the Held-Karp optimum.  A change of the workload changes them, and then needs a new
#: WORKLOAD_VERSION and new REFERENCE_SECONDS (the old factors would no longer compare).
WORKLOAD_ANSWERS = {1: (56.568125301166546, 3.8291394873486206)}


def test_kernels_compute_fixed_answers():
    """The workload is fixed: the same tour length and DP optimum on every machine and
    every run (it compared each kernel with itself, which no change of the workload fails)."""
    scalar, vector = WORKLOAD_ANSWERS[calibration.WORKLOAD_VERSION]
    assert calibration._scalar_kernel() == pytest.approx(scalar, rel=1e-12)
    assert calibration._vector_kernel() == pytest.approx(vector, rel=1e-12)


def test_stored_calibration_is_loaded_only_for_this_machine_and_workload(tmp_path):
    """save/load round trip; another machine's or workload's file is ignored."""
    cal = calibration.Calibration(1.25, {"scalar": 0.08, "vector": 0.08},
                                  dict(calibration.REFERENCE_SECONDS),
                                  calibration.WORKLOAD_VERSION, calibration._machine(), "now")
    path = calibration.save(cal, tmp_path / "c.json")
    assert calibration.load(path) == cal
    other = dict(cal.to_dict(), machine="another machine")
    path.write_text(json.dumps(other))
    assert calibration.load(path) is None
    path.write_text("{not json")
    assert calibration.load(path) is None
    assert calibration.load(tmp_path / "missing.json") is None


def test_cli_stores_the_factor(tmp_path, capsys):
    """orderbench calibrate --repeats 1 -o FILE --json prints and stores the calibration."""
    out = tmp_path / "cal.json"
    assert main(["calibrate", "--repeats", "1", "-o", str(out), "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed["speed_factor"] > 0 and calibration.load(out) is not None
    assert main(["calibrate", "--repeats", "0", "-o", str(out)]) == 2


def test_every_run_stores_its_speed_factor_and_reports_normalise_with_it(tmp_path, monkeypatch):
    """A run's metadata holds the machine's calibration (from the cache here), the analysis
    gives each job its run's factor, and sgm normalised = the sgm of raw times x factor."""
    import dataclasses as dc

    from orderbench.generate import generate
    from orderbench.harness.local import WorkerSettings
    from orderbench.harness.run import RunConfig, run_benchmark
    from orderbench.instance_io import write_instance
    from orderbench.report.analysis import analyse
    from orderbench.report.load import load_results
    from orderbench.report.tables import shifted_geometric_mean

    cal = dc.replace(calibration.calibrate(repeats=1), speed_factor=0.5)
    cache = tmp_path / "cal.json"
    calibration.save(cal, cache)
    monkeypatch.setattr(calibration, "DEFAULT_CACHE", cache)
    folder = tmp_path / "inst"
    folder.mkdir()
    write_instance(dc.replace(generate("uniform", 6, seed=0), name="u6"), folder / "u6.json")
    run_benchmark(RunConfig(instances=[str(folder)], solvers=["greedy"], problems=["no-propagation"],
                            results_dir=str(tmp_path / "r"), workers=1, time_limit_s=2.0,
                            progress=False, settings=WorkerSettings(warmup=False)),
                  command_line=["orderbench", "run"])
    analysis = analyse(load_results(tmp_path / "r"))
    meta = analysis.runs.iloc[0]["metadata"]
    assert meta["calibration"]["speed_factor"] == 0.5 and meta["calibration"]["source"] == "cache"
    assert list(analysis.jobs["speed_factor"]) == [0.5]
    from orderbench.report.tables import summary_table
    row = summary_table(analysis.labelled_jobs).iloc[0]
    raw = float(analysis.jobs["wall_s"].iloc[0])
    assert row["sgm_normalised_s"] == pytest.approx(shifted_geometric_mean([raw * 0.5]))


def test_a_run_measures_its_own_factor_unless_told_to_reuse(tmp_path, monkeypatch):
    """Without the reuse variable a run measures (a cached factor is ignored); with it, the
    stored one is used, and one is measured and stored when none is."""
    import dataclasses as dc

    cache = tmp_path / "cal.json"
    calibration.save(dc.replace(calibration.calibrate(repeats=1), speed_factor=123.0), cache)
    monkeypatch.delenv(calibration.REUSE_ENV, raising=False)
    cal, source = calibration.for_run(cache)
    assert source == "measured" and cal.speed_factor != 123.0
    monkeypatch.setenv(calibration.REUSE_ENV, "1")
    assert calibration.for_run(cache)[0].speed_factor == 123.0
    fresh = tmp_path / "none.json"
    assert calibration.for_run(fresh)[1] == "measured" and calibration.load(fresh) is not None
