"""Solver discovery: built-ins, entry points (broken ones warn), file specs, clone()."""

from __future__ import annotations

import dataclasses
import json
import pickle
import warnings
from pathlib import Path

import pytest

from orderbench.cli import main
from orderbench.errors import SolverNotFoundError
from orderbench.registry import (
    RegisteredSolver,
    SolverEntry,
    SolverSource,
    available_solvers,
    builtin_entries,
    file_module_name,
    find_solver_class,
    find_solver_classes,
    load_entry,
    load_file_solver,
    plugin_entries,
    solver_name,
)
from orderbench.solver_api import BaseSolver, SolverTags, clone

GOOD_SOLVER_FILE = '''
from orderbench.solution import Solution, SolverResult, Status
from orderbench.solver_api import BaseSolver, SolverTags


class InOrder(BaseSolver):
    name = "in-order"
    tags = SolverTags(problems=frozenset({"no-propagation"}), exact=False)

    def __init__(self, reverse: bool = False):
        self.reverse = reverse

    def _solve(self, problem, *, time_limit_s, seed):
        order = range(problem.n - 1, 0, -1) if self.reverse else range(1, problem.n)
        return SolverResult(Status.FEASIBLE, Solution.from_order(order))
'''


@pytest.fixture
def solver_file(tmp_path: Path) -> Path:
    path = tmp_path / "my_solver.py"
    path.write_text(GOOD_SOLVER_FILE)
    return path


@pytest.fixture
def fake_plugins(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """An installed distribution with three entry points: good, broken import, not a solver.

    Only metadata (a ``.dist-info`` directory on ``sys.path``) is needed for
    ``importlib.metadata`` to list the entry points, exactly as for a pip-installed package.
    """
    site = tmp_path / "site"
    (site / "fake_good_plugin").mkdir(parents=True)
    (site / "fake_good_plugin" / "__init__.py").write_text(
        GOOD_SOLVER_FILE + "\n\nclass Holder:\n    Inner = InOrder\n")
    info = site / "fake_plugins-1.2.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: fake-plugins\nVersion: 1.2\n")
    (info / "entry_points.txt").write_text(
        "[orderbench.solvers]\n"
        "fake-good = fake_good_plugin:InOrder\n"
        "fake-nested = fake_good_plugin:Holder.Inner [extra]\n"
        "fake-broken = orderbench_module_that_does_not_exist:Solver\n"
        "fake-not-a-solver = json:JSONDecoder\n")
    monkeypatch.syspath_prepend(str(site))
    return site


def test_builtins_are_entries_of_solvers_package():
    """Every BUILTIN_SOLVERS target is a built-in entry (possibly none yet)."""
    from orderbench.solvers import BUILTIN_SOLVERS

    entries = builtin_entries()
    assert len(entries) == sum(len(v) for v in BUILTIN_SOLVERS.values())
    assert all(e.source == "built-in" and e.distribution is None for e in entries)


def test_entry_points_are_listed_with_distribution(fake_plugins):
    """Entry points carry the distribution's name and version, and nothing is imported."""
    entries = {e.name: e for e in plugin_entries()}
    good = entries["fake-good"]
    assert good.source == "entry point"
    assert (good.distribution, good.distribution_version) == ("fake-plugins", "1.2")
    assert good.origin == "entry point (fake-plugins 1.2)"
    entry, cls = find_solver_class("fake-good", "no-propagation")
    assert entry == good and cls.name == "in-order"


def test_entry_point_values_may_name_nested_attributes(fake_plugins):
    """'module:Outer.Inner [extras]' (entry-point syntax) resolves the nested class."""
    entry = next(e for e in plugin_entries() if e.name == "fake-nested")
    cls = load_entry(entry)
    assert cls is not None and cls.__name__ == "InOrder"


def test_broken_plugin_warns_with_its_name_and_error(fake_plugins):
    """A plug-in whose import fails is a RuntimeWarning naming it and the error."""
    entry = next(e for e in plugin_entries() if e.name == "fake-broken")
    with pytest.warns(RuntimeWarning, match=r"'fake-broken'.*fake-plugins 1\.2.*ModuleNotFoundError"):
        assert load_entry(entry) is None


