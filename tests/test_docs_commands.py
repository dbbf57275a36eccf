"""Every ``orderbench`` command shown in README.md and docs/*.md is one the CLI accepts.

The commands are taken from the fenced code blocks of the pages.  A block tagged ``text``
holds usage synopses (``[--json]``, ``A|B``, placeholders), which cannot be parsed as they
stand: for those, and for inline code that starts with ``orderbench``, only the sub-command
and every option named are checked.  Every other
block holds commands to type: each ``orderbench ...`` line (also ``.venv/bin/orderbench``
and ``$ ``-prompted lines, with ``&&``, ``|``, redirections and ``#`` comments handled as
a shell would) must parse with :func:`orderbench.cli.build_parser` (nothing is executed),
every repository path it names must exist, and every ``--option`` must name an option the
solver's (or family's) constructor takes.
"""

from __future__ import annotations

import argparse
import glob
import json
import re
import shlex
from dataclasses import dataclass
from pathlib import Path

import pytest

from orderbench.cli import build_parser
from orderbench.generate import family_options
from orderbench.harness.jobs import parse_solver_options
from orderbench.registry import all_entries, find_solver_classes, is_file_spec
from orderbench.solver_api import constructor_params

REPO = Path(__file__).resolve().parents[1]
PAGES = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]

#: Top-level folders of the repository: a command argument starting with one of them is a
#: path that must exist (``results/`` is left out: commands write there).
REPO_FOLDERS = ("instances", "examples", "benchmarks", "docs", "tests", "orderbench", "solvers")

#: Solver names the pages use for the reader's own plug-in (not registered here).
READERS_SOLVERS = {"my-solver"}

_FENCE = re.compile(r"^(\s*)(```+|~~~+)\s*([\w+-]*)")
_SHELL_OPERATORS = {"&&", "||", "|", ";", "&"}
_REDIRECTIONS = {">", ">>", "<", "2>", "2>>", "&>"}
#: Output lines such as ``orderbench: error: ...`` or ``orderbench run: ran 240 jobs``.
_OUTPUT_LINE = re.compile(r"^orderbench(\s+[\w-]+)?:")
_MENTIONS = re.compile(r"(^|[\s/])orderbench(\s|$)")


@dataclass(frozen=True)
class DocCommand:
    """One documented command: where it is and its arguments after ``orderbench``."""

    page: str
    line: int
    text: str
    argv: tuple[str, ...]
    synopsis: bool

    def __str__(self) -> str:
        return f"{self.page}:{self.line}: {self.text}"


def _code_blocks(path: Path) -> tuple[list[tuple[str, list[tuple[int, str]]]], list[tuple[int, str]]]:
    """The fenced blocks of a page, ``(info string, [(line number, text), ...])``, and the
    page's other lines (the prose, for its inline code)."""
    blocks = []
    prose = []
    fence = None
    for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1):
        m = _FENCE.match(line)
        if fence is None:
            if m:
                fence, info, body = m.group(2), m.group(3).lower(), []
            else:
                prose.append((number, line))
            continue
        if m and m.group(2).startswith(fence) and not m.group(3):
            blocks.append((info, body))
            fence = None
            continue
        body.append((number, line))
    return blocks, prose


def _inline_commands(prose: list[tuple[int, str]]) -> list[tuple[int, str]]:
    """Inline code spans that start with ``orderbench `` (a span may wrap a line)."""
    text = "\n".join(line for _, line in prose)
    starts = [0]
    for _, line in prose:
        starts.append(starts[-1] + len(line) + 1)
    out = []
    for m in re.finditer(r"`([^`]+)`", text):
        span = " ".join(m.group(1).split())
        if span.startswith("orderbench "):
            row = max(k for k, start in enumerate(starts) if start <= m.start())
            out.append((prose[row][0], span))
    return out


