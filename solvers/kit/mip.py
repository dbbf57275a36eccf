"""MIP backends: which solver runs a PuLP model, and what ``"auto"`` means.

Every solver named ``milp`` takes ``backend = "auto" | "cbc" | "highs"`` (default
``"auto"``) with the same meaning for both problems:

- ``"cbc"``: COIN-OR CBC, the binary bundled with PuLP;
- ``"highs"``: HiGHS through the ``highspy`` package;
- ``"auto"``: the first installed backend in :data:`AUTO_PREFERENCE`.  CBC comes first
  because it measured faster than HiGHS on both problems' MILPs (the small sparse MILPs
  left over by the TSP cutting planes, and the propagation GTSP model; see
  ``benchmarks/``), so ``"auto"`` runs the same backend the solvers defaulted to before.

:data:`MIP_GAP_REL` is the relative optimality gap asked of every backend, and
:func:`gap_lower_bound` the lower bound a run that reports "optimal" within that gap proves.
"""

from __future__ import annotations

import functools
import warnings
from enum import Enum

import pulp

#: Relative optimality gap asked of the MILP backend.  The backends' defaults (1e-4 for
#: HiGHS) are too loose to reproduce TSPLIB optima exactly.
MIP_GAP_REL = 1e-9


class MipBackend(str, Enum):
    """A MILP solver PuLP can run."""

    CBC = "cbc"
    HIGHS = "highs"


#: The option value that picks a backend by :data:`AUTO_PREFERENCE`.
AUTO = "auto"
#: Every value the ``backend`` option accepts, in the order error messages list them.
BACKEND_CHOICES: tuple[str, ...] = (AUTO, *(b.value for b in MipBackend))
#: The order in which ``"auto"`` tries the backends (see the module docstring).
AUTO_PREFERENCE: tuple[MipBackend, ...] = (MipBackend.CBC, MipBackend.HIGHS)

_INSTALL_HINT = {MipBackend.CBC: "PuLP's bundled CBC binary (or pulp[cbc])",
                 MipBackend.HIGHS: "the highspy package"}


@functools.cache
def backend_available(backend: MipBackend) -> bool:
    """The backend can run here (checked once per process)."""
    try:
        if backend is MipBackend.HIGHS:
            return bool(pulp.HiGHS().available())
        with warnings.catch_warnings():
            # PuLP 3.3 announces that the bundled CBC moves to an extra in PuLP 4.0.
            warnings.simplefilter("ignore", DeprecationWarning)
            return bool(pulp.PULP_CBC_CMD(msg=False).available())
    except (ImportError, OSError, AttributeError, pulp.PulpSolverError):  # a broken install
        return False


def parse_backend(value: object, *, solver: str = "milp") -> MipBackend | None:
    """The backend named by an option value (None for ``"auto"``).

    Raises
    ------
    ValueError
        Naming the option and its choices, if ``value`` is not one of them.
    """
    if isinstance(value, MipBackend):
        return value
    if value == AUTO:
        return None
    for backend in MipBackend:
        if value == backend.value:
            return backend
    raise ValueError(f"{solver}: backend must be one of {', '.join(BACKEND_CHOICES)}, "
                     f"got {value!r}")


def resolve_backend(value: object, *, solver: str = "milp") -> MipBackend:
    """The installed backend to run for an option value.

    Raises
    ------
    ValueError
        If the value is not a backend choice, the named backend is not installed, or
        ``"auto"`` finds none installed.
    """
    wanted = parse_backend(value, solver=solver)
    if wanted is None:
        for backend in AUTO_PREFERENCE:
            if backend_available(backend):
                return backend
        raise ValueError(f"{solver}: backend 'auto' found no MILP solver; install "
                         + " or ".join(_INSTALL_HINT[b] for b in AUTO_PREFERENCE))
    if not backend_available(wanted):
        raise ValueError(f"{solver}: backend {wanted.value!r} needs {_INSTALL_HINT[wanted]}, "
                         "which is not installed")
    return wanted


def gap_lower_bound(objective: float) -> float:
    """The lower bound proven by a run that stopped as optimal at objective ``objective``:
    the optimum is within :data:`MIP_GAP_REL` (relative) of it."""
    return objective - MIP_GAP_REL * abs(objective)