def test_non_solver_plugin_warns(fake_plugins):
    """An entry point naming a class without name/tags/solve is refused with a warning."""
    entry = next(e for e in plugin_entries() if e.name == "fake-not-a-solver")
    with pytest.warns(RuntimeWarning, match="'fake-not-a-solver'.*is not a solver: it lacks"):
        assert load_entry(entry) is None


def test_available_solvers_skips_broken_plugins(fake_plugins):
    """Listing solvers goes on past broken plug-ins: the good one is there."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        names = [e.name for e, _ in available_solvers()]
    assert "fake-good" in names and "fake-broken" not in names
    assert any("fake-broken" in str(w.message) for w in caught)


def test_solvers_command_survives_broken_plugin(fake_plugins, capsys):
    """`orderbench solvers` exits 0, lists the good plug-in, and warns about the broken one."""
    assert main(["solvers"]) == 0
    captured = capsys.readouterr()
    assert "fake-good" in captured.out and "entry point (fake-plugins 1.2)" in captured.out
    assert "orderbench: warning: solver plug-in 'fake-broken'" in captured.err
    assert "Traceback" not in captured.err
    assert main(["solvers", "--json"]) == 0
    rows = {r["name"]: r for r in json.loads(capsys.readouterr().out)}
    assert rows["fake-good"]["distribution"] == "fake-plugins"


def test_broken_plugin_by_name_is_a_clean_error(fake_plugins):
    """Asking for the broken plug-in by name gives SolverNotFoundError, not ImportError."""
    with pytest.warns(RuntimeWarning), pytest.raises(SolverNotFoundError, match="failed to load"):
        find_solver_classes("fake-broken")
    with pytest.warns(RuntimeWarning), pytest.raises(SolverNotFoundError, match="failed to load"):
        find_solver_class("fake-broken", "propagation")


def test_file_spec_loads_and_reports_origin(solver_file):
    """path.py:Class loads the class; its entry says it came from that file."""
    entry, cls = find_solver_class(f"{solver_file}:InOrder", "no-propagation")
    assert entry.source == "file" and str(solver_file) in entry.origin
    assert cls.__module__ == file_module_name(solver_file)


def test_file_solver_loaded_twice_is_one_class_and_pickles(solver_file):
    """Loading the same unchanged file again returns the same class, so instances pickle."""
    _, first = load_file_solver(f"{solver_file}:InOrder")
    _, second = load_file_solver(f"{solver_file}:InOrder")
    assert first is second
    restored = pickle.loads(pickle.dumps(first(reverse=True)))
    assert type(restored) is first and restored.get_params() == {"reverse": True}


def test_file_module_name_is_stable():
    """The module name comes from the path alone (no per-process hash salt)."""
    assert file_module_name("/a/b.py") == file_module_name("/a/b.py")
    assert file_module_name("/a/b.py") != file_module_name("/a/c.py")


@pytest.mark.parametrize(("content", "spec_suffix", "needle"), [
    (GOOD_SOLVER_FILE, ":Missing", "has no class 'Missing'"),
    ("def broken(:\n", ":InOrder", "import failed: SyntaxError"),
    ("raise RuntimeError('boom')\n", ":InOrder", "import failed: RuntimeError: boom"),
    ("class InOrder:\n    pass\n", ":InOrder", "not a solver class: it lacks name, tags, solve"),
])
def test_bad_file_specs_name_the_file(tmp_path, content, spec_suffix, needle):
    """Bad solver files raise SolverNotFoundError naming the file and the problem."""
    path = tmp_path / "bad.py"
    path.write_text(content)
    with pytest.raises(SolverNotFoundError, match=needle) as info:
        load_file_solver(f"{path}{spec_suffix}")
    assert str(path) in str(info.value)


def test_unknown_name_lists_known_solvers():
    """An unknown name is a SolverNotFoundError that lists what is known."""
    with pytest.raises(SolverNotFoundError, match="no solver named 'nope'; known solvers"):
        find_solver_class("nope", "propagation")


def test_entry_without_origin_details_is_backward_compatible():
    """SolverEntry still takes (name, target, origin) positionally."""
    entry = SolverEntry("x", "m:C", "built-in")
    assert entry.source == "built-in" and entry.distribution is None


class _Options(BaseSolver):
    name = "options"
    tags = SolverTags(problems=frozenset({"propagation"}), exact=False)

    def __init__(self, weights: list[float] | None = None, depth: int = 2) -> None:
        self.weights = weights
        self.depth = depth

    def _solve(self, problem, *, time_limit_s, seed):  # pragma: no cover - never solved
        raise AssertionError("this solver only carries options; the clone tests never solve")


def test_clone_copies_options_deeply():
    """clone() builds an equal-options solver whose mutable options are copies."""
    solver = _Options(weights=[1.0, 2.0], depth=3)
    copy_ = clone(solver)
    assert type(copy_) is _Options and copy_.get_params() == solver.get_params()
    assert copy_.weights is not solver.weights
    assert solver.clone().get_params() == {"weights": [1.0, 2.0], "depth": 3}


def test_tags_supports():
    """SolverTags.supports accepts kinds and names and rejects unknown problems."""
    tags = _Options.tags
    assert tags.supports("propagation") and not tags.supports("no-propagation")
    with pytest.raises(ValueError):
        tags.supports("tsp")


@pytest.mark.parametrize(("entry", "origin"), [
    (SolverEntry("a", "m:C", SolverSource.BUILT_IN), "built-in"),
    (SolverEntry("a", "m:C", SolverSource.ENTRY_POINT, "dist", "1.0"), "entry point (dist 1.0)"),
    (SolverEntry("a", "m:C", SolverSource.ENTRY_POINT), "entry point"),
    (SolverEntry("x.py:C", "/p/x.py:C", SolverSource.FILE), "file /p/x.py"),
])
def test_source_is_an_enum_and_origin_is_derived_from_it(entry, origin):
    """An entry's source is a SolverSource (its value accepted too); origin is text made from it."""
    assert isinstance(entry.source, SolverSource) and entry.origin == origin
    assert dataclasses.replace(entry, source=entry.source.value) == entry


