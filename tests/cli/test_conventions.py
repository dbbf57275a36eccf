"""The command line's shared conventions: solver options you can discover and that are read
by their type, the same flags everywhere, "did you mean", the sub-command's usage on stray
arguments, A/B for the problems, messages on stderr, and the JIT warm-up of ``solve``."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from orderbench.cli import main
from orderbench.errors import ParameterError
from orderbench.generate import generate
from orderbench.instance_io import write_instance
from orderbench.solver_options import coerce_options, coerce_value, describe_options


@pytest.fixture
def instance_file(tmp_path: Path) -> Path:
    return write_instance(generate("uniform", 5, seed=0), tmp_path / "u5.json")


class Documented:
    """A solver-like class with a numpydoc Parameters section.

    Parameters
    ----------
    rounds : int
        How many rounds to run. More is slower.
    rate, decay : float
        Shared description of two options.
    prune : bool
        Prune with bounds.
    backend : str, optional
        Which backend; e.g. "x" or "y".
    """

    def __init__(self, rounds: int = 3, rate: float = 0.5, decay: float = 0.1,
                 prune: bool = True, backend: str | None = None, limit=7) -> None:
        self.rounds, self.rate, self.decay, self.prune, self.backend, self.limit = (
            rounds, rate, decay, prune, backend, limit)


def test_describe_options_reads_signature_and_docstring():
    infos = {o.name: o for o in describe_options(Documented)}
    assert list(infos) == ["rounds", "rate", "decay", "prune", "backend", "limit"]
    assert (infos["rounds"].type_text, infos["rounds"].default_text,
            infos["rounds"].description) == ("int", "3", "How many rounds to run.")
    assert infos["decay"].description == "Shared description of two options."
    assert infos["backend"].description == 'Which backend; e.g. "x" or "y".'
    assert (infos["backend"].type_text, infos["backend"].default_text) == ("str | None", "null")
    # Unannotated: the default's type is what values are read as.
    assert (infos["limit"].type_text, infos["limit"].annotation) == ("-", int)


@pytest.mark.parametrize(("key", "value", "expected"), [
    ("prune", "False", False), ("prune", "true", True), ("prune", False, False),
    ("rounds", 20, 20), ("rate", 1, 1.0), ("backend", "none", None), ("backend", "highs", "highs"),
    ("limit", 9, 9),
])
def test_values_are_read_as_the_parameters_type(key, value, expected):
    out = coerce_options(Documented, {key: value}, solver="doc")
    assert out[key] == expected and type(out[key]) is type(expected)


@pytest.mark.parametrize(("items", "words"), [
    ({"rounds": "many"}, "option 'rounds' of solver 'doc' must be int, got 'many'"),
    ({"prune": "maybe"}, "must be bool"),
    ({"rate": True}, "must be float"),
    ({"round": 3}, "has no option 'round'; did you mean 'rounds'?"),
])
def test_wrong_type_or_key_names_the_option(items, words):
    with pytest.raises(ParameterError, match=words.replace("?", r"\?").replace("(", r"\(")) as err:
        coerce_options(Documented, items, solver="doc")
    assert err.value.item == f"doc:{next(iter(items))}"


def test_coerce_value_passes_unchecked_generics_through():
    assert coerce_value(list[int], [1, 2]) == [1, 2]


def test_solvers_name_lists_each_option(capsys):
    assert main(["solvers", "local-search"]) == 0
    out = capsys.readouterr().out
    line = next(line for line in out.splitlines() if line.strip().startswith("max_kicks"))
    assert "int | None" in line and "null" in line and "Stop after this many kicks" in line
    assert "local-search (propagation)" in out and "local-search (no-propagation)" in out
    assert main(["solvers", "exact-dp", "--json"]) == 0
    (described,) = json.loads(capsys.readouterr().out)
    prune = next(o for o in described["options"] if o["name"] == "prune")
    assert (prune["type"], prune["default"]) == ("bool", "true")
    assert described["max_n"] == 20 and described["version"] == "1"


def test_solvers_listing_shows_max_n_anytime_and_seeded(capsys):
    assert main(["solvers"]) == 0
    out = capsys.readouterr().out
    header, _, *rows = out.splitlines()
    assert {"anytime", "seeded", "max_n", "needs"} <= set(header.split())
    held_karp = next(r for r in rows if r.startswith("held-karp"))
    assert " 16 " in held_karp
    # pulp, highspy and ortools are orderbench's own dependencies: no built-in "needs" more.
    at = header.index("needs")
    # Only truly optional packages are listed (elkai for lkh), never orderbench's own.
    needs = {r[at:at + 10].strip() for r in rows if r.strip()}
    assert all(v == "-" or v.startswith("elkai") for v in needs), needs


def test_solve_option_false_is_a_boolean(instance_file, capsys):
    """`prune=False` reaches the solver as False (the string 'False' is truthy)."""
    assert main(["solve", str(instance_file), "--problem", "B", "--solver", "exact-dp",
                 "--option", "prune=False", "--json", "--no-warmup"]) == 0
    record = json.loads(capsys.readouterr().out)
    assert record["options"]["prune"] is False
    assert record["stats"]["states_pruned"] == 0


@pytest.mark.parametrize(("option", "words"), [
    ("prune=maybe", "--option exact-dp:prune: option 'prune' of solver 'exact-dp' must be bool"),
    ("prun=0", "has no option 'prun'; did you mean 'prune'?"),
])
def test_solve_bad_option_exits_2_naming_it(instance_file, capsys, option, words):
    assert main(["solve", str(instance_file), "--problem", "propagation", "--solver",
                 "exact-dp", "--option", option]) == 2
    err = capsys.readouterr().err
    assert words in err and len(err.strip().splitlines()) == 1


def test_run_option_of_the_wrong_type_exits_2(instance_file, tmp_path, capsys):
    assert main(["run", "--instances", str(instance_file), "--solver", "local-search",
                 "--option", "local-search:neighbours=lots", "--results", str(tmp_path / "r"),
                 "--no-progress"]) == 2
    assert "--option local-search:neighbours:" in capsys.readouterr().err


def test_solve_warms_up_outside_the_timed_solve(instance_file, monkeypatch, capsys):
    """The first calls to solve are the untimed warm-ups (n = 5 and 40, 0.3 s each); the
    timed solve comes last; --no-warmup skips them."""
    import sys

    solve_module = sys.modules["orderbench.solve"]  # the package exports the function too
    calls = []
    real = solve_module.solve

    def spy(instance, problem, solver, **kwargs):
        calls.append((instance.n, kwargs["time_limit_s"]))
        return real(instance, problem, solver, **kwargs)

    monkeypatch.setattr(solve_module, "solve", spy)
    assert main(["solve", str(instance_file), "--problem", "A", "--solver", "greedy",
                 "--time-limit", "3"]) == 0
    assert calls == [(5, 0.3), (40, 0.3), (5, 3.0)]
    calls.clear()
    assert main(["solve", str(instance_file), "--problem", "A", "--solver", "greedy",
                 "--no-warmup"]) == 0
    assert calls == [(5, 10.0)]  # the harness's default time limit, as for run


def test_solve_output_writes_the_result_json(instance_file, tmp_path, capsys):
    out = tmp_path / "res.json"
    assert main(["solve", str(instance_file), "--problem", "no-propagation", "--solver",
                 "greedy", "-o", str(out), "--no-warmup"]) == 0
    assert json.loads(out.read_text())["problem"] == "no-propagation"


def test_solve_on_a_tsplib_file_points_to_the_tsplib_command(tmp_path, capsys):
    tsp = tmp_path / "x.tsp"
    tsp.write_text("NAME: x\n")
    assert main(["solve", str(tsp), "--problem", "A", "--solver", "milp"]) == 2
    assert f"orderbench tsplib {tsp} --solver milp" in capsys.readouterr().err


def test_problem_letters_and_did_you_mean(instance_file, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["solve", str(instance_file), "--problem", "C", "--solver", "greedy"])
    assert exc.value.code == 2
    assert "unknown problem 'C'" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["solve", str(instance_file), "--problem", "A", "--solver", "greedy",
              "--time-limt", "2"])
    err = capsys.readouterr().err
    assert "did you mean '--time-limit'?" in err
    assert err.startswith("usage: orderbench solve")  # the sub-command's usage, not the top's
    with pytest.raises(SystemExit):
        main(["reprot"])
    assert "did you mean 'report'?" in capsys.readouterr().err


def test_stray_argument_shows_the_subcommands_usage(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["report", "extra"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("usage: orderbench report") and "unrecognized arguments: extra" in err


def test_old_output_spellings_are_hidden_aliases(tmp_path, capsys):
    from orderbench.cli import build_parser

    parser = build_parser()
    for argv, value in ((["plot", "--out", "d"], "d"), (["export", "--out", "d"], "d"),
                        (["paper", "--output-dir", "d"], "d"),
                        (["plot-solution", "i.json", "r.json", "--out", "f.png"], "f.png")):
        assert parser.parse_args(argv).output == value
    assert main(["generate", "--family", "uniform", "--n", "4", "-o", str(tmp_path / "set")]) == 0
    assert (tmp_path / "set" / "uniform-n4-s0.json").is_file()
    help_text = parser.parse_args(["plot"])._subcommands["plot"].format_help()
    assert "-o DIR, --output DIR" in help_text and "--out " not in help_text


def test_ctrl_c_in_run_mentions_resume(monkeypatch, capsys):
    import orderbench.cli.benchmark as benchmark

    def interrupted(args):
        raise KeyboardInterrupt

    monkeypatch.setattr(benchmark, "_run", interrupted)
    assert main(["run", "--no-progress"]) == 130
    assert "--resume" in capsys.readouterr().err


def test_verify_a_solution_of_another_instance_says_so(tmp_path, capsys):
    small = write_instance(generate("uniform", 4, seed=0), tmp_path / "u4.json")
    large = write_instance(generate("uniform", 6, seed=1), tmp_path / "u6.json")
    result = tmp_path / "u4-result.json"
    assert main(["solve", str(small), "--problem", "A", "--solver", "greedy", "--no-warmup",
                 "-o", str(result)]) == 0
    capsys.readouterr()
    assert main(["verify", str(large), str(result)]) == 2
    err = capsys.readouterr().err
    assert "a solution of instance 'uniform-n4-s0' (4 agents), not of 'uniform-n6-s1'" in err
    assert "wrong-length" not in err
    assert main(["plot-solution", str(large), str(result), "-o", str(tmp_path / "x.png")]) == 2
    assert "a solution of instance 'uniform-n4-s0'" in capsys.readouterr().err
    assert not (tmp_path / "x.png").exists()


def test_run_into_a_store_with_another_set_says_how_to_keep_them_apart(tmp_path, capsys):
    one = write_instance(generate("uniform", 4, seed=0), tmp_path / "a" / "u4.json")
    two = write_instance(generate("uniform", 4, seed=1), tmp_path / "b" / "u4.json")
    common = ["--solver", "greedy", "--problem", "A", "--results", str(tmp_path / "r"),
              "--no-progress", "--no-warmup", "--workers", "1"]
    assert main(["run", "--instances", str(one), *common]) == 0
    assert "note:" not in capsys.readouterr().err
    assert main(["run", "--instances", str(two), *common]) == 0
    err = capsys.readouterr().err
    assert "also holds other instances (from run 1)" in err and "--run 2" in err


def test_a_resume_that_skips_whole_instances_is_not_called_another_set(tmp_path, capsys):
    """--resume on a superset: run 2 runs only the new instance's jobs, but run 1's instance
    is one of run 2's too, so the store holds no other set and no note is printed."""
    one = write_instance(generate("uniform", 4, seed=0), tmp_path / "set" / "a.json")
    write_instance(generate("uniform", 4, seed=1), tmp_path / "set" / "b.json")
    common = ["--solver", "greedy", "--problem", "A", "--results", str(tmp_path / "r"),
              "--no-progress", "--no-warmup", "--workers", "1", "--no-report"]
    assert main(["run", "--instances", str(one), *common]) == 0
    capsys.readouterr()
    assert main(["run", "--instances", str(tmp_path / "set"), "--resume", *common]) == 0
    captured = capsys.readouterr()
    assert "ran 1 jobs" in captured.out and "1 already stored" in captured.out
    assert "note:" not in captured.err


def test_documented_choices_are_enforced_and_shown(instance_file, capsys):
    """A numpydoc set type ({"cbc", "highs", "auto"}) lists the values an option takes."""
    infos = {o.name: o for o in describe_options(Documented)}
    assert infos["rounds"].choices == ()
    assert main(["solve", str(instance_file), "--problem", "A", "--solver", "milp",
                 "--option", "backend=gurobi"]) == 2
    assert ("option 'backend' of solver 'milp' must be one of \"auto\", \"cbc\", \"highs\", got "
            "'gurobi'") in capsys.readouterr().err
    assert main(["solvers", "milp", "--json"]) == 0
    described = {d["problems"][0]: d for d in json.loads(capsys.readouterr().out)}
    backend = next(o for o in described["no-propagation"]["options"] if o["name"] == "backend")
    assert backend["choices"] == ["auto", "cbc", "highs"]
    assert backend["type"] == '{"auto", "cbc", "highs"}'