def _synopsis_lines(body: list[tuple[int, str]]) -> list[tuple[int, str]]:
    """Synopsis lines with their indented continuation lines joined."""
    out: list[tuple[int, str]] = []
    for number, line in body:
        if out and line[:1].isspace() and line.strip():
            out[-1] = (out[-1][0], out[-1][1] + " " + line.strip())
        else:
            out.append((number, line))
    return out


def _logical_lines(body: list[tuple[int, str]]) -> list[tuple[int, str]]:
    """Lines with backslash continuations joined, numbered by their first line."""
    out: list[tuple[int, str]] = []
    pending: tuple[int, str] | None = None
    for number, line in body:
        if pending is not None:
            number, line = pending[0], pending[1] + " " + line.strip()
        if line.rstrip().endswith("\\"):
            pending = (number, line.rstrip()[:-1])
            continue
        pending = None
        out.append((number, line))
    return out


def _simple_commands(line: str) -> list[list[str]]:
    """The simple commands of a shell line: split at operators, redirections removed."""
    lexer = shlex.shlex(line, posix=True, punctuation_chars=True)
    lexer.whitespace_split = True
    lexer.commenters = "#"
    commands: list[list[str]] = [[]]
    skip_next = False
    for token in lexer:
        if skip_next:
            skip_next = False
        elif token in _SHELL_OPERATORS:
            commands.append([])
        elif token in _REDIRECTIONS:
            skip_next = True  # the redirection's target
        else:
            commands[-1].append(token)
    return [c for c in commands if c]


def _is_orderbench(word: str) -> bool:
    return word == "orderbench" or word.endswith("/orderbench")


def _synopsis_argv(line: str) -> list[str]:
    """The words of a usage synopsis, metasyntax (``[ ] ( ) | ...``) turned into spaces."""
    return re.sub(r"[\[\]()|]|\.\.\.", " ", line).split()


def documented_commands() -> list[DocCommand]:
    """Every ``orderbench`` command in the fenced code blocks of README.md and docs/*.md."""
    found = []
    for page in PAGES:
        rel = str(page.relative_to(REPO))
        blocks, prose = _code_blocks(page)
        for number, span in _inline_commands(prose):
            found.append(DocCommand(rel, number, span, tuple(_synopsis_argv(span)[1:]), True))
        for info, body in blocks:
            if info in ("python", "toml", "json", "math"):
                continue
            synopsis = info == "text"
            lines = _synopsis_lines(body) if synopsis else _logical_lines(body)
            for number, line in lines:
                text = line.strip()
                prompted = text.startswith("$ ")
                if prompted:
                    text = text[2:]
                elif info == "console":
                    continue  # a console block's unprompted lines are output
                if _OUTPUT_LINE.match(text):
                    continue
                if synopsis:
                    words = _synopsis_argv(text)
                    if words and _is_orderbench(words[0]):
                        found.append(DocCommand(rel, number, text, tuple(words[1:]), True))
                    continue
                if not _MENTIONS.search(text):
                    continue
                try:
                    simple = _simple_commands(text)
                except ValueError as exc:  # unbalanced quotes: shown as a parse failure
                    simple = [["orderbench", f"<{exc}>"]]
                for words in simple:
                    if _is_orderbench(words[0]):
                        found.append(DocCommand(rel, number, text, tuple(words[1:]), False))
    return found


COMMANDS = documented_commands()
RUNNABLE = [c for c in COMMANDS if not c.synopsis]
SYNOPSES = [c for c in COMMANDS if c.synopsis]


class _ParseFailed(Exception):
    pass


class _QuietParser(argparse.ArgumentParser):
    """Raises instead of printing usage and exiting, so the test can name the command."""

    def error(self, message: str) -> None:  # type: ignore[override]
        raise _ParseFailed(message)


