"""Instance commands: ``generate``, ``info``, ``verify``, ``plot-instance``."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    """Filled by the foundation work (generate, info, verify, plot-instance)."""
