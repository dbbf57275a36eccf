"""orderbench: a benchmark suite for the ordering problems of uniformly controlled agents.

Agents that all receive one common input ``u``, each in its own frame, meet pairwise at
fixed inputs ``u_ij`` (T. Bretl, *Control of Many Agents Using Few Instructions*).  Passing
information to every agent becomes an ordering problem over those meeting points:

- ``no-propagation``: agent 0 meets everyone (an open TSP path);
- ``propagation``: informed agents pass it on (a generalised TSP path with precedence).

Main entry points: :class:`Instance`, :func:`generate`, :func:`read_instance`,
:func:`make_problem`, :func:`verify`, :func:`solve`, and the ``orderbench`` command.
"""

# Before any kernel module is imported: numba's cache must be keyed on these sources
# (orderbench/jit_cache.py says why).
from orderbench import jit_cache

jit_cache.configure()

from orderbench.errors import InstanceFileError, OrderbenchError
from orderbench.generate import FAMILIES, generate
from orderbench.instance import Instance
from orderbench.instance_io import read_instance, write_instance
from orderbench.problems import (
    PROBLEM_KINDS,
    NoPropagationProblem,
    ProblemKind,
    PropagationProblem,
    make_problem,
)
from orderbench.solution import Solution, SolveRecord, SolverResult, Status
from orderbench.solve import solve
from orderbench.solver_api import BaseSolver, Solver, SolverTags
from orderbench.verify import Verdict, Violation, verify

__version__ = "0.1.0"

__all__ = [
    "FAMILIES", "PROBLEM_KINDS", "BaseSolver", "Instance", "InstanceFileError",
    "NoPropagationProblem", "OrderbenchError", "ProblemKind", "PropagationProblem",
    "Solution", "SolveRecord", "Solver", "SolverResult", "SolverTags", "Status", "Verdict",
    "Violation", "__version__", "generate", "make_problem", "read_instance", "solve",
    "verify", "write_instance",
]