def _quiet(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Make ``parser`` and all its sub-parsers raise :class:`_ParseFailed` on bad input."""
    parser.__class__ = _QuietParser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                _quiet(sub)
    return parser


@pytest.fixture(scope="module")
def parser() -> argparse.ArgumentParser:
    return _quiet(build_parser())


def _subparser(parser: argparse.ArgumentParser, command: str) -> argparse.ArgumentParser | None:
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return action.choices.get(command)
    return None


def test_the_pages_show_commands():
    """The extraction finds the commands of every page that has some (guards the parser
    of this test: a broken extraction would make every other test pass vacuously)."""
    pages = {c.page for c in COMMANDS}
    assert {"README.md", "docs/foundation.md", "docs/harness.md", "docs/systems.md",
            "docs/plugins.md", "docs/no-propagation-solvers.md",
            "docs/propagation-solvers.md"} <= pages
    assert len(RUNNABLE) >= 30 and len(SYNOPSES) >= 20


def test_extraction_of_shell_lines():
    """Prompts, paths to the executable, ``&&``, ``>`` and comments are handled."""
    assert _simple_commands("python3 -m venv .venv && .venv/bin/orderbench run") == [
        ["python3", "-m", "venv", ".venv"], [".venv/bin/orderbench", "run"]]
    assert _simple_commands("orderbench solve a.json --json > opt.json   # keep it") == [
        ["orderbench", "solve", "a.json", "--json"]]
    assert _simple_commands("orderbench run --instances 'my set/*.json'") == [
        ["orderbench", "run", "--instances", "my set/*.json"]]
    assert _synopsis_argv("orderbench info FILE [FILE ...] [--json]") == [
        "orderbench", "info", "FILE", "FILE", "--json"]


@pytest.mark.parametrize("command", RUNNABLE, ids=str)
def test_documented_command_parses(parser, command):
    """The command parses with the CLI's own parser (it is not run)."""
    try:
        parser.parse_args(list(command.argv))
    except _ParseFailed as exc:
        pytest.fail(f"{command}\n  does not parse: {exc}")


def _repo_path_problem(word: str) -> str | None:
    """Why a word that names a repository path is wrong, or None."""
    value = word.split("=", 1)[1] if word.startswith("-") and "=" in word else word
    if is_file_spec(value):
        value = value.rpartition(":")[0]
    if value.split("/", 1)[0] not in REPO_FOLDERS:
        return None
    if any(ch in value for ch in "*?["):
        return None if glob.glob(str(REPO / value)) else f"{value} matches no file"
    return None if (REPO / value).exists() else f"{value} does not exist"


@pytest.mark.parametrize("command", RUNNABLE, ids=str)
def test_documented_paths_exist(command):
    """Every repository path the command names (instances/..., examples/...) exists."""
    problems = [p for w in command.argv if (p := _repo_path_problem(w))]
    assert not problems, f"{command}\n  {'; '.join(problems)}"


def _options_of(argv: tuple[str, ...], flag: str) -> list[str]:
    return [argv[k + 1] for k, w in enumerate(argv[:-1]) if w == flag]


def _solver_params(name: str, problems: list[str] | None) -> set[str]:
    """Options that every class registered as ``name`` (for the given problems) takes: the
    harness and ``check-solver`` build each of those classes with the same options."""
    classes = [cls for _, cls in find_solver_classes(name)
               if problems is None or set(problems) & set(cls.tags.problems)]
    params = [set(constructor_params(cls)) for cls in classes]
    return set.intersection(*params) if params else set()


def _option_problems(parser, command: DocCommand) -> list[str]:
    """The options a command passes that the solver or family does not take."""
    args = parser.parse_args(list(command.argv))
    cmd = command.argv[0]
    given = _options_of(command.argv, "--option")
    if not given:
        return []
    if cmd == "generate":
        known = set(family_options(args.family))
        keys = [item.partition("=")[0] for item in given]
        return [f"family {args.family} has no option {k!r}" for k in keys if k not in known]
    if cmd == "run":
        bad = []
        problems = args.problems or None
        for solver, options in parse_solver_options(given).items():
            known = _solver_params(solver, problems)
            bad += [f"solver {solver} has no option {k!r} (it takes {sorted(known)})"
                    for k in options if k not in known]
        return bad
    name = args.solver
    if is_file_spec(name) or name in READERS_SOLVERS:
        return []
    problem = getattr(args, "problem", None)
    if cmd == "tsplib":
        problem = "no-propagation"
    known = _solver_params(name, [problem] if problem else None)
    keys = [item.partition("=")[0] for item in given]
    return [f"solver {name} has no option {k!r} (it takes {sorted(known)})"
            for k in keys if k not in known]


@pytest.mark.parametrize("command", [c for c in RUNNABLE if "--option" in c.argv], ids=str)
def test_documented_options_exist(parser, command):
    """Every ``--option KEY=VALUE`` names an option of the solver or family, with a JSON
    value where the command requires one."""
    problems = _option_problems(parser, command)
    assert not problems, f"{command}\n  {'; '.join(problems)}"
    if command.argv[0] == "generate":
        for item in _options_of(command.argv, "--option"):
            json.loads(item.partition("=")[2])


def _named_solvers(parser, command: DocCommand) -> list[str]:
    args = parser.parse_args(list(command.argv))
    if command.argv[0] == "run":
        return [s.strip() for text in args.solvers or [] for s in text.split(",") if s.strip()]
    if command.argv[0] == "check-solver":
        return [args.solver]
    name = getattr(args, "solver", None)
    return [name] if isinstance(name, str) else []


@pytest.mark.parametrize("command", [c for c in RUNNABLE if c.argv and c.argv[0] in
                                     ("solve", "run", "check-solver", "tsplib")], ids=str)
def test_documented_solvers_exist(parser, command):
    """Every solver a command names is registered (or a file spec, or the reader's own)."""
    known = {e.name for e in all_entries()}
    unknown = [s for s in _named_solvers(parser, command)
               if s not in known and s not in READERS_SOLVERS and not is_file_spec(s)]
    assert not unknown, f"{command}\n  no solver named {unknown}"


@pytest.mark.parametrize("command", SYNOPSES, ids=str)
def test_documented_synopsis_names_real_options(parser, command):
    """A usage synopsis names a real sub-command and only options it has."""
    sub = _subparser(parser, command.argv[0])
    assert sub is not None, f"{command}\n  no sub-command {command.argv[0]!r}"
    flags = {s for a in sub._actions for s in a.option_strings}
    unknown = [w for w in command.argv[1:] if w.startswith("-") and w.split("=")[0] not in flags]
    assert not unknown, f"{command}\n  unknown options {unknown}"


def _doc(text: str, synopsis: bool = False) -> DocCommand:
    words = _synopsis_argv(text) if synopsis else _simple_commands(text)[0]
    return DocCommand("test", 0, text, tuple(words[1:]), synopsis)


def test_the_checks_catch_wrong_commands(parser):
    """Each check rejects the kind of mistake it exists for (an option the solver does not
    take, a missing repository file, an unknown flag in a synopsis, a bad parse)."""
    run = _doc("orderbench run --option local-search:restarts=20")
    assert "has no option 'restarts'" in _option_problems(parser, run)[0]
    # neighbours is an option of the no-propagation local search only.
    both = _doc("orderbench run --solvers local-search --option local-search:neighbours=9")
    assert "has no option 'neighbours'" in _option_problems(parser, both)[0]
    one = _doc("orderbench run --problem no-propagation --option local-search:neighbours=9")
    assert _option_problems(parser, one) == []
    solve = _doc("orderbench solve a.json --problem propagation --solver milp --option nope=1")
    assert "has no option 'nope'" in _option_problems(parser, solve)[0]
    gen = _doc("orderbench generate --family ring -o r.json --option band_rad=0.1")
    assert "family ring has no option 'band_rad'" in _option_problems(parser, gen)[0]
    assert _repo_path_problem("instances/quick/no-such-file.json") is not None
    assert _repo_path_problem("examples/broken_solver.py:BrokenSolver") is None
    assert _repo_path_problem("--instances=instances/nowhere/*.json") is not None
    with pytest.raises(_ParseFailed):
        parser.parse_args(list(_doc("orderbench solve a.json --solver milp").argv))
    with pytest.raises(AssertionError, match="unknown options"):
        test_documented_synopsis_names_real_options(parser, _doc("orderbench info F [--nope]", True))


@pytest.mark.parametrize("command", [c for c in RUNNABLE if "--option" in c.argv
                                     and c.argv[0] in ("solve", "run", "tsplib")], ids=str)
def test_documented_option_values_have_the_options_type(parser, command):
    """Every documented solver option value is read as its parameter's type, as the
    command line reads it (``prune=False`` must be a boolean, not the string 'False')."""
    from orderbench.cli.solving import parse_options, typed_options

    args = parser.parse_args(list(command.argv))
    given = _options_of(command.argv, "--option")
    if command.argv[0] == "run":
        for solver, options in parse_solver_options(given).items():
            if not is_file_spec(solver) and solver not in READERS_SOLVERS:
                for problem in args.problems or [None]:
                    typed_options(solver, problem, options)
        return
    if is_file_spec(args.solver) or args.solver in READERS_SOLVERS:
        return
    problem = "no-propagation" if command.argv[0] == "tsplib" else args.problem
    typed_options(args.solver, problem, parse_options(given))


# --- commands of the repository's scripts and Python examples ------------------------

#: A documented command that runs a script of the repository: an optional environment
#: prefix (``OMP_NUM_THREADS=1 nice -n 10``), an optional interpreter, then the script.
_SCRIPT_WORD = re.compile(r"^(?:[\w./-]+/)?[\w-]+\.py$")


@dataclass(frozen=True)
class ScriptCommand:
    """One documented run of a repository script (``benchmarks/*.py``, ``instances/*.py``)."""

    page: str
    line: int
    text: str
    script: Path
    argv: tuple[str, ...]
    synopsis: bool

    def __str__(self) -> str:
        return f"{self.page}:{self.line}: {self.text}"


def _script_path(word: str) -> Path | None:
    """The repository script a word names (``benchmarks/x.py``, or a bare ``x.py`` of
    benchmarks/), or None when the word is no script of the repository."""
    if not _SCRIPT_WORD.match(word):
        return None
    for candidate in (REPO / word, REPO / "benchmarks" / word):
        if candidate.is_file() and candidate.parent.name in ("benchmarks", "instances"):
            return candidate
    return None


def _script_argv(words: list[str]) -> tuple[Path, list[str]] | None:
    """(script, its arguments) when the words run a repository script, else None."""
    for k, word in enumerate(words):
        script = _script_path(word)
        if script is not None:
            before = words[:k]
            # Only environment settings, nice and an interpreter may come before it.
            if all("=" in w or w in ("nice", "-n") or w.lstrip("-").isdigit()
                   or w.endswith(("python", "python3")) for w in before):
                return script, words[k + 1:]
    return None


def documented_script_commands() -> list[ScriptCommand]:
    """Every run of a repository script in the pages: fenced shell lines and inline code."""
    found = []
    for page in PAGES:
        rel = str(page.relative_to(REPO))
        blocks, prose = _code_blocks(page)
        text = "\n".join(line for _, line in prose)
        starts = [0]
        for _, line in prose:
            starts.append(starts[-1] + len(line) + 1)
        for m in re.finditer(r"`([^`]+)`", text):
            span = " ".join(m.group(1).split())
            synopsis = any(ch in span for ch in "[]|") or "..." in span
            # A command is split as the shell splits it (quoted JSON options keep their
            # spaces); a synopsis is no shell line.
            try:
                words = span.split() if synopsis else (_simple_commands(span) or [[]])[0]
            except ValueError:  # unbalanced quotes: prose, not a command
                words = span.split()
            hit = _script_argv(words)
            # A bare mention of a script (`benchmarks/x.py`) names it; it is no command.
            if hit is None or (not hit[1] and span.split()[0].endswith(".py")):
                continue
            row = max(k for k, start in enumerate(starts) if start <= m.start())
            found.append(ScriptCommand(rel, prose[row][0], span, hit[0], tuple(hit[1]), synopsis))
        for info, body in blocks:
            if info in ("python", "toml", "json", "math", "text", "console", ""):
                continue
            for number, line in _logical_lines(body):
                for words in _simple_commands(line.strip()):
                    hit = _script_argv(words)
                    if hit is not None:
                        found.append(ScriptCommand(rel, number, line.strip(), hit[0],
                                                   tuple(hit[1]), False))
    return found


SCRIPT_COMMANDS = documented_script_commands()


class _Captured(Exception):
    def __init__(self, parser: argparse.ArgumentParser) -> None:
        super().__init__("parser captured")
        self.parser = parser


_SCRIPT_PARSERS: dict[Path, argparse.ArgumentParser] = {}


def _script_parser(script: Path) -> argparse.ArgumentParser:
    """The argument parser a script's ``main`` builds (caught at its ``parse_args``; the
    script does no work): the script is imported as a module, never run."""
    if script in _SCRIPT_PARSERS:
        return _SCRIPT_PARSERS[script]
    import importlib.util
    import inspect
    import sys

    spec = importlib.util.spec_from_file_location(f"_documented_{script.stem}", script)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up there
    sys.path.insert(0, str(script.parent))  # the scripts import their folder's helpers
    original = argparse.ArgumentParser.parse_args

    def capture(self, *args, **kwargs):
        raise _Captured(self)

    argparse.ArgumentParser.parse_args = capture  # type: ignore[method-assign]
    saved_argv = sys.argv
    try:
        spec.loader.exec_module(module)
        takes_argv = bool(inspect.signature(module.main).parameters)
        sys.argv = [str(script)]
        try:
            module.main([]) if takes_argv else module.main()
        except _Captured as caught:
            parser = caught.parser
        else:
            raise AssertionError(f"{script.name}: main() never parsed its arguments")
    finally:
        argparse.ArgumentParser.parse_args = original  # type: ignore[method-assign]
        sys.argv = saved_argv
        sys.path.remove(str(script.parent))
    _SCRIPT_PARSERS[script] = _quiet(parser)
    return _SCRIPT_PARSERS[script]


def test_the_pages_show_script_commands():
    """The extraction finds the documented script runs (a broken one would let the next
    test pass on nothing): fenced and inline, of benchmarks/ and of instances/."""
    scripts = {c.script.parent.name for c in SCRIPT_COMMANDS}
    assert scripts == {"benchmarks", "instances"}
    assert len(SCRIPT_COMMANDS) >= 20 and any(c.synopsis for c in SCRIPT_COMMANDS)
    assert _script_argv(["OMP_NUM_THREADS=1", "nice", "-n", "10", ".venv/bin/python",
                         "benchmarks/bench_gtsp.py", "--quick"]) == (
        REPO / "benchmarks" / "bench_gtsp.py", ["--quick"])
    assert _script_argv(["cat", "benchmarks/bench_gtsp.py"]) is None
    parser = _script_parser(REPO / "instances" / "make_references.py")
    assert parser.parse_args(["--n", "..30"]).n == "..30"
    with pytest.raises(_ParseFailed):  # the captured parser refuses what the script would
        parser.parse_args(["--no-such-flag"])


@pytest.mark.parametrize("command", SCRIPT_COMMANDS, ids=str)
def test_documented_script_command_parses(command):
    """A documented run of a benchmark or instance script parses with that script's own
    argument parser (a synopsis: names only options the script has)."""
    parser = _script_parser(command.script)
    if command.synopsis:
        flags = {s for a in parser._actions for s in a.option_strings}
        unknown = [w for w in _synopsis_argv(" ".join(command.argv))
                   if w.startswith("-") and w.split("=")[0] not in flags]
        assert not unknown, f"{command}\n  unknown options {unknown}"
        return
    try:
        parser.parse_args(list(command.argv))
    except _ParseFailed as exc:
        pytest.fail(f"{command}\n  does not parse: {exc}")


def _python_blocks() -> list[tuple[str, int, str]]:
    out = []
    for page in PAGES:
        blocks, _ = _code_blocks(page)
        for info, body in blocks:
            if info == "python" and body:
                out.append((str(page.relative_to(REPO)), body[0][0],
                            "\n".join(line for _, line in body)))
    return out


PYTHON_BLOCKS = _python_blocks()


@pytest.mark.parametrize("page, line, source", PYTHON_BLOCKS,
                         ids=[f"{p}:{n}" for p, n, _ in PYTHON_BLOCKS])
def test_documented_python_compiles_and_its_imports_exist(page, line, source):
    """Every Python example is valid Python, and every name it imports exists (the
    example is not run: some need a results store or the reader's own solver)."""
    import ast
    import importlib

    tree = ast.parse(source, filename=f"{page}:{line}")
    missing = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module:
            module = importlib.import_module(node.module)
            missing += [f"{node.module}.{a.name}" for a in node.names
                        if not hasattr(module, a.name)
                        and importlib.util.find_spec(f"{node.module}.{a.name}") is None]
        elif isinstance(node, ast.Import):
            for alias in node.names:
                importlib.import_module(alias.name)
    assert not missing, f"{page}:{line}: imports names that do not exist: {missing}"


#: Commands whose output a page may show after a ``$`` prompt: they only read files, so the
#: test runs them and compares.
_SHOWN_OUTPUT_COMMANDS = ("info", "verify", "instances")


def _shown_outputs() -> list[tuple[str, int, list[str], list[str]]]:
    """(page, line, argv, the output lines shown) for each prompted read-only command that
    a page follows with its output."""
    out = []
    for page in PAGES:
        blocks, _ = _code_blocks(page)
        for _, body in blocks:
            for k, (number, line) in enumerate(body):
                text = line.strip()
                if not text.startswith("$ "):
                    continue
                words = _simple_commands(text[2:])[0]
                if not _is_orderbench(words[0]) or words[1] not in _SHOWN_OUTPUT_COMMANDS:
                    continue
                shown = []
                for _, after in body[k + 1:]:
                    if after.strip().startswith("$ "):
                        break
                    shown.append(after)
                if shown:
                    out.append((str(page.relative_to(REPO)), number, words[1:], shown))
    return out


SHOWN_OUTPUTS = _shown_outputs()


def test_the_pages_show_outputs():
    """At least foundation.md's `orderbench info` example is found (else the next test
    would check nothing)."""
    assert any(page == "docs/foundation.md" and argv[0] == "info"
               for page, _, argv, _ in SHOWN_OUTPUTS)


@pytest.mark.parametrize("page, line, argv, shown", SHOWN_OUTPUTS,
                         ids=[f"{p}:{n}" for p, n, _, _ in SHOWN_OUTPUTS])
def test_shown_output_is_what_the_command_prints(page, line, argv, shown, capsys, monkeypatch):
    """A page that shows a command's output shows what the command prints today (run from
    the repository's root, as the page's paths are)."""
    from orderbench.cli import main

    monkeypatch.chdir(REPO)
    main(list(argv))
    printed = capsys.readouterr().out.rstrip("\n").split("\n")
    assert printed == [s.rstrip() for s in shown], f"{page}:{line}: the page shows other output"
