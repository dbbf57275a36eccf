"""Benchmark scripts: they start, never overwrite a shipped table unless asked, and check
their optional dependencies before any work."""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[1]
BENCH_DIR = REPO_ROOT / "benchmarks"
SCRIPTS = sorted(p for p in BENCH_DIR.glob("*.py") if not p.name.startswith("_"))

sys.path.insert(0, str(BENCH_DIR))
import _output  # noqa: E402  (the benchmarks' own helper module, not a package)


def _parse(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    _output.add_output_arguments(parser, "table.md")
    return parser.parse_args(argv)


def test_default_output_is_a_new_file_not_the_shipped_table(tmp_path, monkeypatch):
    """Without flags a run writes results/benchmarks/runs/NAME-TIMESTAMP.md."""
    monkeypatch.setattr(_output, "RESULTS_DIR", tmp_path)
    paths = _output.output_paths(_parse([]))
    assert paths.table.parent == tmp_path / "runs"
    assert paths.table.name.startswith("table-") and paths.table.suffix == ".md"
    assert paths.sibling(".jsonl").suffix == ".jsonl"


def test_replace_and_out_choose_the_file(tmp_path, monkeypatch):
    """--replace writes the shipped table, --out the named file; both at once is refused."""
    monkeypatch.setattr(_output, "RESULTS_DIR", tmp_path)
    assert _output.output_paths(_parse(["--replace"])).table == tmp_path / "table.md"
    assert _output.output_paths(_parse(["--out", str(tmp_path / "x.md")])).table == tmp_path / "x.md"
    with pytest.raises(SystemExit, match="not both"):
        _output.output_paths(_parse(["--replace", "--out", "y.md"]))


def test_missing_dependency_stops_before_any_work():
    """A missing optional package is an exit naming the pip command."""
    with pytest.raises(SystemExit, match="pip install 'no-such-package>=1'"):
        _output.require_modules({"no_such_module_for_orderbench": "no-such-package>=1"})
    _output.require_modules({"numpy": "numpy"})  # present: returns


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: p.name)
def test_every_script_starts_and_offers_replace(script):
    """Each script's --help runs and documents --replace (no script writes shipped files by default)."""
    proc = subprocess.run([sys.executable, str(script), "--help"], capture_output=True, text=True,
                          cwd=REPO_ROOT, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "--replace" in proc.stdout


def test_a_run_better_than_the_best_known_is_kept_and_can_be_stored(tmp_path, capsys):
    """keep_if_better saves a solve result below the best-known value (and only then), and
    the file it writes is what `orderbench reference --solution` stores."""
    from orderbench.cli import main
    from orderbench.generate import generate
    from orderbench.instance_io import read_instance, write_instance
    from orderbench.solve import solve

    inst = generate("uniform", 40, 3)
    instance_path = write_instance(inst, tmp_path / "u40.json")
    paths = _output.output_paths(_parse(["--out", str(tmp_path / "t.md")]))
    record = solve(inst, "propagation", "greedy", time_limit_s=10, seed=0)
    assert _output.keep_if_better(paths, record, instance_path, record.cost) is None
    saved = _output.keep_if_better(paths, record, instance_path, record.cost * 1.01,
                                   label="greedy[x=1]")
    assert saved is not None and saved.parent == tmp_path / "t.solutions"
    assert "greedy_x_1_" in saved.name
    hint = capsys.readouterr().err
    assert f"--solution {saved}" in hint
    assert main(["reference", str(instance_path), "--solution", str(saved)]) == 0
    stored = read_instance(instance_path).reference["propagation"]
    assert stored["value"] == record.cost and stored["found_by"]["solver"] == "greedy"
