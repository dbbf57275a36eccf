"""Bad input found by the user-side audit: each case is one error line and exit status 2
(never a traceback, a hang or a silent no-op), and nothing is started or written first."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from orderbench.cli import main
from orderbench.generate import generate
from orderbench.instance_io import write_instance


@pytest.fixture
def instance_file(tmp_path: Path) -> Path:
    return write_instance(generate("uniform", 5, seed=0), tmp_path / "u5.json")


def _status(argv: list[str]) -> int:
    """main's exit status, argparse's own usage errors (SystemExit) included."""
    try:
        return main(argv)
    except SystemExit as exc:
        return int(exc.code)


def _error_line(capsys) -> str:
    err = capsys.readouterr().err
    assert "Traceback" not in err
    lines = [line for line in err.strip().splitlines() if not line.startswith(("usage:", " "))]
    assert len(lines) == 1 and ": error: " in lines[0], err
    return lines[0]


# --- run ----------------------------------------------------------------------------------

def test_run_refuses_a_huge_worker_count_before_starting(instance_file, tmp_path, capsys):
    """--workers 100000 used to start 100,000 interpreters (the machine's load went to 86)."""
    results = tmp_path / "r"
    assert main(["run", "--instances", str(instance_file), "--solvers", "greedy",
                 "--results", str(results), "--no-progress", "--workers", "100000"]) == 2
    assert "--workers must be an integer in [1, 1024]" in _error_line(capsys)
    assert not (results / "orderbench.sqlite").exists()


def test_more_workers_than_jobs_starts_one_process_per_job(monkeypatch):
    """prestart keeps to the jobs it is told of: 1000 workers for 2 jobs spawn 2."""
    from orderbench.harness.local import LocalExecutor

    spawned = []
    executor = LocalExecutor(1000)
    monkeypatch.setattr(executor, "_spawn", lambda: spawned.append(1) or executor._pool.append(1))
    executor.prestart(2)
    assert len(spawned) == 2
    executor._pool.clear()
    executor.prestart()  # without a job count: every worker, as before
    assert len(spawned) == 2 + 1000
    executor._pool.clear()


# --- instances ----------------------------------------------------------------------------

@pytest.mark.parametrize("argv, words", [
    (["--suite", "quick", "--family", "unifrom"], "invalid choice: 'unifrom'"),
    (["--suite", "quick", "--n", "200..50"], "--n: the range '200..50' is empty"),
    (["--suite", "quick", "--n", ""], "--n: '' is not a size"),
    (["--n", "50..200"], "--n select(s) instances of a suite: give --suite NAME"),
    (["--family", "ring", "--files"], "--family, --files select(s) instances of a suite"),
    (["--suite", "quick", "--problem", "A"], "--problem only says whose reference --status"),
])
def test_instances_selections_that_select_nothing_are_errors(argv, words, capsys):
    """An unknown family, an empty or blank range, filters without a suite and --problem
    without --status used to list everything (or nothing) without a word."""
    assert _status(["instances", *argv]) == 2
    assert words in _error_line(capsys)


def test_instances_json_without_a_suite_lists_the_suites(capsys):
    """--json without --suite: the suites with their tiers, as JSON (it printed text)."""
    assert main(["instances", "--json"]) == 0
    suites = {s["name"]: s for s in json.loads(capsys.readouterr().out)}
    assert {"quick", "small", "main", "standard", "large"} <= set(suites)
    assert [t["time_limit_s"] for t in suites["main"]["tiers"]] == [5.0, 10.0, 10.0]


def test_the_suite_listing_shows_what_a_suite_keeps(capsys):
    """main keeps five sizes, seed 0 and four families; the listing showed only its tiers
    (n 1..30, 100..200, 500..500), which read as every size in them."""
    assert main(["instances"]) == 0
    out = capsys.readouterr().out
    main_lines = out.split("\nmain ", 1)[1].split("\nstandard ", 1)[0]
    assert "n = 10, 20, 30, 100, 500; seeds 0; families uniform, clustered, near-parallel, ring" \
        in main_lines


# --- reference ----------------------------------------------------------------------------

@pytest.mark.parametrize("argv, words", [
    (["--time-limit", "1e300"], "--time-limit must be a positive number of seconds in (0, 604800]"),
    (["--heuristic", "local-search:seeds=100000000000"], "at most seeds=10000"),
    (["--heuristic", "local-search:time=1e300"], "at most seeds=10000 and time=604800"),
])
def test_reference_refuses_runs_that_would_never_end(argv, words, instance_file, capsys):
    """A limit of 1e300 s or 1e11 seeds per heuristic is a typo, refused before any solve."""
    before = instance_file.read_bytes()
    assert main(["reference", str(instance_file), "--problem", "B", *argv]) == 2
    assert words in _error_line(capsys)
    assert instance_file.read_bytes() == before


def test_reference_check_says_when_nothing_is_stored(instance_file, tmp_path, capsys):
    """--check on a file without references printed nothing at all (and exited 0); an entry
    under an unknown problem name is shown as wrong whatever --problem asks."""
    assert main(["reference", "--check", str(instance_file)]) == 0
    out = capsys.readouterr().out.splitlines()
    assert len(out) == 2 and all(" none " in line and "no reference stored" in line for line in out)
    doc = json.loads(instance_file.read_text())
    doc["reference"] = {"no-such-problem": {"status": "optimal", "value": 1.0}}
    odd = tmp_path / "odd.json"
    odd.write_text(json.dumps(doc))
    assert main(["reference", "--check", str(odd), "--problem", "A"]) == 1
    out = capsys.readouterr().out
    assert "no-such-problem" in out and " wrong " in out


def test_a_reference_bug_is_reported_on_stderr(tmp_path, capsys):
    """The BUG line of `reference` (exit 3) is a message: stderr, as `report` prints its own."""
    doc = {"positions": [[0, 0], [1, 0], [0, 1]], "orientations": [0.0, 1.0, 2.0],
           # A best-known value below the optimum: the exact solver's bound exceeds it.
           "reference": {"no-propagation": {"status": "best-known", "value": 0.5,
                                            "meetings": [[0, 1], [0, 2]]}}}
    path = tmp_path / "a.json"
    path.write_text(json.dumps(doc))
    before = path.read_bytes()
    assert main(["reference", str(path), "--problem", "A", "--time-limit", "5"]) == 3
    captured = capsys.readouterr()
    assert "BUG" not in captured.out and "orderbench: BUG: " in captured.err
    assert path.read_bytes() == before


def test_write_manifest_with_a_malformed_provenance_is_one_line(tmp_path, capsys):
    """A hand-edited found_by.time_limit_s that is not a number was a traceback when the
    manifest formatted it (ValueError: Unknown format code 'g')."""
    doc = {"positions": [[0, 0], [1, 0], [0, 1]], "orientations": [0.0, 1.0, 2.0],
           "reference": {"no-propagation": {"status": "best-known", "value": 2.0,
                                            "meetings": [[0, 1], [0, 2]],
                                            "found_by": {"solver": "mine", "time_limit_s": "x"}}}}
    (tmp_path / "a.json").write_text(json.dumps(doc))
    assert main(["instances", "--write-manifest", str(tmp_path)]) == 2
    assert "reference.no-propagation.found_by.time_limit_s: must be a positive number" in \
        _error_line(capsys)
    assert not (tmp_path / "manifest.csv").exists()


# --- calibrate ----------------------------------------------------------------------------

def test_calibrate_refuses_endless_repeats_and_a_directory_before_measuring(tmp_path, capsys,
                                                                            monkeypatch):
    """--repeats 10**9 ran for years; -o DIR failed only after the workload, naming the
    temporary file."""
    from orderbench import calibration

    monkeypatch.setattr(calibration, "calibrate", lambda **kw: pytest.fail("measured"))
    assert main(["calibrate", "--repeats", "1000000000", "-o", str(tmp_path / "c.json")]) == 2
    assert "--repeats must be an integer in [1, 1000]" in _error_line(capsys)
    assert main(["calibrate", "-o", str(tmp_path)]) == 2
    assert _error_line(capsys) == f"orderbench: error: {tmp_path}: is a directory; -o names " \
                                  "the file to store the calibration in"


def test_an_atomic_write_onto_a_directory_names_the_directory(tmp_path):
    """Not the temporary file it would have been renamed from."""
    from orderbench.instance_io import atomic_write_text

    with pytest.raises(IsADirectoryError) as caught:
        atomic_write_text(tmp_path, "x")
    assert caught.value.filename == str(tmp_path) and caught.value.filename2 is None
    assert not list(tmp_path.iterdir())


# --- tsplib -------------------------------------------------------------------------------

TSPLIB = Path(__file__).resolve().parents[2] / "instances" / "tsplib" / "berlin52.tsp"


@pytest.mark.parametrize("argv, flag", [
    (["--seed", "-1"], "--seed"),
    (["--seed", str(2**70)], "--seed"),
    (["--time-limit", "1e300"], "--time-limit"),
])
def test_tsplib_checks_seed_and_limit_as_solve_does(argv, flag, capsys):
    """A negative or 71-bit seed was accepted, a 1e300 s limit handed to the solver."""
    assert main(["tsplib", str(TSPLIB), "--solver", "greedy", "--no-warmup", *argv]) == 2
    assert flag in _error_line(capsys)


# --- check-solver -------------------------------------------------------------------------

def test_check_solver_names_an_unknown_option_as_solve_does(capsys):
    """It said "bad option (PropagationGreedy.__init__() got an unexpected keyword ...)"."""
    assert main(["check-solver", "greedy", "--problem", "B", "--quick", "--check", "protocol",
                 "--option", "nosuch=1"]) == 2
    line = _error_line(capsys)
    assert "--option greedy:nosuch: solver 'greedy' has no option 'nosuch'" in line
    assert "__init__" not in line


# --- generate -----------------------------------------------------------------------------

@pytest.mark.parametrize("option, words", [
    ('radius="x"', "ring: option radius must be a number, got 'x'"),
    ("radius=[1]", "ring: option radius must be a number, got [1]"),
    ("radius=1e308", "ring with radius=1e+308: positions"),
])
def test_generate_option_values_are_named(option, words, tmp_path, capsys):
    """A string option failed inside the family ("'>' not supported between 'str' and
    'int'"); an option that puts agents out of range did not say which option."""
    assert main(["generate", "--family", "ring", "--n", "5", "--option", option,
                 "-o", str(tmp_path / "r.json")]) == 2
    assert words in _error_line(capsys)
    assert not (tmp_path / "r.json").exists()


# --- unicycle -----------------------------------------------------------------------------

@pytest.mark.parametrize("radius, words", [
    ("1e300", "--turning-radius must be at most 1e+100"),
    ("1e20", "the simulated agents miss their meetings"),
    ("1e9", "the simulated agents miss their meetings"),
])
def test_unicycle_refuses_radii_float64_cannot_follow(radius, words, instance_file, capsys):
    """1e300 was "cannot convert float NaN to integer"; 1e20 printed a tour of length 0 whose
    agents missed their meetings by 4.6 on a unit-square instance."""
    assert main(["unicycle", str(instance_file), "--turning-radius", radius]) == 2
    assert words in _error_line(capsys)


def test_unicycle_keeps_large_but_sound_radii(instance_file, capsys):
    """A radius 10^6 times the instance's size still simulates to ~1e-6: accepted."""
    assert main(["unicycle", str(instance_file), "--turning-radius", "1e6", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["meeting_error"] < 1e-4 and doc["length"] > 1e6
