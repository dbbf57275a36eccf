r"""Time-indexed rows for the branch-and-cut model (``formulation="layered"``).

The arc model of :mod:`.milp_scip_model` cannot tell which prefix of a fractional path
reached which suffix; the precedence it knows comes only from separated cuts.  This module
adds a *layer* (step) index to the same model and links it to the arc variables, so the
LP sees when each agent is informed:

- ``x[k, q]`` (binary): meeting q is step k (0-based, k = 0 .. n - 2).  At k = 0 these are
  the model's ``z_oa`` themselves (the first meeting), so no new column is needed there.
- ``f[k, e]`` (continuous in [0, 1]): arc e = (q, r) of the model is taken from step k to
  step k + 1.
- ``s[k, i]`` (continuous): agent i is informed by the end of step k,
  ``s[k, i] = sum_{k' <= k} sum_{q in C_i} x[k', q]``.

Rows (each holds for every valid sequence, with x, f, s its steps, legs and informed sets):

.. math::

    & \textstyle\sum_q x_{kq} = 1 && \text{one meeting per step} \\
    & \textstyle\sum_{e \text{ out of } q} f_{ke} = x_{kq}\ (k < n - 2),\quad
      \sum_{e \text{ into } r} f_{k-1,e} = x_{kr}\ (k \ge 1) && \text{the legs join the steps} \\
    & \textstyle\sum_k x_{kq} = y_q,\quad \sum_k f_{ke} = z_e && \text{link to the arc model} \\
    & \textstyle\sum_{k' \le k} x_{k'q} \le s_{k-1,i}\quad (q = (i, j),\ i \ne 0)
      && \text{informer first}

The last row is the linear form of the precedence: if meeting (i, j) is used by step k,
agent i was informed at an earlier step.  It is cumulative (the left side sums all steps up
to k), which is stronger in the LP than the per-step form.  With integral x the legs are the
unique path through the chosen meetings (one per step, each leg joining consecutive steps),
so an integral point of these rows is a valid sequence by itself; the arc model's lazy
cuts still enforce it too.

Pruning (what keeps the model small): ``x[k, q]`` exists only if the shortest prefix walk
to q at step k plus the shortest suffix walk from it (:func:`~.milp_reduction.layer_bounds`,
walks through the reduction's arcs) is at most the upper bound, and ``f[k, e]`` only if
``prefix[k, q] + c_e + suffix[k + 1, r]`` is; a meeting whose informer is not agent 0 is
never step 0.  Every sequence no longer than the upper bound is a walk of that network, so
every such sequence keeps all its variables; the warm start's are kept explicitly (the
rounding of equal lengths must not drop it).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from pyscipopt import quicksum

from orderbench.solution import Solution
from orderbench.solvers.kit.deadline import Deadline
from orderbench.solvers.propagation.milp_reduction import LayerBounds

#: Branching priority of the step binaries (the meetings ``y`` have 10): deciding which
#: meeting is step k fixes the order, which the arc variables cannot.
STEP_BRANCH_PRIORITY = 20
#: Build time per leg column with its share of the rows (measured: 95k legs of clustered
#: n = 14 in about 12 s, shared machine, load 6), and SCIP's time to free the model per
#: column after the search (the same run overran its limit by 2.8 s).
BUILD_S_PER_LEG = 1.5e-4
TEARDOWN_S_PER_COLUMN = 3e-5


@dataclass
class LayerRows:
    """The time-indexed columns added to a :class:`~.milp_scip_model.ScipModel`.

    ``steps[(k, q)]`` is the binary of "meeting q is step k", ``legs[(k, e)]`` the flow of
    arc e from step k to k + 1, ``informed[(k, i)]`` the continuous "i informed by step k".
    """

    steps: dict[tuple[int, int], Any]
    legs: dict[tuple[int, int], Any]
    informed: dict[tuple[int, int], Any]
    n_pruned_steps: int
    n_pruned_legs: int

    @property
    def size(self) -> dict[str, int]:
        return {"layer_steps": len(self.steps), "layer_legs": len(self.legs),
                "layer_steps_pruned": self.n_pruned_steps, "layer_legs_pruned": self.n_pruned_legs}


def kept_steps(bounds: LayerBounds, informer: NDArray[np.int64], limit: float,
               keep: list[int]) -> NDArray[np.bool_]:
    """``ok[k, q]``: meeting q may be step k in a sequence of length <= ``limit``."""
    ok = (bounds.prefix + bounds.suffix) <= limit
    ok[0] &= informer == 0
    for k, q in enumerate(keep):
        ok[k, q] = True
    return ok


def add_layer_rows(scip_model: Any, bounds: LayerBounds, upper_scaled: float,
                   keep: Solution | None, deadline: Deadline | None = None,
                   budget_s: float = math.inf) -> LayerRows | None:
    """Add the time-indexed columns and rows (module docstring) to ``scip_model``.

    ``bounds`` must be the layer bounds of the reduction the model was built on (same
    meeting order); ``upper_scaled`` is the upper bound in model units (lengths divided by
    the model's scale).  Nothing is added, and None returned, when the predicted build
    time (:data:`BUILD_S_PER_LEG` per leg) exceeds ``budget_s``.

    Raises
    ------
    TimeoutError
        ``deadline`` passed while the rows were built.
    """
    m = scip_model.model
    idx = scip_model.index
    scale = scip_model.scale
    n = idx.n
    n_steps = n - 1
    n_nodes = len(idx.nodes)
    limit = upper_scaled * scale * (1 + 1e-7) + 1e-12
    pos = {a: q for q, a in enumerate(idx.nodes)}
    chosen = [pos[a] for a in keep.meetings] if keep is not None else []
    ok = kept_steps(bounds, idx.node_informer, limit, chosen)
    # Legs between consecutive steps: arc e = (q, r) kept when both ends are and the
    # shortest walk through it at this step is no longer than the limit.
    arc_from, arc_to = idx.arc_from, idx.arc_to
    arc_len = bounds.dist[arc_from, arc_to]
    arc_pos = {(int(a), int(b)): e for e, (a, b) in enumerate(zip(arc_from, arc_to))}
    alive = np.empty((max(n_steps - 1, 0), len(arc_from)), dtype=bool)
    for k in range(n_steps - 1):
        total = bounds.prefix[k, arc_from] + arc_len + bounds.suffix[k + 1, arc_to]
        alive[k] = ok[k, arc_from] & ok[k + 1, arc_to] & (total <= limit)
    for k, (a, b) in enumerate(itertools.pairwise(chosen)):
        alive[k, arc_pos[a, b]] = True
    if BUILD_S_PER_LEG * int(alive.sum()) > budget_s:
        return None
    first_col = {int(q): v for q, v in zip(idx.first_nodes.tolist(), scip_model.z0)}
    steps: dict[tuple[int, int], Any] = {}
    for k in range(n_steps):
        for q in np.nonzero(ok[k])[0].tolist():
            if k == 0:
                steps[0, q] = first_col.pop(q)
            else:
                v = m.addVar(vtype="B", name=f"x_{k}_{q}")
                m.chgVarBranchPriority(v, STEP_BRANCH_PRIORITY)
                steps[k, q] = v
    for v in first_col.values():  # first meetings that no short enough sequence starts with
        m.chgVarUb(v, 0.0)
    n_pruned_steps = int(n_steps * n_nodes - len(steps))
    legs: dict[tuple[int, int], Any] = {}
    n_pruned_legs = int((~alive).sum())
    out_terms: dict[tuple[int, int], list[Any]] = {}
    in_terms: dict[tuple[int, int], list[Any]] = {}
    arc_terms: list[list[Any]] = [[] for _ in range(len(arc_from))]
    for k in range(n_steps - 1):
        for t, e in enumerate(np.nonzero(alive[k])[0].tolist()):
            if t % 2000 == 0:
                _check(deadline)
            a, b = int(arc_from[e]), int(arc_to[e])
            v = m.addVar(vtype="C", lb=0.0, ub=1.0, name=f"f_{k}_{e}")
            legs[k, e] = v
            out_terms.setdefault((k, a), []).append(v)
            in_terms.setdefault((k + 1, b), []).append(v)
            arc_terms[e].append(v)
    _check(deadline)
    by_step: dict[int, list[Any]] = {}
    by_node: dict[int, list[Any]] = {}
    for (k, q), v in steps.items():
        by_step.setdefault(k, []).append(v)
        by_node.setdefault(q, []).append(v)
        if k < n_steps - 1:
            m.addCons(quicksum(out_terms.get((k, q), [])) == v, name=f"lout_{k}_{q}")
        if k > 0:
            m.addCons(quicksum(in_terms.get((k, q), [])) == v, name=f"lin_{k}_{q}")
    for k in range(1, n_steps):
        m.addCons(quicksum(by_step.get(k, [])) == 1, name=f"lstep_{k}")
    _check(deadline)
    for q in range(n_nodes):
        m.addCons(quicksum(by_node.get(q, [])) == scip_model.y[q], name=f"lnode_{q}")
    for e, terms in enumerate(arc_terms):
        if e % 2000 == 0:
            _check(deadline)
        m.addCons(quicksum(terms) == scip_model.z[e], name=f"larc_{e}")
    # Informed sets by step, and the cumulative informer rows.
    informed: dict[tuple[int, int], Any] = {}
    cluster_steps: dict[tuple[int, int], list[Any]] = {}
    for (k, q), v in steps.items():
        cluster_steps.setdefault((k, int(idx.node_cluster[q])), []).append(v)
    for i in range(1, n):
        previous = None
        for k in range(n_steps - 1):
            s = m.addVar(vtype="C", lb=0.0, ub=1.0, name=f"s_{k}_{i}")
            here = quicksum(cluster_steps.get((k, i), []))
            m.addCons(s == (previous if previous is not None else 0.0) + here,
                      name=f"linf_{k}_{i}")
            informed[k, i] = s
            previous = s
    _check(deadline)
    for q in range(n_nodes):
        i = int(idx.node_informer[q])
        if i == 0:
            continue
        used: list[Any] = []
        for k in range(n_steps):
            if (k, q) in steps:
                used.append(steps[k, q])
                # k >= 1 here: a meeting with informer i != 0 is never step 0.
                m.addCons(quicksum(used) <= informed[k - 1, i], name=f"lprec_{k}_{q}")
    return LayerRows(steps, legs, informed, n_pruned_steps, n_pruned_legs)


def _check(deadline: Deadline | None) -> None:
    if deadline is not None and deadline.expired():
        raise TimeoutError("branch-and-cut: the time limit ran out while building the layers")


def start_values(rows: LayerRows, scip_model: Any, solution: Solution) -> list[tuple[Any, float]]:
    """Values of the layer columns (those not in the arc model) for a valid sequence."""
    idx = scip_model.index
    pos = {a: q for q, a in enumerate(idx.nodes)}
    chosen = [pos[a] for a in solution.meetings]
    arc_pos = {(int(f), int(t)): e for e, (f, t) in enumerate(zip(idx.arc_from, idx.arc_to))}
    values: list[tuple[Any, float]] = []
    for (k, q), v in rows.steps.items():
        if k > 0:
            values.append((v, 1.0 if chosen[k] == q else 0.0))
    path = {(k, arc_pos[a, b]) for k, (a, b) in enumerate(itertools.pairwise(chosen))}
    for key, v in rows.legs.items():
        values.append((v, 1.0 if key in path else 0.0))
    step_of = {int(idx.node_cluster[q]): k for k, q in enumerate(chosen)}
    for (k, i), v in rows.informed.items():
        values.append((v, 1.0 if step_of[i] <= k else 0.0))
    return values
