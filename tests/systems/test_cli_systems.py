"""CLI: gather, avoid, unicycle and paper, their --json output, figures and bad input."""

from __future__ import annotations

import itertools
import json
import math

import pytest

from orderbench.cli import main
from orderbench.generate import generate
from orderbench.instance import Instance
from orderbench.instance_io import write_instance


@pytest.fixture()
def paper_file(tmp_path):
    return str(write_instance(generate("paper", 4, 0), tmp_path / "paper.json"))


def _run_json(capsys, argv):
    status = main(argv)
    out = capsys.readouterr().out
    return status, json.loads(out)


def test_gather_json(capsys, paper_file):
    """gather --json prints u, radii and the ratio as one JSON object."""
    status, doc = _run_json(capsys, ["gather", paper_file, "--json"])
    assert status == 0
    assert doc["status"] == "optimal" and len(doc["u"]) == 2
    assert doc["radius"] <= doc["radius_at_zero"]
    assert doc["ratio"] == pytest.approx(doc["radius"] / doc["radius_at_zero"])


def test_gather_methods_agree_and_figure(capsys, paper_file, tmp_path):
    """Both methods print the same radius; -o writes the figure."""
    fig = tmp_path / "g.png"
    _, a = _run_json(capsys, ["gather", paper_file, "--json", "-o", str(fig)])
    _, b = _run_json(capsys, ["gather", paper_file, "--json", "--method", "cutting-plane"])
    assert a["radius"] == pytest.approx(b["radius"], rel=1e-6)
    assert fig.stat().st_size > 1000


def test_gather_text(capsys, paper_file):
    """The human output names r, r0 and r / r0."""
    assert main(["gather", paper_file]) == 0
    out = capsys.readouterr().out
    assert "r / r0" in out and "input u" in out


def test_avoid_json_and_figure(capsys, paper_file, tmp_path):
    """avoid --json: status found, exact length, and the path as a list of points."""
    fig = tmp_path / "a.svg"
    status, doc = _run_json(capsys, ["avoid", paper_file, "--radius", "0.02", "--start", "0", "0",
                                     "--goal", "-0.12", "-0.25", "--json", "-o", str(fig)])
    assert status == 0 and doc["status"] == "found"
    path = doc["path"]
    assert path[0] == [0.0, 0.0] and path[-1] == pytest.approx([-0.12, -0.25])
    walked = sum(math.dist(p, q) for p, q in itertools.pairwise(path))
    assert walked <= doc["length"] * (1 + 1e-9)
    assert walked == pytest.approx(doc["length"], rel=1e-3)
    assert doc["min_distance"] >= 2 * 0.02 * (1 - 1e-7)
    assert len(doc["discs"]) == 6
    assert fig.read_text().startswith("<?xml")


def test_avoid_reports_collision_with_status_1(capsys, paper_file):
    """A start in collision: status and reason, exit status 1."""
    status, doc = _run_json(capsys, ["avoid", paper_file, "--radius", "0.2", "--start", "0", "0",
                                     "--goal", "1", "1", "--json"])
    assert status == 1
    assert doc["status"] == "start-in-collision" and doc["path"] == []
    assert "collision" in doc["reason"]


def test_unicycle_json(capsys, paper_file):
    """unicycle --json: order, legs, length >= the straight-line length, meeting error."""
    status, doc = _run_json(capsys, ["unicycle", paper_file, "--turning-radius", "0.05",
                                     "--json"])
    # Optimal in the shortest-leg model only: three legs, so for the unicycle problem the
    # tour is a verified input without proof of optimality.
    assert status == 0 and doc["exact"] and doc["model"] == "shortest-leg"
    assert doc["status"] == "feasible"
    assert sorted(doc["order"]) == [1, 2, 3]
    assert doc["length"] >= doc["euclidean_length"] - 1e-12
    assert doc["meeting_error"] < 1e-6
    assert doc["path"][0] == [0.0, 0.0]
    assert doc["length"] == pytest.approx(sum(leg["length"] for leg in doc["legs"]))


def test_unicycle_text_and_figure(capsys, paper_file, tmp_path):
    """unicycle -o writes the figure; text output names the order."""
    fig = tmp_path / "u.png"
    assert main(["unicycle", paper_file, "--turning-radius", "0.05", "--method", "heuristic",
                 "-o", str(fig)]) == 0
    assert "order: 0->" in capsys.readouterr().out
    assert fig.stat().st_size > 1000


@pytest.mark.parametrize("argv,needle", [
    (["avoid", "{f}", "--radius", "0", "--start", "0", "0", "--goal", "1", "1"], "--radius"),
    (["avoid", "{f}", "--radius", "nan", "--start", "0", "0", "--goal", "1", "1"], "--radius"),
    (["avoid", "{f}", "--radius", "0.1", "--start", "inf", "0", "--goal", "1", "1"], "--start"),
    (["unicycle", "{f}", "--turning-radius", "-2"], "--turning-radius"),
    (["gather", "{f}", "-o", "fig.gif"], "unknown image type"),
    (["gather", "{missing}"], "no such file"),
    (["unicycle", "{parallel}", "--turning-radius", "0.1"], "never meet"),
])
def test_bad_input_is_one_line_exit_2(capsys, tmp_path, paper_file, argv, needle):
    """Bad input: exit status 2 and one error line naming the problem, no traceback."""
    parallel = str(write_instance(Instance.from_arrays([[0, 0], [1, 0]], [0.3, 0.3]),
                                  tmp_path / "parallel.json"))
    args = [a.format(f=paper_file, missing=str(tmp_path / "nope.json"), parallel=parallel)
            for a in argv]
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("orderbench: error:") and needle in err[0]


def test_bad_instance_file_names_the_field(capsys, tmp_path):
    """An invalid instance file is reported with file and field."""
    bad = tmp_path / "bad.json"
    bad.write_text('{"positions": [[0, 0]], "orientations": "x"}')
    assert main(["gather", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "orientations" in err and "bad.json" in err


def test_paper_writes_seven_figures(capsys, tmp_path):
    """orderbench paper -o DIR writes Figs. 1-7."""
    out = tmp_path / "figs"
    assert main(["paper", "-o", str(out)]) == 0
    files = sorted(p.name for p in out.iterdir())
    assert len(files) == 7 and all(f.endswith(".png") for f in files)
    assert files[0].startswith("fig1") and files[-1].startswith("fig7")
    assert all((out / f).stat().st_size > 5000 for f in files)
    assert capsys.readouterr().out.count("wrote") == 7


def test_paper_refuses_a_file_as_directory(capsys, tmp_path):
    """-o pointing at an existing file is a one-line error."""
    f = tmp_path / "file"
    f.write_text("x")
    assert main(["paper", "-o", str(f)]) == 2
    assert "not a directory" in capsys.readouterr().err
