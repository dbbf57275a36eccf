"""The example plug-in package: installed with pip, found through its entry point, conformant."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from orderbench.cli import main
from orderbench.registry import find_solver_class, plugin_entries
from orderbench.testing import check_solver, parametrize_with_checks


@pytest.fixture
def example_entry(example_plugin_path):
    """The registry's entry of the installed example plug-in."""
    entries = [e for e in plugin_entries() if e.name == "example-nn"]
    assert len(entries) == 1, entries
    return entries[0]


def test_discovered_through_its_entry_point(example_entry):
    """The installed distribution's entry point is found, with the distribution named."""
    assert example_entry.source == "entry point"
    assert example_entry.distribution == "orderbench-example-solver"
    assert example_entry.distribution_version == "0.1.0"
    assert example_entry.target == "orderbench_example_solver.solver:RandomRestartNearestNeighbour"


@pytest.mark.parametrize("problem", ["no-propagation", "propagation"])
def test_found_by_name_for_both_problems(example_entry, problem):
    """find_solver_class resolves the plug-in's name for each problem it declares."""
    entry, cls = find_solver_class("example-nn", problem)
    assert entry == example_entry and cls.__name__ == "RandomRestartNearestNeighbour"


def test_solvers_command_shows_the_distribution(example_entry, capsys):
    """`orderbench solvers` lists the plug-in with its origin: entry point and distribution."""
    assert main(["solvers", "--json"]) == 0
    rows = [r for r in json.loads(capsys.readouterr().out) if r["name"] == "example-nn"]
    assert rows and rows[0]["source"] == "entry point"
    assert rows[0]["distribution"] == "orderbench-example-solver"
    assert main(["solvers"]) == 0
    line = next(x for x in capsys.readouterr().out.splitlines() if x.startswith("example-nn"))
    assert "entry point (orderbench-example-solver 0.1.0)" in line


def test_the_example_passes_the_full_kit(example_entry):
    """The example plug-in passes every applicable check of the full kit."""
    _, cls = find_solver_class("example-nn", "propagation")
    report = check_solver(cls())
    assert report.ok, report.format_table()


def test_check_solver_command_in_a_fresh_process(example_plugin_path):
    """`orderbench check-solver example-nn --quick` in a new interpreter exits 0."""
    env = dict(os.environ)
    if example_plugin_path is not None:
        env["PYTHONPATH"] = os.pathsep.join(filter(None, [example_plugin_path,
                                                          env.get("PYTHONPATH")]))
    code = "import sys; from orderbench.cli import main; sys.exit(main(sys.argv[1:]))"
    done = subprocess.run([sys.executable, "-c", code, "check-solver", "example-nn", "--quick"],
                          capture_output=True, text=True, env=env, timeout=120, check=False)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "entry point (orderbench-example-solver 0.1.0)" in done.stdout
    assert "FAILED" not in done.stdout


def _example_solvers():
    # Loaded from the source file (as a file solver) so that collection does not depend on
    # the install, and the installed package's module name stays free for the entry point.
    from orderbench.registry import load_file_solver

    spec = (f"{Path(__file__).resolve().parents[2]}/examples/orderbench-example-solver/src/"
            "orderbench_example_solver/solver.py:RandomRestartNearestNeighbour")
    cls = load_file_solver(spec)[1]
    return [cls(), cls(restarts=1)]


@parametrize_with_checks(_example_solvers())
def test_example_with_parametrize_with_checks(solver, check):
    """parametrize_with_checks gives one pytest test per (solver, check), as documented."""
    check(solver)
