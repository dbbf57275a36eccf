"""The ``orderbench`` command: one sub-command module per job.

Each module in :data:`COMMAND_MODULES` defines ``register(subparsers)``, which adds its
sub-parser(s) and sets ``func`` (a callable taking the parsed arguments and returning an
exit status).  :func:`main` turns every :class:`~orderbench.errors.OrderbenchError` into
one line on stderr and its exit status, never a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys
from collections.abc import Sequence

from orderbench.errors import OrderbenchError

#: Sub-command modules, in the order their commands are listed by ``--help``.
COMMAND_MODULES: tuple[str, ...] = (
    "orderbench.cli.instances",
    "orderbench.cli.library",
    "orderbench.cli.solving",
    "orderbench.cli.reference",
    "orderbench.cli.check",
    "orderbench.cli.benchmark",
    "orderbench.cli.tsplib",
    "orderbench.cli.systems",
    "orderbench.cli.machine",
)


def build_parser() -> argparse.ArgumentParser:
    from orderbench import __version__

    from orderbench.cli.conventions import SuggestingParser

    parser = SuggestingParser(
        prog="orderbench",
        description="Benchmark suite for information passing among uniformly controlled agents.",
    )
    parser.add_argument("--version", action="version", version=f"orderbench {__version__}")
    parser.add_argument("-v", "--verbose", action="count", default=0,
                        help="more log output (-v info, -vv debug)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    parser.set_defaults(_subcommands=sub.choices)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status (tests call this directly)."""
    parser = build_parser()
    args, stray = parser.parse_known_args(argv)
    if stray:
        # Reported by the sub-command's own parser, so the user sees its usage line.
        owner = args._subcommands.get(args.command, parser) if args.command else parser
        owner.error(f"unrecognized arguments: {' '.join(stray)}")
    level = [logging.WARNING, logging.INFO, logging.DEBUG][min(args.verbose, 2)]
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s")
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except OrderbenchError as exc:
        print(f"orderbench: error: {exc}", file=sys.stderr)
        return exc.exit_status
    except KeyboardInterrupt:
        hint = ("; finished jobs are stored: the same command with --resume runs only the "
                "rest" if args.command == "run" else "")
        print(f"orderbench: interrupted{hint}", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0
    except OSError as exc:
        # A path the user gave cannot be read or written (output directory under a file,
        # read-only or missing mount): the operating system's reason, named by its file,
        # on one line, as for every other bad input.
        print(f"orderbench: error: {os_error_message(exc)}", file=sys.stderr)
        return 2


def os_error_message(exc: OSError) -> str:
    """``FILE: reason`` for an operating-system error (the file it names, if any)."""
    reason = exc.strerror or str(exc)
    if isinstance(exc, FileExistsError):
        reason += " and is not a directory"  # mkdir of an output folder that is a file
    names = [str(f) for f in (exc.filename, exc.filename2) if f is not None]
    return f"{' -> '.join(names)}: {reason}" if names else reason


def fail(message: str, status: int = 2) -> int:
    """Print one error line and return the status, for commands' own checks."""
    print(f"orderbench: error: {message}", file=sys.stderr)
    return status
