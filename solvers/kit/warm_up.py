"""Warming a solver's compiled kernels up by solving tiny instances, untimed.

:meth:`orderbench.solver_api.BaseSolver.warm_up` must leave nothing for a timed solve to
compile.  Calling each kernel directly ties the hook to the kernels' signatures; solving a
tiny instance with options that switch the large-n code paths on (for example an engine
that normally starts at n = 150) reaches them through the solver's own code instead.

One solve is not always enough: on an empty numba cache the first kernel's compilation can
outlast the warm-up solve's time limit, so the kernels after it are never called.  So
:func:`warm_up_by_solving` repeats the solve until one compiles nothing new
(:mod:`orderbench.testing.jit` counts the signatures), at most ``max_rounds`` times.
With a warm cache that is two short solves.
"""

from __future__ import annotations

import logging

from orderbench.problems import ProblemKind, make_problem
from orderbench.progress import Progress
from orderbench.stopping import StoppingRules

log = logging.getLogger(__name__)

#: Time limit of one warm-up solve: long enough to pass every phase once on a warm cache.
WARM_UP_SOLVE_S = 2.0
#: Most warm-up solves per call (each compiles at least one kernel more than the last).
MAX_WARM_UP_ROUNDS = 6


def warm_up_by_solving(solver: object, kind: ProblemKind | str, *, n: int = 12,
                       family: str = "uniform", stall_iterations: int = 3,
                       time_limit_s: float = WARM_UP_SOLVE_S,
                       max_rounds: int = MAX_WARM_UP_ROUNDS) -> int:
    """Solve a generated instance (``family``, ``n``, seed 0) with ``solver`` until a solve
    compiles no new kernel signature; returns the number of solves.

    Each solve stops after ``stall_iterations`` iterations without improvement (the
    anytime contract's stopping rule, docs/spec.md §10.3) or at ``time_limit_s``.
    """
    # Imported here: the kit sits below the generator and the testing package.
    from orderbench.generate import generate
    from orderbench.testing.jit import compiled_signatures, new_compilations

    problem = make_problem(generate(family, n, seed=0), str(ProblemKind(kind)))
    for rounds in range(1, max_rounds + 1):
        before = compiled_signatures()
        solver.solve(problem, time_limit_s=time_limit_s, seed=0,  # type: ignore[attr-defined]
                     progress=Progress(stopping=StoppingRules(
                         no_improvement_iterations=stall_iterations)))
        compiled = new_compilations(before, compiled_signatures())
        if not compiled:
            return rounds
        log.debug("warm-up solve %d of %s compiled %s", rounds, type(solver).__name__,
                  sorted(compiled))
    return max_rounds
