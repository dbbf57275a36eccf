"""Solvers of problem B, information passing with propagation (SPEC 3).

A solution is a sequence of n - 1 meetings ``(informer, informee)`` whose informers are
already informed; its cost is the length of the input polyline through the meeting points.

Solvers
-------
``milp`` (:mod:`.milp`)
    Exact: a GTSP-path MILP over candidate meetings with cluster order variables, PuLP
    with CBC or HiGHS.
``exact-dp`` (:mod:`.exact_dp`)
    Exact: dynamic programming over (informed set, current meeting point), compiled with
    numba, pruned by a heuristic upper bound and an admissible lower bound.
``gtsp`` (:mod:`.gtsp`)
    The generalized-TSP reduction solved by OR-Tools routing (one disjunction per cluster,
    precedence as model constraints), repaired and polished by exact informer choice.
``greedy`` / ``greedy-lookahead`` (:mod:`.greedy`)
    Nearest meeting point that informs someone new; the look-ahead variant also weighs the
    best next leg.
``local-search`` (:mod:`.local_search`)
    Iterated local search on the informee order, every order scored exactly by the layered
    best-informer shortest path (:mod:`.layered`).
``lower-bound`` (:mod:`.bounds`)
    Certified lower bounds at any n (the best of four relaxations) beside a local-search
    solution.
"""
