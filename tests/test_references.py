"""Reference values in instance files: proven optima, stored atomically, kept on regeneration."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from orderbench.brute_force import brute_force
from orderbench.cli import main
from orderbench.generate import generate
from orderbench.instance import Instance
from orderbench.instance_io import read_instance, write_instance
from orderbench.reference_values import BOUND_TOLERANCE_REL
from orderbench.references import CheckVerdict, check_reference_file, compute_reference, update_reference_file
from orderbench.verify import verify

QUICK = Path(__file__).resolve().parents[1] / "instances" / "quick"
STANDARD = QUICK.parent / "standard"


@pytest.mark.parametrize("problem", ["no-propagation", "propagation"])
@pytest.mark.parametrize("family", ["uniform", "near-parallel", "paper"])
def test_reference_is_the_brute_force_optimum(family, problem):
    """compute_reference proves the same optimum as exhaustive enumeration."""
    inst = generate(family, 4 if family == "paper" else 6, 3)
    out = compute_reference(inst, problem, time_limit_s=30)
    assert out.status == "optimal"
    truth = brute_force(inst, problem)
    assert out.block["value"] == pytest.approx(truth.cost, rel=1e-12)
    assert out.block["bound"] <= out.block["value"] * (1 + 1e-9)
    assert verify(inst, problem, out.block["meetings"]).cost == pytest.approx(out.block["value"], rel=1e-15)


def test_infeasible_instance_gets_an_infeasible_reference(tmp_path):
    """An agent parallel to agent 0 elsewhere: no-propagation is stored as infeasible."""
    inst = Instance.from_arrays([[0, 0], [1, 0], [0, 1]], [0.0, 0.0, 1.0], name="par")
    path = write_instance(inst, tmp_path / "par.json")
    outcomes = {o.problem: o for o in update_reference_file(path, ("no-propagation", "propagation"))}
    assert outcomes["no-propagation"].status == "infeasible"
    assert outcomes["propagation"].status == "optimal"
    ref = read_instance(path).reference
    assert ref["no-propagation"]["status"] == "infeasible"
    assert ref["propagation"]["value"] > 0


def test_update_keeps_proven_values_and_the_agents(tmp_path):
    """A second update solves nothing; the agents and content hash are unchanged."""
    inst = generate("ring", 6, 1)
    path = write_instance(inst, tmp_path / "ring.json")
    first = update_reference_file(path, ("no-propagation",))
    assert first[0].status == "optimal"
    again = update_reference_file(path, ("no-propagation",))
    assert again[0].status == "kept"
    assert read_instance(path).content_sha256() == inst.content_sha256()


def test_generate_leaves_a_file_with_references_unchanged(tmp_path, capsys):
    """Regenerating over a file that only gained reference values keeps the file."""
    out = tmp_path / "u.json"
    assert main(["generate", "--family", "uniform", "--n", "5", "--seed", "2", "-o", str(out)]) == 0
    assert main(["reference", str(out)]) == 0
    with_refs = out.read_bytes()
    assert b'"reference"' in with_refs
    assert main(["generate", "--family", "uniform", "--n", "5", "--seed", "2", "-o", str(out)]) == 0
    assert out.read_bytes() == with_refs
    assert "unchanged" in capsys.readouterr().out


def test_reference_cli_rejects_a_bad_file_before_any_work(tmp_path, capsys):
    """A bad file among good ones: exit 2, one line naming it, the good file untouched."""
    good = write_instance(generate("uniform", 5, 0), tmp_path / "good.json")
    before = good.read_bytes()
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    assert main(["reference", str(good), str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "bad.json" in err[0]
    assert good.read_bytes() == before


@pytest.mark.parametrize("path", sorted(QUICK.glob("*-n[45]-*.json")), ids=lambda p: p.stem)
def test_shipped_quick_references_match_brute_force(path):
    """The quick set's stored optima are the true optima (checked exhaustively for n <= 5)."""
    inst = read_instance(path)
    for problem in ("no-propagation", "propagation"):
        block = inst.reference[problem]
        truth = brute_force(inst, problem)
        assert block["value"] == pytest.approx(truth.cost, rel=1e-12)


