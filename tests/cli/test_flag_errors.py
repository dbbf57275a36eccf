"""`orderbench run` says the flag the user typed where the library names its parameter."""

from __future__ import annotations

from pathlib import Path

import pytest

from orderbench.cli import main
from orderbench.cli.benchmark import RUN_FLAGS
from orderbench.errors import ParameterError
from orderbench.generate import generate
from orderbench.instance_io import write_instance


@pytest.fixture
def instance_file(tmp_path: Path) -> Path:
    return write_instance(generate("uniform", 4, seed=0), tmp_path / "u4.json")


@pytest.mark.parametrize(("extra", "expected", "parameter"), [
    (["--executor", "dask"], "--scheduler is needed with the Dask executor", "scheduler"),
    (["--option", "nosuch:x=1"], "--option nosuch: no solver of this run", "options"),
    (["--option", "greedy:colour=1"], "--option greedy:colour: solver 'greedy' has no option "
     "'colour'", "options"),
    (["--option", "novalue"], "--option must be SOLVER:KEY=VALUE", "items"),
    (["--seeds", "0"], "--seeds must be at least 1, got 0", "seeds"),
    (["--time-limit", "inf"], "--time-limit must be a positive number of seconds", "time_limit_s"),
    (["--instances", "/nonexistent/*.json"], "--instances /nonexistent/*.json: no instance files",
     "patterns"),
])
def test_run_errors_name_the_flag_not_the_parameter(extra, expected, parameter, instance_file,
                                                     tmp_path, capsys):
    """One error line with the flag's name; the library's parameter name does not show."""
    argv = ["run", "--instances", str(instance_file), "--solvers", "greedy", "--problem",
            "no-propagation", "--results", str(tmp_path / "r"), "--no-progress", *extra]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"orderbench: error: {expected}"), err
    assert f"{parameter} " not in err[0].replace(RUN_FLAGS[parameter], "")


def test_parameter_errors_name_the_parameter_and_rephrase_with_a_flag():
    """str() names the library parameter (an item quoted); phrased() swaps in another name."""
    plain = ParameterError("workers", "must be at least 1, got 0")
    assert str(plain) == "workers must be at least 1, got 0"
    assert plain.phrased("--workers") == "--workers must be at least 1, got 0"
    item = ParameterError("options", "no solver of this run is called 'x'", item="x")
    assert str(item) == "options 'x': no solver of this run is called 'x'"
    assert item.phrased("--option") == "--option x: no solver of this run is called 'x'"
    assert isinstance(plain, ValueError) and plain.parameter == "workers"
