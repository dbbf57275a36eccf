"""Packaging: every package folder is installed, under the project's namespace only."""

from __future__ import annotations

import json
import subprocess
import sys
import tomllib
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[1]


def _declared_packages() -> set[str]:
    config = tomllib.loads((REPO_ROOT / "pyproject.toml").read_text())
    return set(config["tool"]["setuptools"]["packages"])


def _package_folders() -> set[str]:
    """Import names of every folder with an __init__.py (solvers/ maps to orderbench.solvers)."""
    names = set()
    for top, prefix in (("orderbench", "orderbench"), ("solvers", "orderbench.solvers")):
        for init in (REPO_ROOT / top).rglob("__init__.py"):
            parts = init.parent.relative_to(REPO_ROOT / top).parts
            names.add(".".join((prefix, *parts)))
    return names


def test_every_package_folder_is_declared():
    """A new subpackage that pyproject.toml does not list would be missing from a wheel."""
    assert _package_folders() == _declared_packages()


def test_the_solvers_are_installed_under_orderbench(tmp_path):
    """The built-in solvers import as orderbench.solvers; the install claims no 'solvers'.

    Run outside the repository, where the working directory cannot put solvers/ on the path.
    """
    code = ("import importlib.util as u, json; "
            "s = u.find_spec('orderbench.solvers.tsp.milp'); t = u.find_spec('solvers'); "
            "print(json.dumps([s.origin, None if t is None else t.origin]))")
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True,
                         text=True, check=True).stdout
    milp_origin, solvers_origin = json.loads(out)
    assert Path(milp_origin) == REPO_ROOT / "solvers" / "tsp" / "milp.py"
    assert solvers_origin is None or REPO_ROOT not in Path(solvers_origin).parents
