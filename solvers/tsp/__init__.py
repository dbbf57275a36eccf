"""A small TSP core on a symmetric float64 distance matrix.

Two problems: the closed tour, and the open path from a fixed start that may end anywhere
(problem A of docs/spec.md §2).  Modules, one job each:

- :mod:`~orderbench.solvers.tsp.tours`: lengths, the dummy-node reduction from paths to tours, results;
- :mod:`~orderbench.solvers.tsp.held_karp`: exact dynamic programming for n <= 16;
- :mod:`~orderbench.solvers.tsp.construct`: nearest neighbour and cheapest insertion;
- :mod:`~orderbench.solvers.tsp.local_search`: iterated 2-opt + Or-opt with neighbour lists (numba);
- :mod:`~orderbench.solvers.tsp.milp`: exact LP cutting planes, reduced-cost fixing, MILP (PuLP);
- :mod:`~orderbench.solvers.tsp.branch_and_cut`: exact branch-and-cut (root LP with pricing in
  :mod:`~orderbench.solvers.tsp.root_lp`, SCIP tree in :mod:`~orderbench.solvers.tsp.scip_tree`);
- :mod:`~orderbench.solvers.tsp.cuts`, :mod:`~orderbench.solvers.tsp.separation`: its cut pool and separation;
- :mod:`~orderbench.solvers.tsp.routing`: OR-Tools routing with integer-scaled costs;
- :mod:`~orderbench.solvers.tsp.tsplib`: TSPLIB ``.tsp`` files (EUC_2D) and published optima.

Every function takes the start node as ``start`` (``None`` for a closed tour) and returns a
:class:`~orderbench.solvers.tsp.tours.TspResult` whose length is recomputed in float64.
"""
