"""Helpers of the harness tests: the test solvers' file specs and instance files on disk."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from orderbench.generate import generate
from orderbench.instance_io import write_instance

SOLVERS_FILE = Path(__file__).with_name("solvers_for_tests.py")


def spec(cls_name: str) -> str:
    """File spec of a test solver class."""
    return f"{SOLVERS_FILE}:{cls_name}"


def write_instances(directory: Path, sizes: list[int], family: str = "uniform") -> list[Path]:
    """Write one instance per size (seeds differ) and return the files."""
    directory.mkdir(parents=True, exist_ok=True)
    paths = []
    for k, n in enumerate(sizes):
        inst = dataclasses.replace(generate(family, n, seed=k), name=f"{family}-n{n}-s{k}")
        paths.append(write_instance(inst, directory / f"{inst.name}.json"))
    return paths
