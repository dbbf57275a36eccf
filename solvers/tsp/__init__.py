"""A small TSP core on a symmetric float64 distance matrix.

Two problems: the closed tour, and the open path from a fixed start that may end anywhere
(problem A of SPEC 2).  Modules, one job each:

- :mod:`~solvers.tsp.tours`: lengths, the dummy-node reduction from paths to tours, results;
- :mod:`~solvers.tsp.held_karp`: exact dynamic programming for n <= 16;
- :mod:`~solvers.tsp.construct`: nearest neighbour and cheapest insertion;
- :mod:`~solvers.tsp.local_search`: iterated 2-opt + Or-opt with neighbour lists (numba);
- :mod:`~solvers.tsp.milp`: exact LP cutting planes, reduced-cost fixing, MILP (PuLP);
- :mod:`~solvers.tsp.cuts`, :mod:`~solvers.tsp.separation`: its cut pool and separation;
- :mod:`~solvers.tsp.routing`: OR-Tools routing with integer-scaled costs;
- :mod:`~solvers.tsp.tsplib`: TSPLIB ``.tsp`` files (EUC_2D) and published optima.

Every function takes the start node as ``start`` (``None`` for a closed tour) and returns a
:class:`~solvers.tsp.tours.TspResult` whose length is recomputed in float64.
"""