def test_every_quick_instance_has_both_references():
    """The quick set (`orderbench run`'s default) carries proven values for both problems."""
    files = sorted(QUICK.glob("*.json"))
    assert len(files) >= 20
    for path in files:
        ref = json.loads(path.read_text())["reference"]
        for problem in ("no-propagation", "propagation"):
            assert ref[problem]["status"] == "optimal", (path.name, problem)
            # Proven: the bound is the value, to the library's rounding tolerance, from
            # both sides (a bound above the value would be a bug, one below no proof).
            value, bound = ref[problem]["value"], ref[problem]["bound"]
            assert abs(value - bound) <= BOUND_TOLERANCE_REL * max(1.0, abs(value)), (
                path.name, problem, value, bound)


def test_exact_solvers_come_from_the_tags_in_the_order_used_so_far():
    """Built-ins tagged exact, capped at their max_n, capped ones first: held-karp, then the
    uncapped milp and branch-and-cut in registry order; exact-bounded (cap 30), exact-dp
    (cap 20), then milp and branch-and-cut (both capped at 14, in registry order)."""
    from orderbench.references import ExactSolver, exact_solvers
    from orderbench.registry import find_solver_class

    for problem, names in (("no-propagation", ["held-karp", "milp", "branch-and-cut"]),
                           ("propagation", ["exact-bounded", "exact-dp", "milp", "branch-and-cut"])):
        found = exact_solvers(problem)
        assert [s.name for s in found] == names
        for s in found:
            cls = find_solver_class(s.name, problem)[1]
            assert cls.tags.exact and s == ExactSolver(s.name, cls.tags.max_n)


def test_exact_solvers_order_capped_first_larger_cap_first_uncapped_last(monkeypatch):
    """The order rule on made-up tags; heuristics and other problems' solvers are left out."""
    from orderbench import references
    from orderbench.registry import SolverEntry, SolverSource
    from orderbench.solver_api import SolverTags

    def solver(exact, max_n, problem="propagation"):
        return type("S", (), {"tags": SolverTags(problems={problem}, exact=exact, max_n=max_n)})

    classes = {"mip": solver(True, None), "small": solver(True, 8), "big": solver(True, 30),
               "heur": solver(False, None), "other": solver(True, 50, "no-propagation")}
    monkeypatch.setattr(references, "builtin_entries",
                        lambda: [SolverEntry(n, f"m:{n}", SolverSource.BUILT_IN) for n in classes])
    monkeypatch.setattr(references, "load_entry", lambda e: classes[e.name])
    assert [(s.name, s.max_n) for s in references.exact_solvers("propagation")] == [
        ("big", 30), ("small", 8), ("mip", None)]


def test_an_instance_above_every_cap_is_unproven_without_solving():
    """n above each exact solver's max_n: unproven, no solver run, no time spent."""
    from orderbench.references import ReferenceAction, exact_solvers

    n = max(s.max_n for s in exact_solvers("propagation")) + 1
    out = compute_reference(generate("uniform", n, 0), "propagation", time_limit_s=1)
    assert out.status is ReferenceAction.UNPROVEN
    assert (out.block, out.solver, out.runtime_s) == (None, None, 0.0)
    assert "no exact solver applies at this size" in out.message


def _best_known_file(tmp_path, family="uniform", seed=0, n=None):
    """An instance above every propagation exact solver's cap (so only heuristics apply),
    or of size n."""
    from orderbench.references import exact_solvers

    if n is None:
        n = max(s.max_n for s in exact_solvers("propagation")) + 1
    return write_instance(generate(family, n, seed), tmp_path / f"{family}-{n}-{seed}.json")


