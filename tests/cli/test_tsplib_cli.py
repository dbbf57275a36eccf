"""``orderbench tsplib`` and ``orderbench solve`` with problem A solvers, through cli.main."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from orderbench.cli import main
from orderbench.generate import generate
from orderbench.instance_io import write_instance

REPO_ROOT = Path(__file__).resolve().parents[2]
TSPLIB_DIR = REPO_ROOT / "instances" / "tsplib"

SQUARE = ("NAME : square\nTYPE : TSP\nDIMENSION : 4\nEDGE_WEIGHT_TYPE : EUC_2D\n"
          "NODE_COORD_SECTION\n1 0 0\n2 10 0\n3 10 10\n4 0 10\nEOF\n")


@pytest.fixture
def square(tmp_path):
    p = tmp_path / "square.tsp"
    p.write_text(SQUARE)
    return p


def test_tsplib_json_reports_the_published_optimum_and_zero_gap(capsys):
    """milp on eil51: optimal, length 426 = optimum from the shipped optima.csv, gap 0."""
    assert main(["tsplib", str(TSPLIB_DIR / "eil51.tsp"), "--solver", "milp", "--json"]) == 0
    rec = json.loads(capsys.readouterr().out)
    assert rec["status"] == "optimal" and rec["length"] == 426 == rec["optimum"]
    assert rec["gap"] == 0.0 and sorted(rec["tour"]) == list(range(51))


def test_tsplib_human_summary(capsys):
    """Without --json: one line with length, optimum and gap."""
    assert main(["tsplib", str(TSPLIB_DIR / "berlin52.tsp"), "--solver", "local-search",
                 "--time-limit", "1"]) == 0
    out = capsys.readouterr().out
    assert "berlin52" in out and "optimum 7542" in out and "gap" in out


def test_tsplib_without_optima_table_says_unknown(square, capsys):
    """A file with no optima.csv beside it: the optimum is unknown, the length still printed."""
    assert main(["tsplib", str(square), "--solver", "held-karp"]) == 0
    out = capsys.readouterr().out
    assert "length 40" in out and "optimum unknown" in out


def test_tsplib_optima_option(square, tmp_path, capsys):
    """--optima points to another table; the gap is computed against it."""
    table = tmp_path / "mine.csv"
    table.write_text("name,optimal_tour_length\nsquare,40\n")
    assert main(["tsplib", str(square), "--solver", "greedy", "--optima", str(table),
                 "--json"]) == 0
    rec = json.loads(capsys.readouterr().out)
    assert rec["optimum"] == 40 and rec["gap"] == 0.0


@pytest.mark.parametrize("args, words", [
    (["missing.tsp", "--solver", "milp"], "cannot read"),
    (["{square}", "--solver", "no-such-solver"], "no solver named"),
    (["{square}", "--solver", "milp", "--time-limit", "0"], "--time-limit"),
    (["{square}", "--solver", "milp", "--option", "backend=gurobi"], "backend"),
    (["{square}", "--solver", "milp", "--option", "colour=1"], "has no option 'colour'"),
    (["{square}", "--solver", "greedy", "--optima", "nope.csv"], "nope.csv"),
])
def test_tsplib_bad_input_is_one_line_and_nonzero(square, capsys, args, words):
    """Bad files, solvers and options: a one-line error, exit status 2, no traceback."""
    args = [a.replace("{square}", str(square)) for a in args]
    try:
        status = main(["tsplib", *args])
    except ValueError as exc:  # an option error raised by the solver itself
        pytest.fail(f"uncaught {exc!r}")
    err = capsys.readouterr().err
    assert status == 2
    assert words in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_solve_command_with_a_problem_a_solver(tmp_path, capsys):
    """orderbench solve --problem no-propagation --solver milp --json prints docs/spec.md §5."""
    path = tmp_path / "i.json"
    write_instance(generate("uniform", 12, 3), path)
    assert main(["solve", str(path), "--problem", "no-propagation", "--solver", "milp",
                 "--json"]) == 0
    rec = json.loads(capsys.readouterr().out)
    assert rec["status"] == "optimal" and rec["solver"] == "milp"
    assert rec["bound"] <= rec["cost"] and len(rec["meetings"]) == 11


def test_tsplib_warms_the_solver_up_on_a_tiny_matrix_first(square, monkeypatch, capsys):
    """The first solve_matrix call is the untimed warm-up; --no-warmup leaves it out."""
    from orderbench.solvers.no_propagation.local_search import LocalSearchSolver

    sizes = []
    real = LocalSearchSolver.solve_matrix

    def spy(self, dist, start, **kwargs):
        sizes.append((len(dist), kwargs["time_limit_s"]))
        return real(self, dist, start, **kwargs)

    monkeypatch.setattr(LocalSearchSolver, "solve_matrix", spy)
    big = TSPLIB_DIR / "eil51.tsp"
    assert main(["tsplib", str(big), "--solver", "local-search", "--time-limit", "0.5"]) == 0
    assert sizes == [(5, 1.0), (51, 0.5)]
    sizes.clear()
    assert main(["tsplib", str(square), "--solver", "local-search", "--time-limit", "0.5",
                 "--no-warmup"]) == 0
    assert sizes == [(4, 0.5)]


def test_tsplib_branch_and_cut_reports_root_bound_nodes_and_cuts(capsys):
    """branch-and-cut on eil51: optimal, and a second line with the root node's bound, its
    gap to the published optimum, the HiGHS loop's bound below it, nodes, and cuts of
    every family."""
    assert main(["tsplib", str(TSPLIB_DIR / "eil51.tsp"), "--solver", "branch-and-cut"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert "optimal" in lines[0] and "length 426" in lines[0]
    assert "root bound" in lines[1] and "nodes" in lines[1] and "root_subtour" in lines[1]
    assert "root_comb" in lines[1] and "tree_comb" in lines[1]
    root = float(lines[1].split("root bound ")[1].split()[0])
    gap = float(lines[1].split("root gap ")[1].split()[0])
    assert gap == pytest.approx(100 * (426 - root) / 426, abs=1e-3)
    root_lp = float(lines[1].split("root LP bound ")[1].split()[0])  # the HiGHS loop's
    assert root_lp <= root <= 426


def test_tsplib_json_carries_the_solver_stats(capsys):
    """--json has the solver's stats (root bound, nodes, cuts by family for branch-and-cut)."""
    assert main(["tsplib", str(TSPLIB_DIR / "eil51.tsp"), "--solver", "branch-and-cut",
                 "--json"]) == 0
    rec = json.loads(capsys.readouterr().out)
    assert rec["status"] == "optimal" and rec["length"] == 426
    assert rec["stats"]["root_bound"] <= 426 and "tree_subtour_cuts" in rec["stats"]
    assert "root_comb_cuts" in rec["stats"] and "tree_comb_cuts" in rec["stats"]
