"""The flags every command spells the same way, and the parser that suggests corrections.

Conventions (as in pandas' and pytest's command lines, and PyVRP's ``pyvrp`` script):

- ``-o/--output PATH`` is where a command writes: a file when it writes one, a directory
  when it writes several.  The spellings older releases used (``--out``, ``--out-dir``,
  ``--output-dir``) are accepted as hidden aliases.
- ``--problem`` takes ``no-propagation`` / ``propagation`` or the docs' names ``A`` / ``B``.
- ``--solver NAME`` names a solver; ``run`` takes it repeatedly or as a comma list
  (``--solvers`` is its hidden alias).
- ``--time-limit S`` defaults to the harness's 10 s everywhere.
- Data (tables, JSON, file lists) goes to stdout; messages go to stderr.
"""

from __future__ import annotations

import argparse
import difflib
import re
import sys
from typing import NoReturn

from orderbench.problems import PROBLEM_KINDS

#: The docs call the problems A and B (docs/spec.md §2, §3).
PROBLEM_ALIASES: dict[str, str] = {"a": "no-propagation", "b": "propagation"}

#: Spellings of ``--output`` that earlier releases used; parsed, not shown in ``--help``.
OUTPUT_ALIASES: tuple[str, ...] = ("--out", "--out-dir", "--output-dir")


def problem_kind(text: str) -> str:
    """A ``--problem`` value: a problem name, or ``A`` / ``B`` as the docs call them."""
    name = PROBLEM_ALIASES.get(text.strip().lower(), text.strip())
    if name not in PROBLEM_KINDS:
        raise argparse.ArgumentTypeError(
            f"unknown problem {text!r} (choose from {', '.join(PROBLEM_KINDS)}, or A / B)")
    return name


def add_problem_argument(parser: argparse.ArgumentParser, **kwargs: object) -> None:
    """``--problem`` accepting the problem names and their letters."""
    kwargs.setdefault("metavar", "{no-propagation,propagation}")
    parser.add_argument("--problem", type=problem_kind, **kwargs)  # type: ignore[arg-type]


def add_output_argument(parser: argparse.ArgumentParser | argparse._ActionsContainer,
                        *, help: str, metavar: str = "PATH", **kwargs: object) -> None:
    """``-o/--output`` with the old spellings as hidden aliases of the same destination."""
    dest = kwargs.pop("dest", "output")
    parser.add_argument("-o", "--output", dest=dest, metavar=metavar, help=help,
                        **kwargs)  # type: ignore[arg-type]
    kwargs.pop("required", None)
    parser.add_argument(*OUTPUT_ALIASES, dest=dest, metavar=metavar, help=argparse.SUPPRESS,
                        **kwargs)  # type: ignore[arg-type]


class SuggestingParser(argparse.ArgumentParser):
    """An argument parser whose errors suggest the closest spelling ("did you mean").

    Unknown options, invalid choices and unknown commands get the closest known word,
    and every error is reported with the usage of the (sub-)command it belongs to.
    """

    def error(self, message: str) -> NoReturn:
        hint = self._suggestion(message)
        self.print_usage(sys.stderr)
        self.exit(2, f"{self.prog}: error: {message}{hint}\n")

    def _known_options(self) -> list[str]:
        # Suggest only what --help shows: the hidden aliases are for old command lines.
        return [s for a in self._actions for s in a.option_strings
                if a.help is not argparse.SUPPRESS]

    def _suggestion(self, message: str) -> str:
        m = re.search(r"invalid choice: '([^']*)' \(choose from (.*)\)", message)
        if m:
            listed = m.group(2)
            choices = re.findall(r"'([^']*)'", listed) or [c.strip() for c in listed.split(",")]
            close = difflib.get_close_matches(m.group(1), choices, n=1)
            return f"; did you mean {close[0]!r}?" if close else ""
        m = re.search(r"unrecognized arguments: (.*)", message)
        if m:
            for word in m.group(1).split():
                if word.startswith("-"):
                    close = difflib.get_close_matches(word.split("=")[0],
                                                      self._known_options(), n=1)
                    if close:
                        return f"; did you mean {close[0]!r}?"
        return ""
