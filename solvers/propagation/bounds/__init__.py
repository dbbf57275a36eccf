"""Certified lower bounds for the propagation problem (the ``lower-bound`` solver).

Each module derives one relaxation and says why it is valid:

``simple``
    farthest cluster, ``max_j min_i ||u_ij||`` (the baseline);
``neighbour_tree``
    a spanning tree of agents priced by its meetings' path neighbours, with Held-Karp
    style multipliers on "a point is the neighbour of at most two met points";
``groups``
    the exact DP on an instance whose informees are merged into r groups (the first
    meeting into each group keeps the precedence between groups);
``lagrangian``
    the step-indexed (q-path) relaxation with one multiplier per cluster;
``threshold``
    ``exact-bounded``'s sparse DP run with targets below the optimum: each sweep in
    which nothing survives proves its target (n <= 60; the best bound wherever it runs);
``priced_groups``
    the group DP keeping every meeting, with Lagrangian prices on "each agent informed
    once" (a measured candidate, not used by the solver: too slow beyond n = 20).

:mod:`.solver` runs them after a local search and reports their maximum;
:mod:`.candidates` holds the flat candidate-meeting arrays and neighbour lists they share.
"""
