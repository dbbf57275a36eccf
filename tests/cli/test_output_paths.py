"""Output paths that cannot be written give one error line naming the path, never a traceback."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

from orderbench.cli import main
from orderbench.generate import generate
from orderbench.instance_io import write_instance

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "report"))
from report_helpers import write_store


@pytest.fixture
def blocker(tmp_path: Path) -> Path:
    """A plain file: every output path below it is impossible, even for root."""
    path = tmp_path / "a-file"
    path.write_text("not a directory\n")
    return path


@pytest.fixture
def instance_file(tmp_path: Path) -> Path:
    return write_instance(generate("uniform", 4, seed=0), tmp_path / "u4.json")


def _one_error_line(capsys, *names: str) -> str:
    err = capsys.readouterr().err
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("orderbench: error: "), err
    for name in names:
        assert name in lines[0], err
    return lines[0]


def test_plot_instance_into_a_file_path_is_one_line(instance_file, blocker, capsys):
    """plot-instance -o under a plain file: exit 2 and the blocking file named."""
    assert main(["plot-instance", str(instance_file), "-o", str(blocker / "x.png")]) == 2
    _one_error_line(capsys, str(blocker))
    assert blocker.read_text() == "not a directory\n"  # nothing already there is lost


def test_plot_solution_into_a_file_path_is_one_line(instance_file, blocker, tmp_path, capsys):
    """plot-solution --out under a plain file: exit 2, one line."""
    result = tmp_path / "sol.json"
    result.write_text(json.dumps({"problem": "no-propagation",
                                  "meetings": [[0, 1], [0, 2], [0, 3]]}))
    assert main(["plot-solution", str(instance_file), str(result),
                 "--out", str(blocker / "sol.png")]) == 2
    _one_error_line(capsys, str(blocker))


def test_plot_and_export_into_a_file_path_are_one_line(tmp_path, blocker, capsys):
    """plot --out and export --out under a plain file: exit 2, one line each."""
    results = write_store(tmp_path / "results")
    assert main(["plot", "--results", str(results), "--out", str(blocker / "plots")]) == 2
    _one_error_line(capsys, str(blocker))
    assert main(["export", "--results", str(results), "--out", str(blocker / "out")]) == 2
    _one_error_line(capsys, str(blocker))


@pytest.mark.parametrize("command", ["plot-instance", "plot-solution", "gather"])
def test_every_figure_command_rejects_an_unknown_image_type(command, instance_file, tmp_path, capsys):
    """plot-instance, plot-solution and gather take -o and the same image types (.jpg refused)."""
    out = tmp_path / "figure.jpg"
    result = tmp_path / "sol.json"
    result.write_text(json.dumps({"problem": "no-propagation",
                                  "meetings": [[0, 1], [0, 2], [0, 3]]}))
    argv = {"plot-instance": ["plot-instance", str(instance_file), "-o", str(out)],
            "plot-solution": ["plot-solution", str(instance_file), str(result), "-o", str(out)],
            "gather": ["gather", str(instance_file), "-o", str(out)]}[command]
    assert main(argv) == 2
    assert "unknown image type" in _one_error_line(capsys, str(out))
    assert not out.exists()
