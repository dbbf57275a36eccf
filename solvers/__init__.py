"""The built-in solvers of orderbench.

``BUILTIN_SOLVERS`` maps each registered name to the classes (``module:Class``) that carry
it; one name may serve both problems with one class per problem (``milp``, ``greedy``, ...).
The registry (:mod:`orderbench.registry`) imports a class only when it is asked for.

Layout:

- ``solvers/tsp/``: the TSP core on a cost matrix (open path from a fixed start, closed tour);
- ``solvers/no_propagation/``: problem A solvers built on that core (SPEC 2);
- ``solvers/propagation/``: problem B solvers (SPEC 3).
"""

BUILTIN_SOLVERS: dict[str, list[str]] = {}
