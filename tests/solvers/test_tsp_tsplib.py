"""TSPLIB: the reader, EUC_2D rounding, and the published optima reproduced."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from orderbench.solvers.tsp.local_search import iterated_local_search
from orderbench.solvers.tsp.milp import solve_tsp_milp
from orderbench.solvers.tsp.tours import is_permutation, tour_length
from orderbench.solvers.tsp.tsplib import TsplibFileError, euc_2d_matrix, read_optima, read_tsplib

REPO_ROOT = Path(__file__).resolve().parents[2]
TSPLIB_DIR = REPO_ROOT / "instances" / "tsplib"


#: The instances the tests prove on every run; the larger ones (200 to 1002 cities) are
#: measured by the benchmark scripts, where a proof may take minutes.
TESTED_MAX_CITIES = 130


def _optima() -> list[tuple[str, int]]:
    """(name, published optimum) of the shipped TSPLIB instances with at most 130 cities."""
    optima = read_optima(TSPLIB_DIR / "optima.csv")
    return sorted((k, v.length) for k, v in optima.items()
                  if int(re.sub(r"\D", "", k)) <= TESTED_MAX_CITIES)


def test_the_shipped_sample_is_complete():
    """Every instance of optima.csv is shipped, and the tested subset is the six small ones."""
    optima = read_optima(TSPLIB_DIR / "optima.csv")
    assert len(optima) == 12 and all((TSPLIB_DIR / f"{k}.tsp").is_file() for k in optima)
    assert [k for k, _ in _optima()] == sorted(
        ["eil51", "berlin52", "st70", "eil76", "kroA100", "ch130"])


def test_euc_2d_rounds_to_nearest_integer():
    """nint(sqrt(dx^2 + dy^2)) with halves rounded up: (0,0)-(3,4) = 5, (0,0)-(0.5,0) = 1."""
    d = euc_2d_matrix(np.array([[0.0, 0.0], [3.0, 4.0], [0.5, 0.0], [1.2, 1.2]]))
    assert d[0, 1] == 5.0 and d[0, 2] == 1.0 and d[0, 3] == 2.0  # sqrt(2.88) = 1.697
    assert np.array_equal(d, d.T)


def _write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "x.tsp"
    p.write_text(text)
    return p


def test_reader_parses_a_small_file(tmp_path):
    """Header fields, coordinates in node order, trailing EOF."""
    p = _write(tmp_path, "NAME : tiny\nTYPE : TSP\nDIMENSION : 3\nEDGE_WEIGHT_TYPE : EUC_2D\n"
               "NODE_COORD_SECTION\n2 3 4\n1 0 0\n3 0 1\nEOF\n")
    inst = read_tsplib(p)
    assert inst.name == "tiny" and inst.n == 3
    assert inst.coordinates.tolist() == [[0, 0], [3, 4], [0, 1]]
    assert inst.distance_matrix()[0, 1] == 5.0


@pytest.mark.parametrize("text, field", [
    ("NAME : a\nEDGE_WEIGHT_TYPE : EUC_2D\nNODE_COORD_SECTION\n1 0 0\nEOF\n", "DIMENSION"),
    ("DIMENSION : x\nEDGE_WEIGHT_TYPE : EUC_2D\n", "DIMENSION"),
    ("DIMENSION : 2\nEDGE_WEIGHT_TYPE : GEO\nNODE_COORD_SECTION\n1 0 0\n2 1 1\n", "EDGE_WEIGHT_TYPE"),
    ("DIMENSION : 3\nEDGE_WEIGHT_TYPE : EUC_2D\nNODE_COORD_SECTION\n1 0 0\n2 1 1\nEOF\n",
     "NODE_COORD_SECTION"),
    ("DIMENSION : 2\nEDGE_WEIGHT_TYPE : EUC_2D\nNODE_COORD_SECTION\n1 0 zero\n2 1 1\n",
     "NODE_COORD_SECTION"),
])
def test_reader_names_the_bad_field(tmp_path, text, field):
    """Each malformed file gives one error naming the file and the field."""
    p = _write(tmp_path, text)
    with pytest.raises(TsplibFileError, match=f"x.tsp: field '{field}'"):
        read_tsplib(p)


def test_reader_reports_a_missing_file(tmp_path):
    """A missing file is a TsplibFileError naming it."""
    with pytest.raises(TsplibFileError, match="nope.tsp"):
        read_tsplib(tmp_path / "nope.tsp")


def test_read_optima_rejects_non_integer_lengths(tmp_path):
    """A length that is not an integer is reported with its column."""
    p = tmp_path / "optima.csv"
    p.write_text("name,optimal_tour_length\na,12.5\n")
    with pytest.raises(TsplibFileError, match="optimal_tour_length"):
        read_optima(p)


@pytest.mark.parametrize("text", ['{"eil51": 426}\n', "", "instance,length\neil51,426\n"])
def test_read_optima_rejects_a_file_without_the_columns(tmp_path, text):
    """A JSON file, an empty file or other columns is an error, not 'no optimum known'."""
    p = tmp_path / "optima.json"
    p.write_text(text)
    with pytest.raises(TsplibFileError, match="missing column"):
        read_optima(p)


@pytest.mark.parametrize("name, optimum", _optima())
def test_published_optimal_tour_has_the_published_length(name, optimum):
    """Our EUC_2D distances give each .opt.tour exactly its published length."""
    tour_file = TSPLIB_DIR / f"{name}.opt.tour"
    if not tour_file.is_file():
        pytest.skip(f"no {tour_file.name}")
    lines = tour_file.read_text().split("TOUR_SECTION")[1].split()
    tour = [int(v) - 1 for v in lines if v not in ("-1", "EOF")]
    d = read_tsplib(TSPLIB_DIR / f"{name}.tsp").distance_matrix()
    assert tour_length(d, tour) == optimum


@pytest.mark.parametrize("name, optimum", _optima())
def test_milp_reproduces_the_published_optimum(name, optimum):
    """The MILP proves each TSPLIB optimum exactly (integer length, proven)."""
    d = read_tsplib(TSPLIB_DIR / f"{name}.tsp").distance_matrix()
    res = solve_tsp_milp(d, None, time_limit_s=60, rng=np.random.default_rng(0))
    assert res.optimal and is_permutation(res.order, d.shape[0])
    assert res.length == optimum
    assert optimum - 1 < res.lower_bound <= optimum


@pytest.mark.parametrize("name, optimum", _optima())
def test_local_search_is_within_one_percent(name, optimum):
    """1.5 s of ILS gets within 1 % of each published optimum."""
    d = read_tsplib(TSPLIB_DIR / f"{name}.tsp").distance_matrix()
    res = iterated_local_search(d, None, time_limit_s=1.5, rng=np.random.default_rng(0))
    assert res.length <= 1.01 * optimum
