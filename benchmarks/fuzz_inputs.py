"""Fuzz the command line with bad input: zero tracebacks and zero hangs (issue 11).

Random mutations of a valid instance file, of valid solution files and of valid command
lines are fed to ``orderbench`` (in this process, through ``orderbench.cli.main``, so a
case costs milliseconds, not an interpreter start).  Every case must end with exit status
0, or with a non-zero status and a message (never a traceback); a ``--json`` answer must be
strict JSON.  A case that runs past ``--case-timeout`` is a hang: ``faulthandler``
then ends this process with the stack of the hanging case (and the last case is printed
before it starts, so the log names it).

The run is bounded by ``--time-budget``; the table (cases tried and failures per target)
goes to ``results/benchmarks/runs/fuzz_inputs-TIMESTAMP.md`` unless ``--out`` or
``--replace``.  Exit status 1 when any case failed.

    .venv/bin/python benchmarks/fuzz_inputs.py --time-budget 60 --seed 1
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import faulthandler
import io
import json
import logging
import sys
import tempfile
import time
import traceback
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _output import add_output_arguments, output_paths, write_table  # noqa: E402

#: Values a mutation puts in place of a field (the shapes that broke the reader before).
JUNK: list[Any] = [
    None, True, False, 0, -1, 1, 2, 3, 10**6, 10**18, 2**64, -(2**63), 0.5, -0.0, 1.9, 2.0,
    1e300, -1e300, 1e308, 7e307, float("nan"), float("inf"), float("-inf"), "", "x",
    "\ud800", "a" * 10_000, [], [[]], [None], [1], [1, 2], [[1, 2]], [[0.0, 0.0]] * 3, {},
    {"a": 1}, [1e308, -1e308, 1e300, 7e307, 3.0], [[1e200, 1e200], [0, 0], [1, 1]],
]
#: Raw text mutations of a whole file.
RAW: list[Callable[[str, np.random.Generator], str]] = [
    lambda t, r: t[: int(r.integers(0, max(1, len(t))))],                        # truncated
    lambda t, r: t.replace("0.", "1" * 5000 + ".", 1),                           # 5000 digits
    lambda t, r: t.replace('"name": "', '"name": "\\ud800', 1),                   # surrogate
    lambda t, r: t + t,                                                          # two documents
    lambda t, r: "\ufeff" + t,                                                   # BOM
    lambda t, r: t.replace("[", "[" * 2000, 1),                                   # deep nesting
    lambda t, r: "".join(c if r.random() > 0.01 else chr(int(r.integers(0, 0x2FF))) for c in t),
    lambda t, r: "",                                                             # empty
]
#: Numeric option values tried by the command-line mutations.
NUMBERS = ["0", "-1", "1", "1e300", "-1e300", "nan", "inf", "-inf", str(2**200), "1e-300",
           "100000000", "1000000000000", "", "abc", "0x10", "1_000", " 5 "]


@dataclass
class Case:
    """One command line to run, and the target it exercises (for the table)."""

    target: str
    argv: list[str]


@dataclass
class Failure:
    """A case that broke the rule: how, and the command line."""

    target: str
    argv: list[str]
    what: str


def _mutate_doc(doc: Any, rng: np.random.Generator) -> Any:
    """A copy of a JSON document with 1-3 random fields replaced, deleted or added."""
    doc = copy.deepcopy(doc)
    for _ in range(int(rng.integers(1, 4))):
        node, path = doc, []
        while isinstance(node, (dict, list)) and node and rng.random() < 0.7:
            key = (list(node)[int(rng.integers(len(node)))] if isinstance(node, dict)
                   else int(rng.integers(len(node))))
            path.append((node, key))
            node = node[key]
        if not path:
            return JUNK[int(rng.integers(len(JUNK)))]
        parent, key = path[-1]
        roll = rng.random()
        if roll < 0.15 and isinstance(parent, dict):
            del parent[key]
        elif roll < 0.25 and isinstance(parent, dict):
            parent[f"extra{int(rng.integers(100))}"] = JUNK[int(rng.integers(len(JUNK)))]
        else:
            parent[key] = copy.deepcopy(JUNK[int(rng.integers(len(JUNK)))])
    return doc


def _text_of(doc: Any, rng: np.random.Generator) -> str:
    text = json.dumps(doc, allow_nan=True)
    if rng.random() < 0.25:
        text = RAW[int(rng.integers(len(RAW)))](text, rng)
    return text


def _write(folder: Path, name: str, text: str) -> str:
    path = folder / name
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    return str(path)


class Fuzzer:
    """Makes cases from one valid instance, solution and set of command lines."""

    def __init__(self, folder: Path, rng: np.random.Generator) -> None:
        from orderbench.generate import generate
        from orderbench.instance_io import instance_to_dict, write_instance

        self.folder = folder
        self.rng = rng
        inst = generate("uniform", 5, seed=0)
        self.good_instance = str(write_instance(inst, folder / "good.json"))
        self.instance_doc = instance_to_dict(inst)
        self.solution_docs: list[Any] = [
            [[0, 1], [0, 2], [0, 3], [0, 4]],
            [[0, 1], [1, 2], [0, 3], [2, 4]],
            {"instance": inst.name, "problem": "no-propagation", "solver": "x",
             "status": "feasible", "cost": 1.0, "bound": None,
             "meetings": [[0, 1], [0, 2], [0, 3], [0, 4]], "runtime_s": 0.1, "seed": 0,
             "time_limit_s": 1.0},
        ]
        self.count = 0

    def _fresh(self, suffix: str) -> str:
        self.count += 1
        return f"case{self.count}{suffix}"

    def instance_case(self) -> Case:
        text = _text_of(_mutate_doc(self.instance_doc, self.rng), self.rng)
        path = _write(self.folder, self._fresh(".json"), text)
        command = [["info", path], ["info", path, "--json"],
                   ["solve", path, "--problem", "no-propagation", "--solver", "greedy",
                    "--time-limit", "5", "--json"],
                   ["solve", path, "--problem", "propagation", "--solver", "greedy",
                    "--time-limit", "5"],
                   ["verify", path, str(self.folder / "good-solution.json")],
                   ["run", "--instances", path, "--solvers", "greedy", "--problem",
                    "no-propagation", "--workers", "1", "--no-progress", "--no-report",
                    "--results", str(self.folder / self._fresh("-results"))],
                   ][int(self.rng.integers(6))]
        return Case("instance file", command)

    def solution_case(self) -> Case:
        doc = self.solution_docs[int(self.rng.integers(len(self.solution_docs)))]
        text = _text_of(_mutate_doc(doc, self.rng), self.rng)
        path = _write(self.folder, self._fresh(".json"), text)
        problem = ["--problem", "no-propagation"] if self.rng.random() < 0.5 else []
        return Case("solution file", ["verify", self.good_instance, path, *problem, "--json"])

    def cli_case(self) -> Case:
        inst = self.good_instance
        out = str(self.folder / self._fresh(""))
        templates = [
            (["solve", inst, "--problem", "no-propagation", "--solver", "greedy", "--json"],
             ["--time-limit", "--seed"]),
            (["generate", "--family", "clustered", "--out-dir", out], ["--n", "--count", "--seed"]),
            (["generate", "--family", "clustered", "--n", "6", "-o", out + ".json"],
             ["--option clusters=", "--option spread=", "--seed"]),
            (["plot-instance", inst, "-o", out + ".png"], ["--dpi"]),
            (["run", "--instances", inst, "--solvers", "greedy", "--results", out,
              "--no-progress", "--no-report", "--workers", "1", "--problem", "no-propagation"],
             ["--time-limit", "--grace", "--schedule-seed", "--seeds", "--workers",
              "--threads", "--memory-limit"]),
            (["check-solver", "greedy", "--quick", "--check", "protocol"],
             ["--check-time-limit", "--memory-limit"]),
        ]
        base, flags = templates[int(self.rng.integers(len(templates)))]
        argv = list(base)
        for flag in self.rng.choice(flags, size=int(self.rng.integers(1, len(flags) + 1)),
                                    replace=False):
            value = NUMBERS[int(self.rng.integers(len(NUMBERS)))]
            if flag.endswith("="):
                argv += [flag.split()[0], flag.split()[1] + value]
            else:
                argv += [flag, value]
        if self.rng.random() < 0.1 and argv[0] == "run":
            argv[argv.index("--instances") + 1] = ""
        return Case("command line", argv)

    def next_case(self) -> Case:
        roll = self.rng.random()
        if roll < 0.45:
            return self.instance_case()
        if roll < 0.7:
            return self.solution_case()
        return self.cli_case()


def _strict_json(text: str) -> None:
    def refuse(name: str) -> None:
        raise ValueError(f"non-JSON number {name}")

    json.loads(text, parse_constant=refuse)


def run_case(case: Case) -> str:
    """Run one case in this process; '' when it kept the rule, else what went wrong."""
    from orderbench.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            status = main(case.argv)
        except SystemExit as exc:  # argparse's own usage errors
            status = exc.code if isinstance(exc.code, int) else 2
        except BaseException as exc:  # noqa: BLE001 - exactly what the fuzzer looks for
            return f"traceback: {type(exc).__name__}: {exc}".replace("\n", " ")[:300] + (
                " | " + traceback.format_exc().splitlines()[-3].strip())
    if "Traceback" in err.getvalue():
        return "a traceback on stderr: " + err.getvalue().strip().splitlines()[-1][:200]
    # A refusal says why: an error line on stderr (or, for ``verify``, the verdict on stdout).
    if status != 0 and not (err.getvalue().strip() or out.getvalue().strip()):
        return f"exit status {status} without a message"
    if out.getvalue().strip() and "--json" in case.argv:
        try:
            _strict_json(out.getvalue())
        except ValueError as exc:
            return f"--json printed invalid JSON ({exc})"
    return ""


def fuzz(time_budget_s: float, seed: int, case_timeout_s: float,
         log: Callable[[str], None]) -> tuple[Counter[str], list[Failure]]:
    """Run cases until the budget is spent; returns cases per target and the failures."""
    logging.disable(logging.CRITICAL)  # solver log lines are not what is checked
    rng = np.random.default_rng(seed)
    tried: Counter[str] = Counter()
    failures: list[Failure] = []
    with tempfile.TemporaryDirectory(prefix="orderbench-fuzz-") as tmp:
        folder = Path(tmp)
        fuzzer = Fuzzer(folder, rng)
        (folder / "good-solution.json").write_text("[[0, 1], [0, 2], [0, 3], [0, 4]]")
        end = time.monotonic() + time_budget_s
        while time.monotonic() < end:
            case = fuzzer.next_case()
            shown = " ".join(map(repr, case.argv))[:300]
            log(f"case {sum(tried.values()) + 1}: {case.target}: {shown}")
            faulthandler.dump_traceback_later(case_timeout_s, exit=True)
            try:
                what = run_case(case)
            finally:
                faulthandler.cancel_dump_traceback_later()
            tried[case.target] += 1
            if what:
                failures.append(Failure(case.target, case.argv, what))
                print(f"FAIL {case.target}: {what}\n  argv: {case.argv!r}"[:1000], file=sys.stderr)
    return tried, failures


def _table(tried: Counter[str], failures: list[Failure], seed: int, budget_s: float) -> str:
    bad = Counter(f.target for f in failures)
    lines = [f"# fuzz_inputs: seed {seed}, budget {budget_s:g} s", "",
             "| target | cases | failures |", "|---|---:|---:|"]
    for target in sorted(tried):
        lines.append(f"| {target} | {tried[target]} | {bad[target]} |")
    lines.append(f"| all | {sum(tried.values())} | {len(failures)} |")
    if failures:
        lines += ["", "## Failures", ""]
        lines += [f"- {f.target}: {f.what} (argv {f.argv!r})"[:600] for f in failures]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--time-budget", type=float, default=60.0, metavar="S",
                        help="stop starting new cases after S seconds (default 60)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the mutations (default 0)")
    parser.add_argument("--case-timeout", type=float, default=120.0, metavar="S",
                        help="a case running longer is a hang: the process ends with its "
                             "stack (default 120)")
    parser.add_argument("--verbose", action="store_true", help="print each case before it runs")
    add_output_arguments(parser, "fuzz_inputs.md")
    args = parser.parse_args(argv)
    paths = output_paths(args)
    def log(line: str) -> None:
        if args.verbose:
            print(line, file=sys.stderr, flush=True)

    tried, failures = fuzz(args.time_budget, args.seed, args.case_timeout, log)
    table = _table(tried, failures, args.seed, args.time_budget)
    print(table)
    write_table(paths, table)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
