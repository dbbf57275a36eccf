"""The solver kit: the plumbing every built-in solver shares, one job per module.

Solvers of both problems need the same few services, and before this kit each class or
engine carried its own copy (with drifting defaults).  Each service now has exactly one
implementation:

- :mod:`.deadline`: :class:`~.deadline.Deadline`, the wall-clock budget of one solve on a
  monotonic clock (remaining time, expiry, sub-deadlines for a stage of the solve);
- :mod:`.seeding`: how a solve's integer ``seed`` becomes a ``numpy.random.Generator``, and
  the seed handed to a third-party library (CBC, HiGHS, LKH) derived from it;
- :mod:`.integer_costs`: scaling float costs to integers for libraries that need them
  (OR-Tools routing, LKH), with a stated bound on the relative error of a whole path;
- :mod:`.mip`: the MIP backends (:class:`~.mip.MipBackend`), ``"auto"`` resolution,
  availability checks and the relative MIP gap asked of every backend;
- :mod:`.pulp_backends`: running a PuLP model on a backend (CBC with its log parsed for the
  proven bound, HiGHS with a MIP start) under one settings object;
- :mod:`.highs_start`: PuLP's HiGHS interface with a MIP start, silenced;
- :mod:`.silence`: discarding what C libraries write to standard output;
- :mod:`.cbc_log`: the proven lower bound in a CBC log;
- :mod:`.options`: validation of solver options with one-line ``ValueError`` messages naming
  the solver and the option.

The kit sits on the solvers' floor: it imports nothing from the solvers and nothing above
:mod:`orderbench.solver_api`.
"""
