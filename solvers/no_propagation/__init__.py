"""Problem A solvers (docs/spec.md §2): agent 0 meets every agent, a shortest open TSP path from 0.

Every solver here is a thin :class:`~orderbench.solver_api.BaseSolver` over the TSP core
(:mod:`orderbench.solvers.tsp`): it passes the problem's symmetric distance matrix with the fixed start
0 (the open path; equivalent to the closed tour on ``cost_matrix``, whose ``c_i0 = 0``) and
turns the core's answer into a :class:`~orderbench.solution.SolverResult`.  The same classes
solve closed tours on a plain matrix through :meth:`TspCoreSolver.solve_matrix`, which the
``orderbench tsplib`` command uses.

=====================  =============================================  =========
name                   algorithm                                      kind
=====================  =============================================  =========
``milp``               LP cutting planes + reduced-cost fixing + MILP exact
``branch-and-cut``     root LP with pricing + SCIP tree with cuts     exact
``held-karp``          dynamic programming, n <= 16                   exact
``local-search``       ILS: LK chains + Or-opt, alpha candidates      heuristic
``lkh``                LKH-3 through elkai (optional extra ``lkh``)   heuristic
``ortools``            OR-Tools routing, guided local search          heuristic
``greedy``             nearest neighbour from agent 0                 heuristic
``cheapest-insertion`` cheapest insertion from agent 0                heuristic
=====================  =============================================  =========
"""
