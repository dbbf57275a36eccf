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
from typing import Sequence

from orderbench.errors import OrderbenchError

#: Sub-command modules, in the order their commands are listed by ``--help``.
COMMAND_MODULES: tuple[str, ...] = (
    "orderbench.cli.instances",
    "orderbench.cli.solving",
    "orderbench.cli.reference",
    "orderbench.cli.check",
    "orderbench.cli.benchmark",
    "orderbench.cli.tsplib",
    "orderbench.cli.systems",
)


def build_parser() -> argparse.ArgumentParser:
    from orderbench import __version__

    parser = argparse.ArgumentParser(
        prog="orderbench",
        description="Benchmark suite for information passing among uniformly controlled agents.",
    )
    parser.add_argument("--version", action="version", version=f"orderbench {__version__}")
    parser.add_argument("-v", "--verbose", action="count", default=0,
                        help="more log output (-v info, -vv debug)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status (tests call this directly)."""
    parser = build_parser()
    args = parser.parse_args(argv)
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
        print("orderbench: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0


def fail(message: str, status: int = 2) -> int:
    """Print one error line and return the status, for commands' own checks."""
    print(f"orderbench: error: {message}", file=sys.stderr)
    return status