def test_heuristic_runs_store_a_verified_best_known_value_with_provenance(tmp_path):
    """Above the exact caps, --heuristic runs give a best-known entry: value, meetings, who/how."""
    from orderbench.references import HeuristicRun, ReferenceAction

    path = _best_known_file(tmp_path)
    runs = (HeuristicRun("greedy", 1, 5.0), HeuristicRun("local-search", 2, 1.0))
    (out,) = update_reference_file(path, ("propagation",), heuristics=runs)
    assert out.status is ReferenceAction.BEST_KNOWN
    block = read_instance(path).reference["propagation"]
    assert block["status"] == "best-known" and block["found_by"]["solver"] in ("greedy", "local-search")
    assert {"time_limit_s", "seed", "date", "orderbench"} <= set(block["found_by"])
    inst = read_instance(path)
    assert verify(inst, "propagation", block["meetings"]).cost == block["value"]


def test_best_known_is_replaced_only_by_a_strictly_lower_cost(tmp_path):
    """A weaker heuristic afterwards leaves the entry (and file bytes) unchanged."""
    from orderbench.references import HeuristicRun, ReferenceAction

    path = _best_known_file(tmp_path)
    update_reference_file(path, ("propagation",), heuristics=(HeuristicRun("local-search", 1, 1.0),))
    before = path.read_bytes()
    (out,) = update_reference_file(path, ("propagation",), heuristics=(HeuristicRun("greedy", 1, 5.0),))
    assert out.status is ReferenceAction.UNCHANGED and path.read_bytes() == before


def test_a_bound_above_a_verified_cost_is_a_bug_and_never_stored(tmp_path, capsys):
    """A solver claiming a bound above the best verified cost: exit 3, the file unchanged."""
    path = _best_known_file(tmp_path)
    assert main(["reference", str(path), "--problem", "propagation",
                 "--heuristic", "local-search:seeds=1,time=1"]) == 0
    before = path.read_bytes()
    block = read_instance(path).reference["propagation"]
    from orderbench.reference_values import Provenance, ReferenceConflict
    from orderbench.references import _Findings
    findings = _Findings(value=block["value"], bound=block["value"] * 1.5,
                         bound_by=Provenance("liar"))
    with pytest.raises(ReferenceConflict, match="liar proved a bound"):
        findings.candidate(None)
    assert path.read_bytes() == before


def test_check_reverifies_stored_values_and_flags_tampering(tmp_path, capsys):
    """--check: ok for honest entries, 'wrong' (exit 1) for a value that is not its meetings'
    cost, 'bug' (exit 3) for a bound above the value."""
    path = write_instance(generate("ring", 6, 2), tmp_path / "r.json")
    assert main(["reference", str(path)]) == 0
    capsys.readouterr()
    assert main(["reference", "--check", str(path)]) == 0
    assert capsys.readouterr().out.count(" ok ") == 2
    doc = json.loads(path.read_text())
    doc["reference"]["propagation"]["value"] *= 0.99  # bound too, so only the cost is wrong
    doc["reference"]["propagation"]["bound"] *= 0.99
    path.write_text(json.dumps(doc))
    assert main(["reference", "--check", str(path)]) == 1
    assert "is not the verified cost" in capsys.readouterr().out
    doc["reference"]["propagation"]["bound"] = doc["reference"]["propagation"]["value"] * 2
    path.write_text(json.dumps(doc))
    assert main(["reference", "--check", str(path)]) == 3


@pytest.mark.parametrize("spec, words", [("local-search:seeds=0", "seeds must be"),
                                         ("local-search:speed=3", "'speed=3' is not"),
                                         ("no-such-solver", "no solver named")])
def test_bad_heuristic_specs_are_one_line_errors(tmp_path, capsys, spec, words):
    """A malformed --heuristic or an unknown solver: exit 2 before any work."""
    path = _best_known_file(tmp_path, n=6)
    before = path.read_bytes()
    assert main(["reference", str(path), "--heuristic", spec]) == 2
    err = capsys.readouterr().err
    assert words in err and len(err.strip().splitlines()) == 1
    assert path.read_bytes() == before


