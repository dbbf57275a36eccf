"""Instance commands: ``generate``, ``info``, ``verify``, ``plot-instance``."""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from orderbench.errors import OrderbenchError
from orderbench.problems import PROBLEM_KINDS


class _DirectoryPath(str):
    """A ``generate`` output path given with the directory flag (``--out-dir``)."""


def _as_directory(text: str) -> str:
    return _DirectoryPath(text)


def _output_is_directory(output: str) -> bool:
    """``-o`` names a directory unless it names a ``.json`` file (or came as ``--out-dir``)."""
    return isinstance(output, _DirectoryPath) or Path(output).is_dir() or \
        Path(output).suffix.lower() != ".json"


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``generate``, ``info``, ``verify`` and ``plot-instance`` sub-commands."""
    from orderbench.cli.conventions import add_problem_argument
    from orderbench.generate import FAMILIES

    g = sub.add_parser(
        "generate", help="write seeded instances of a family",
        description="Write seeded instance files (docs/spec.md §4). The same family, n, seed and "
        "options give a byte-identical file on any machine. An existing file with other "
        "content is never overwritten without --force.")
    g.add_argument("--family", required=True, choices=tuple(FAMILIES))
    g.add_argument("--n", type=int, default=None,
                   help="number of agents (default: the family's default)")
    g.add_argument("--seed", type=int, default=0, help="first seed (default 0)")
    g.add_argument("-o", "--output", metavar="PATH", default=None,
                   help="FILE.json: write one instance to it; any other path is a directory: "
                        "write DIR/<name>.json (name from the generator)")
    # Earlier releases' spelling of the directory form, kept as a hidden alias.
    g.add_argument("--out-dir", "--output-dir", dest="output", metavar="DIR",
                   type=_as_directory, help=argparse.SUPPRESS)
    g.add_argument("--count", type=int, default=1, metavar="K",
                   help="with a directory: K instances, seeds S..S+K-1 (default 1)")
    g.add_argument("--option", action="append", default=[], metavar="KEY=VALUE",
                   help="family parameter (JSON value), may repeat: clusters, spread "
                   "(clustered), band_rad (near-parallel), radius (ring), jitter (paper)")
    g.add_argument("--force", action="store_true",
                   help="overwrite existing files whose content differs")
    g.set_defaults(func=cmd_generate)

    i = sub.add_parser(
        "info", help="describe instance files",
        description="Size, provenance, content hash and conditioning of instance files: "
        "the smallest orientation gap, the largest |u_ij|, the pairs that cannot meet and "
        "which problems are feasible.")
    i.add_argument("files", nargs="+", metavar="FILE", help="instance file(s)")
    i.add_argument("--json", action="store_true",
                   help="print one JSON object per file (JSON Lines)")
    i.set_defaults(func=cmd_info)

    v = sub.add_parser(
        "verify", help="check a solution and recompute its cost",
        description="Check a meeting sequence against every rule of docs/spec.md §8 and print the "
        "cost recomputed by the independent verifier. Exit status 0 when valid, 1 when a "
        "rule is broken (the rule and step are named), 2 when a file cannot be read.")
    v.add_argument("instance", metavar="INSTANCE", help="instance file (docs/spec.md §4)")
    v.add_argument("solution", metavar="SOLUTION",
                   help="solve-result JSON (docs/spec.md §5; only 'meetings' is needed) or a bare "
                   "JSON list of [informer, informee] pairs")
    add_problem_argument(v, default=None,
                         help="problem to check against, A or B accepted (default: the "
                              "solution file's 'problem')")
    v.add_argument("--json", action="store_true", help="print the verdict as JSON")
    v.set_defaults(func=cmd_verify)

    p = sub.add_parser(
        "plot-instance", help="draw an instance: workspace and input space",
        description="Draw the agents with their headings in the workspace and the meeting "
        "points u_ij in input space, side by side; optionally a solution's input path.")
    p.add_argument("file", metavar="FILE", help="instance file")
    p.add_argument("-o", "--output", required=True, metavar="OUT",
                   help="output image: .png, .svg or .pdf")
    p.add_argument("--solution", metavar="SOLUTION", default=None,
                   help="also draw this solution's input polyline and the agents' paths")
    p.add_argument("--dpi", type=int, default=150, help="resolution of .png output (default 150)")
    p.set_defaults(func=cmd_plot_instance)


# --- generate -------------------------------------------------------------------------


@dataclass(frozen=True)
class _PlannedFile:
    path: Path
    text: str
    name: str
    n: int
    state: str  # "new", "unchanged" or "overwrite"


def _plan(path: Path, text: str, name: str, n: int, force: bool) -> _PlannedFile:
    if path.is_dir():
        raise OrderbenchError(f"{path}: is a directory")
    if not path.exists():
        return _PlannedFile(path, text, name, n, "new")
    try:
        same = path.read_bytes() == text.encode("utf-8")
    except OSError as exc:
        raise OrderbenchError(f"{path}: exists and cannot be read ({exc.strerror})") from None
    if same or _same_but_reference(path, text):
        return _PlannedFile(path, text, name, n, "unchanged")
    if not force:
        raise OrderbenchError(f"{path}: exists with other content; not overwritten "
                              "(use --force to replace it)")
    return _PlannedFile(path, text, name, n, "overwrite")


def _same_but_reference(path: Path, text: str) -> bool:
    """The file is the generated instance plus reference values (``orderbench reference``
    adds them); regenerating keeps them rather than calling the file different."""
    try:
        existing = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    if not isinstance(existing, dict):
        return False
    existing.pop("reference", None)
    return existing == json.loads(text)


def cmd_generate(args: argparse.Namespace) -> int:
    """Generate instances; every target is checked before any file is written."""
    from orderbench.generate import generate
    from orderbench.instance_io import atomic_write_text, dumps_instance

    if args.count < 1:
        raise OrderbenchError(f"--count must be >= 1, got {args.count}")
    from orderbench.cli import arguments as arg

    arg.check_int(args.count, "--count", minimum=1, maximum=arg.MAX_GENERATE_COUNT)
    if args.output is None:
        raise OrderbenchError("generate needs -o FILE.json or -o DIR (where to write)")
    to_directory = _output_is_directory(args.output)
    if not to_directory and args.count != 1:
        raise OrderbenchError(f"--count {args.count} needs a directory for -o "
                              f"({args.output} names one .json file)")
    if args.seed < 0:
        raise OrderbenchError(f"--seed must be >= 0, got {args.seed}")
    arg.check_int(args.seed, "--seed", minimum=0, maximum=arg.MAX_SEED - args.count)
    from orderbench.cli.solving import parse_options

    options = parse_options(args.option, bare_strings=False)
    planned = []
    for seed in range(args.seed, args.seed + args.count):
        try:
            instance = generate(args.family, args.n, seed, **options)
        except ValueError as exc:
            raise OrderbenchError(str(exc)) from None
        if not to_directory:
            path = Path(args.output)
        else:
            path = Path(args.output) / f"{instance.name}.json"
        planned.append(_plan(path, dumps_instance(instance), instance.name, instance.n, args.force))
    for item in planned:
        if item.state != "unchanged":
            try:
                atomic_write_text(item.path, item.text)
            except OSError as exc:
                raise OrderbenchError(f"{item.path}: cannot be written ({exc.strerror})") from None
        verb = {"new": "wrote", "overwrite": "overwrote", "unchanged": "unchanged"}[item.state]
        print(f"{verb:<9} {item.path}  ({item.name}, n = {item.n})")
    return 0


# --- info -----------------------------------------------------------------------------


def instance_summary(path: str | Path) -> dict[str, Any]:
    """Everything ``orderbench info`` reports about one file, as a JSON-ready dict."""
    from orderbench.instance_io import file_sha256, read_instance
    from orderbench.problems import make_problem

    instance = read_instance(path)
    feasible = {}
    for kind in PROBLEM_KINDS:
        problem = make_problem(instance, kind)
        feasible[kind] = {"feasible": problem.is_feasible(), "reason": problem.infeasibility_reason()}
    cond = instance.conditioning().to_dict()
    return {
        "file": str(path),
        "name": instance.name,
        "n": instance.n,
        "family": instance.meta.get("family"),
        "meta": instance.meta,
        "file_sha256": file_sha256(path),
        "content_sha256": instance.content_sha256(),
        "conditioning": cond,
        "problems": feasible,
        "reference": instance.reference,
    }


def _pair(p: list[int] | None) -> str:
    return "" if p is None else f" (agents {p[0]}, {p[1]})"


def _pair_list(pairs: list[list[int]], shown: int = 10) -> str:
    if not pairs:
        return "none"
    text = ", ".join(f"{i}-{j}" for i, j in pairs[:shown])
    return text + (f", ... ({len(pairs)} in all)" if len(pairs) > shown else "")


def _format_summary(s: dict[str, Any]) -> str:
    from orderbench.instance import CONDITIONING_MAX_N

    c = s["conditioning"]
    meta = s["meta"]
    lines = [f"{s['name']}  ({s['file']})"]
    rows: list[tuple[str, str]] = [("agents (n)", str(s["n"]))]
    prov = [f"seed {meta['seed']}"] if "seed" in meta else []
    if "generator" in meta:
        prov.append(str(meta["generator"]))
    if "options" in meta:
        prov.append(json.dumps(meta["options"], sort_keys=True))
    rows.append(("family", f"{s['family'] or '-'}" + (f" ({', '.join(prov)})" if prov else "")))
    rows.append(("file sha256", s["file_sha256"]))
    rows.append(("content sha256", s["content_sha256"]))
    gap = c["smallest_orientation_gap_rad"]
    rows.append(("smallest orientation gap",
                 "-" if gap is None else f"{gap:.6g} rad{_pair(c['smallest_orientation_gap_pair'])}"))
    norm = c["largest_meeting_norm"]
    if not c.get("pairs_measured", True):
        rows[-1] = ("smallest orientation gap", rows[-1][1] if gap is not None
                    else f"not measured (n > {CONDITIONING_MAX_N}; no pair within the tolerance)")
        rows.append(("largest |u_ij|", f"not measured (n > {CONDITIONING_MAX_N} agents)"))
    else:
        rows.append(("largest |u_ij|",
                     "-" if norm is None else f"{norm:.6g}{_pair(c['largest_meeting_norm_pair'])}"))
    rows.append(("pairs that cannot meet", _pair_list(c["cannot_meet"])))
    if c["colocated"]:
        rows.append(("co-located pairs", _pair_list(c["colocated"]) + " (degenerate: meet at u = 0)"))
    for kind, f in s["problems"].items():
        rows.append((kind, "feasible" if f["feasible"] else f"infeasible: {f['reason']}"))
    for kind, ref in sorted(s["reference"].items()):
        rows.append((f"reference {kind}", json.dumps(ref, sort_keys=True)))
    width = max(len(k) for k, _ in rows)
    lines += [f"  {k:<{width}}  {v}" for k, v in rows]
    return "\n".join(lines)


def cmd_info(args: argparse.Namespace) -> int:
    """Print the summary of each file (all files are read before anything is printed)."""
    summaries = [instance_summary(f) for f in args.files]
    for k, s in enumerate(summaries):
        if args.json:
            print(json.dumps(s, allow_nan=False))
        else:
            print(("\n" if k else "") + _format_summary(s))
    return 0


# --- verify ---------------------------------------------------------------------------


def check_solution_is_for(doc: dict[str, Any], instance: Any, solution_path: str,
                          instance_path: str) -> None:
    """Refuse a result written for another instance with another number of agents (it
    is the wrong file, not a broken solution: say that, not ``wrong-length``); warn when
    only the name differs.

    Raises
    ------
    OrderbenchError
        The result names another instance and has a different number of meetings.
    """
    if doc.get("instance") in (None, instance.name):
        return
    meetings = doc.get("meetings")
    if isinstance(meetings, list) and len(meetings) != instance.n - 1:
        raise OrderbenchError(
            f"{solution_path}: a solution of instance {doc['instance']!r} "
            f"({len(meetings) + 1} agents), not of {instance.name!r} ({instance_path}, "
            f"{instance.n} agents)")
    print(f"orderbench: warning: {solution_path} is for instance {doc['instance']!r}, "
          f"not {instance.name!r}", file=sys.stderr)


def cmd_verify(args: argparse.Namespace) -> int:
    """Verify a solution file against an instance; exit 1 on a broken rule."""
    from orderbench.instance_io import read_instance, read_solution_document
    from orderbench.verify import InvalidSolutionError, verify

    instance = read_instance(args.instance)
    doc = read_solution_document(args.solution)
    problem = args.problem or doc.get("problem")
    if problem is None:
        raise OrderbenchError(f"{args.solution}: no 'problem' field; say which with --problem")
    if not isinstance(problem, str) or problem not in PROBLEM_KINDS:
        raise OrderbenchError(f"{args.solution}: field 'problem': unknown problem {problem!r} "
                              f"(choose one of {', '.join(PROBLEM_KINDS)})")
    if args.problem and doc.get("problem") not in (None, args.problem):
        print(f"orderbench: warning: {args.solution} is a {doc['problem']} result; "
              f"checking it as {args.problem}", file=sys.stderr)
    check_solution_is_for(doc, instance, args.solution, args.instance)
    verdict = verify(instance, problem, doc["meetings"])
    if args.json:
        out: dict[str, Any] = {"instance": instance.name, "problem": problem, "valid": verdict.ok,
                               "cost": verdict.cost}
        if verdict.violation is not None:
            v = verdict.violation
            out.update(rule=v.rule, step=v.step, message=v.message)
        print(json.dumps(out, allow_nan=False))
        return 0 if verdict.ok else 1
    if verdict.violation is not None:
        raise InvalidSolutionError(verdict.violation)
    line = (f"valid {problem} solution of {instance.name}: {instance.n - 1} meetings, "
            f"cost {verdict.cost!r}")
    claimed = doc.get("cost")
    if isinstance(claimed, (int, float)) and not isinstance(claimed, bool) and claimed != verdict.cost:
        line += f" (the file says {claimed!r})"
    print(line)
    return 0


# --- plot-instance --------------------------------------------------------------------

def cmd_plot_instance(args: argparse.Namespace) -> int:
    """Draw an instance (and optionally a solution) to an image file."""
    from orderbench.cli.figures import figure_path
    from orderbench.instance_io import read_instance, read_solution_meetings
    from orderbench.plots.instance import save_instance_plot
    from orderbench.solution import Solution
    from orderbench.verify import InvalidSolutionError, verify

    out = figure_path(args.output)
    if args.dpi < 10:
        raise OrderbenchError(f"--dpi must be >= 10, got {args.dpi}")
    from orderbench.cli import arguments as arg

    arg.check_int(args.dpi, "--dpi", minimum=10, maximum=arg.MAX_DPI)
    instance = read_instance(args.file)
    solution = None
    if args.solution is not None:
        meetings = read_solution_meetings(args.solution)
        # Only a valid sequence has a meaningful path; propagation is the weaker rule set.
        verdict = verify(instance, "propagation", meetings)
        if verdict.violation is not None:
            raise InvalidSolutionError(verdict.violation)
        solution = Solution.from_pairs(meetings)
    path = save_instance_plot(instance, out, solution=solution, dpi=args.dpi)
    print(f"wrote {path}")
    return 0