def test_an_unknown_source_is_refused():
    """A source outside the three places a solver can come from is a ValueError."""
    with pytest.raises(ValueError, match="somewhere"):
        SolverEntry("x", "m:C", "somewhere")


def test_one_lookup_serves_one_problem_and_all_problems():
    """find_solver_class picks from the classes find_solver_classes lists for a name."""
    both = find_solver_classes("milp")
    assert len(both) == 2
    for problem in ("no-propagation", "propagation"):
        entry, cls = find_solver_class("milp", problem)
        assert (entry, cls) in both and cls.tags.supports(problem)


def test_lookups_return_named_entry_and_class(solver_file):
    """Every lookup returns a RegisteredSolver whose fields are named, not a bare pair."""
    found = find_solver_class("greedy", "propagation")
    assert isinstance(found, RegisteredSolver)
    assert found.entry.name == "greedy" and found.solver_class.tags.supports("propagation")
    assert all(isinstance(f, RegisteredSolver) and f.entry.name == "milp"
               for f in find_solver_classes("milp"))
    from_file = load_file_solver(f"{solver_file}:InOrder")
    assert from_file.solver_class.__name__ == "InOrder"
    assert from_file.entry.source is SolverSource.FILE


def test_stored_name_is_the_registered_one_except_for_files(solver_file):
    """Results are stored under the registry's name; a file's solver under its class's name."""
    entry, cls = find_solver_class("greedy", "propagation")
    assert solver_name(dataclasses.replace(entry, name="alias"), cls) == "alias"
    entry, cls = load_file_solver(f"{solver_file}:InOrder")
    assert solver_name(entry, cls) == "in-order"


def test_plugin_is_recorded_under_its_registered_name(fake_plugins, tmp_path, capsys):
    """`fake-good` (class name "in-order") is stored and printed as fake-good, and
    `orderbench solvers fake-good` describes its options."""
    from orderbench.generate import generate
    from orderbench.instance_io import write_instance

    inst = write_instance(generate("uniform", 4, seed=0), tmp_path / "u4.json")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the fixture's broken entry points warn
        assert main(["solve", str(inst), "--problem", "A", "--solver", "fake-good", "--json",
                     "--option", "reverse=true"]) == 0
        record = json.loads(capsys.readouterr().out)
        assert record["solver"] == "fake-good" and record["options"] == {"reverse": True}
        assert main(["solvers", "fake-good"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("fake-good (no-propagation)") and "reverse  bool  false" in out


def test_unknown_solver_name_suggests_the_closest(capsys):
    with pytest.raises(SolverNotFoundError, match="did you mean 'local-search'"):
        find_solver_class("local-serch", "no-propagation")
