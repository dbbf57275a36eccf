"""Certified lower bounds for the propagation problem (the ``lower-bound`` solver).

See :mod:`.simple` (farthest cluster, neighbour tree) and :mod:`.lagrangian` (step-indexed
Lagrangian / q-path relaxation) for each derivation; :mod:`.solver` keeps their maximum.
"""