def test_exact_restricts_the_exact_solvers_tried(tmp_path):
    """exact=('held-karp',) proves with held-karp alone; naming none that applies proves nothing."""
    import dataclasses

    from orderbench.generate import generate
    from orderbench.instance_io import read_instance, write_instance
    from orderbench.references import update_reference_file

    path = write_instance(dataclasses.replace(generate("uniform", 6, seed=0), name="u6"),
                          tmp_path / "u6.json")
    (out,) = update_reference_file(path, ("no-propagation",), time_limit_s=10, exact=("held-karp",))
    assert out.solver == "held-karp" and read_instance(path).reference["no-propagation"]["status"] == "optimal"
    other = write_instance(dataclasses.replace(generate("uniform", 6, seed=1), name="u6b"),
                           tmp_path / "u6b.json")
    (none,) = update_reference_file(other, ("no-propagation",), time_limit_s=10, exact=("no-such",))
    assert none.entry is None and "no-propagation" not in read_instance(other).reference


def _standard_files(max_n: int | None = None) -> list[Path]:
    from orderbench.library import load_manifest

    return [STANDARD / r.file for r in load_manifest(STANDARD) if max_n is None or r.n <= max_n]


@pytest.mark.parametrize("path", _standard_files(max_n=30), ids=lambda p: p.stem)
def test_small_tier_references_reverify_from_their_meetings(path):
    """The library's small tiers (n <= 30, the suites `small` and `main`'s exact tier):
    every stored value is the verified cost of its stored meetings, no bound exceeds its
    value, and up to n = 20 both problems are proven (the library's target)."""
    checks = check_reference_file(path)
    assert {c.problem for c in checks} == {"no-propagation", "propagation"}
    assert all(c.verdict is CheckVerdict.OK for c in checks), [c.message for c in checks]
    if read_instance(path).n <= 20:
        ref = json.loads(path.read_text())["reference"]
        assert {p: ref[p]["status"] for p in ref} == {"no-propagation": "optimal",
                                                        "propagation": "optimal"}


def test_every_standard_bound_is_at_most_its_value():
    """In every library file (all sizes), a stored bound never exceeds the stored value,
    and every entry with a value has the meetings that achieve it (read as stored: the
    large files are checked without building their meeting points)."""
    files = _standard_files()
    assert len(files) == 123
    for path in files:
        for problem, entry in json.loads(path.read_text())["reference"].items():
            if entry["status"] == "infeasible":
                continue
            value, bound = entry["value"], entry.get("bound")
            assert entry.get("meetings"), (path.name, problem)
            assert bound is None or bound <= value + BOUND_TOLERANCE_REL * max(1.0, abs(value)), (
                path.name, problem, bound, value)


def _solution_file(tmp_path: Path, name: str, inst: Instance, solver: str, **options) -> Path:
    """A solve-result file of ``solver`` on ``inst`` (propagation), as `orderbench solve -o` writes."""
    from orderbench.solve import solve

    record = solve(inst, "propagation", solver, time_limit_s=10, seed=0, options=options or None)
    path = tmp_path / name
    path.write_text(record.to_json(), encoding="utf-8")
    return path


def test_contributed_solution_replaces_a_worse_value_with_its_provenance(tmp_path, capsys):
    """reference --solution: a better verified solution is stored with who found it and how;
    a worse one, or the same one again, leaves the file's bytes unchanged."""
    path = _best_known_file(tmp_path)
    inst = read_instance(path)
    greedy = _solution_file(tmp_path, "greedy.json", inst, "greedy")
    better = _solution_file(tmp_path, "ls.json", inst, "local-search")
    assert main(["reference", str(path), "--solution", str(greedy)]) == 0
    stored = read_instance(path).reference["propagation"]
    assert stored["status"] == "best-known" and stored["found_by"]["solver"] == "greedy"
    ls_cost = json.loads(better.read_text())["cost"]
    assert ls_cost < stored["value"]  # the instance is one where the test means something
    assert main(["reference", str(path), "--problem", "propagation", "--solution", str(better),
                 "--found-by", "my-method"]) == 0
    stored = read_instance(path).reference["propagation"]
    assert stored["value"] == verify(inst, "propagation", stored["meetings"]).cost == ls_cost
    assert stored["found_by"]["solver"] == "my-method" and stored["found_by"]["seed"] == 0
    assert stored["found_by"]["time_limit_s"] == 10
    before = path.read_bytes()
    for again in (greedy, better):
        assert main(["reference", str(path), "--solution", str(again)]) == 0
        assert path.read_bytes() == before
    assert "unchanged" in capsys.readouterr().out


def test_contributed_bare_meetings_need_a_name_and_a_valid_solution(tmp_path, capsys):
    """A bare list of meetings: --found-by and --problem are required; an invalid solution
    exits 1 naming the broken rule; nothing is written in either case."""
    path = _best_known_file(tmp_path)
    inst = read_instance(path)
    meetings = json.loads(_solution_file(tmp_path, "g.json", inst, "greedy").read_text())["meetings"]
    bare = tmp_path / "bare.json"
    bare.write_text(json.dumps(meetings), encoding="utf-8")
    before = path.read_bytes()
    assert main(["reference", str(path), "--problem", "propagation", "--solution", str(bare)]) == 2
    assert "--found-by" in capsys.readouterr().err
    assert main(["reference", str(path), "--solution", str(bare), "--found-by", "x"]) == 2
    assert "--problem" in capsys.readouterr().err
    broken = tmp_path / "broken.json"
    broken.write_text(json.dumps(meetings[1:] + meetings[:1]), encoding="utf-8")  # informer first
    assert main(["reference", str(path), "--problem", "propagation", "--solution", str(broken),
                 "--found-by", "x"]) == 1
    assert "invalid solution" in capsys.readouterr().err
    assert path.read_bytes() == before
    assert main(["reference", str(path), "--problem", "propagation", "--solution", str(bare),
                 "--found-by", "by hand"]) == 0
    found_by = read_instance(path).reference["propagation"]["found_by"]
    assert found_by["solver"] == "by hand" and "seed" not in found_by


def test_contributed_cost_below_a_proven_optimum_or_bound_is_a_bug(tmp_path, capsys):
    """A verified cost below a stored bound means the bound was wrong: exit 3, nothing stored;
    a solution no better than a proven optimum leaves the entry as it is."""
    inst = generate("uniform", 7, 4)
    path = write_instance(inst, tmp_path / "u7.json")
    (out,) = update_reference_file(path, ("propagation",))
    assert out.status == "optimal"
    worse = _solution_file(tmp_path, "g.json", inst, "greedy")
    optimum = read_instance(path).reference["propagation"]["value"]
    assert json.loads(worse.read_text())["cost"] > optimum
    before = path.read_bytes()
    assert main(["reference", str(path), "--solution", str(worse)]) == 0
    assert path.read_bytes() == before
    # A tampered file whose stored optimum and bound sit above the greedy cost.
    doc = json.loads(path.read_text())
    doc["reference"]["propagation"].update(value=2 * optimum, bound=2 * optimum, meetings=None)
    path.write_text(json.dumps(doc), encoding="utf-8")
    before = path.read_bytes()
    assert main(["reference", str(path), "--solution", str(worse)]) == 3
    assert "BUG" in capsys.readouterr().err and path.read_bytes() == before


def test_solution_option_refuses_combinations_it_cannot_honour(tmp_path, capsys):
    """--solution takes one file and no solving flags; --found-by alone is an error."""
    path = _best_known_file(tmp_path)
    sol = _solution_file(tmp_path, "g.json", read_instance(path), "greedy")
    for files, extra, words in (([path], ["--check"], "--check"),
                                ([path], ["--heuristic", "greedy"], "--heuristic"),
                                ([path, path], [], "one instance file")):
        assert main(["reference", *map(str, files), "--solution", str(sol), *extra]) == 2
        assert words in capsys.readouterr().err
    assert main(["reference", str(path), "--found-by", "x"]) == 2
    assert "--solution" in capsys.readouterr().err
