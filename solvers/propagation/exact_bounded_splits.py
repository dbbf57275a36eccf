"""Choosing the group splits of ``exact-bounded``'s completion bound by a probe sweep.

Why
    The group term (:mod:`.exact_bounded_tables`) is admissible for *any* split of the
    informees into r groups; the solver uses k-means splits of the start positions, and
    which k-means start it takes matters far more than anything else about the term.
    Measured on uniform n = 26 seed 0 (live states of one exact sweep with the threshold
    1.1, the optimum being above it): one 16-group split of k-means seeds 0, 1, 2, 3 keeps
    71,645, 17,935, 710 and 43,051 states; the default pair of seeds 0 and 1 keeps 9,523,
    the pair of the two best singles (seeds 2 and 1) 490.  With 14 groups the singles keep
    527k, 116k, 383k, 189k, 815k and 418k (seeds 0..5).  Neither the k-means inertia nor
    the root bound ranks them reliably; a cheap sweep at a low threshold does (at 0.98 the
    same six keep 26k, 7.6k, 16k, 5.9k, 72k and 29k: the best two and the worst are the
    same as at 1.1).

What
    The solver sizes its group tables for ``splits`` k-means splits (starts ``seed, seed
    + 1, ...``) as before; then each is probed: one exact sweep with that split's group
    term alone, at a common threshold ``PROBE_SHARE`` of the way from the best of their
    root bounds to the upper bound (half-way further while the probes keep fewer than
    ``PROBE_MIN_STATES``: a probe that dies early ranks nothing).  Further candidates
    (the next k-means starts, the same number of groups) are built and probed one at a
    time while that fits the time given (a tenth of the limit in the solver, after the
    beams, so that they keep their time), and each replaces the worst kept split if its probe kept fewer live states (a probe
    stopped by its time or memory cap ranks after every finished one, by the layers it
    finished).  So the groups are as many as before and only one table more than the
    kept ones is held at a time (none is built past ``max_bytes``).  Measured on the same
    instance with seed 1 (threshold 1.30, 16 groups): singles of starts 0..5 keep 1.19M,
    1.61M, 0.98M, 1.21M, 0.67M and 0.39M states; the default pair (0, 1) 979k, the two
    best singles (5, 4) 193k; uniform n = 28 seed 1 (threshold 1.33, 16 groups): 335k
    with starts 0 and 1, 16k with the two kept of eight.  A first version that built
    every candidate inside the group tables' time share lost two groups to them (14
    instead of 16 at n = 26 in 60 s) and gained nothing in time.  ``lower-bound`` does not
    use it: at n = 50 (9 groups, 120 s) the probes cost more than they save.

Validity
    Every split gives an admissible term, so any subset of them (and their maximum) is
    admissible: the choice decides only how hard the sweep prunes, never the answer.  A
    probe sweep is an ordinary exact sweep; its outcome is not used as a bound.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time

import numpy as np
from numpy.typing import NDArray

from orderbench.solvers.kit.deadline import Deadline
from orderbench.solvers.kit.seeding import rng_from_seed
from orderbench.solvers.propagation.bounds.groups import kmeans_groups
from orderbench.solvers.propagation.common import MeetingArrays
from orderbench.solvers.propagation.exact_bounded_tables import (Tables, _group_completion,
                                                                 _masks)

log = logging.getLogger(__name__)

#: Probe threshold: this share of the way from the best single root bound to the upper bound.
PROBE_SHARE = 0.3
#: Fewest live states of the kept splits' probes that rank them (else the threshold rises).
PROBE_MIN_STATES = 20000
#: Memory one probe sweep may hold (bytes): a probe is a ranking, not a proof.
PROBE_BYTES = 2**28


def one_split(tables: Tables, q: int) -> Tables:
    """The tables with only split q's group term."""
    return dataclasses.replace(tables, W=tables.W[q:q + 1], group_masks=tables.group_masks[q:q + 1])


@dataclasses.dataclass(frozen=True)
class Probe:
    """One split's probe sweep: its status, live states and finished layers."""

    split: int
    status: str
    states_live: int
    layers_done: int

    @property
    def rank(self) -> tuple[int, int]:
        finished = self.status in ("exhausted", "optimal")
        return (0, self.states_live) if finished else (1, -self.layers_done)


def _probe(arrays: MeetingArrays, tables: Tables, q: int, threshold: float,
           time_s: float) -> Probe:
    from orderbench.solvers.propagation.exact_bounded import sparse_dp

    res = sparse_dp(arrays, threshold, deadline=Deadline(time_s),
                    max_bytes=PROBE_BYTES + tables.nbytes, tables=one_split(tables, q))
    return Probe(q, res.status, res.states_live, res.layers_done)


def choose_splits(arrays: MeetingArrays, positions: NDArray[np.float64], tables: Tables, *,
                  seed: int, candidates: int, upper_bound: float, time_s: float,
                  build_s: float = 0.0,
                  max_bytes: float = math.inf) -> tuple[Tables, list[Probe], int]:
    """The tables with the group terms of the ``tables.splits`` best of ``candidates``
    k-means splits (module docstring), the probes of the kept ones (best first) and the
    number of candidates tried.

    The splits of ``tables`` (k-means starts ``seed .. seed + s - 1``) are probed first;
    further candidates (starts ``seed + s, ...``, the same number of groups) are built and
    probed one at a time while the last build and probe, repeated, fit in ``time_s``
    (``build_s``: the predicted time of the first build, e.g. from the tables'); a
    candidate replaces the worst kept split when its probe kept fewer states.  So at most
    one table more than the kept ones is held at a time, and none is built when that
    would exceed ``max_bytes`` (all group tables together)."""
    from orderbench.solvers.propagation.exact_bounded import root_bound

    keep = tables.splits
    if candidates <= keep or tables.groups < 2 or not math.isfinite(upper_bound):
        return tables, [], tables.splits
    if (keep + 1) * tables.W[0].nbytes > max_bytes:
        return tables, [], tables.splits
    began = time.perf_counter()
    roots = [root_bound(arrays, one_split(tables, q)) for q in range(keep)]
    best_root = min(max(roots), upper_bound)
    # Each probe gets a fair share of the time; one that runs out ranks by its layers.
    probe_s = time_s / (2.0 * candidates)
    share = PROBE_SHARE
    while True:
        threshold = best_root + share * (upper_bound - best_root)
        kept = sorted((_probe(arrays, tables, q, threshold, probe_s) for q in range(keep)),
                      key=lambda p: p.rank)
        # A probe that dies in a few states ranks nothing: go half-way to the upper bound.
        if (kept[-1].states_live >= PROBE_MIN_STATES or kept[-1].rank[0] == 1
                or share > 0.9 or time.perf_counter() - began > 0.25 * time_s):
            break
        share = 1.0 - 0.5 * (1.0 - share)
    W, gm = list(tables.W), list(tables.group_masks)
    order = [p.split for p in kept]
    W, gm = [W[q] for q in order], [gm[q] for q in order]
    kept = [dataclasses.replace(p, split=k) for k, p in enumerate(kept)]
    r = tables.groups
    tried = keep
    took = float(build_s) + probe_s
    while tried < candidates:
        # The next build and probe are predicted to take as long as the last.
        if time.perf_counter() - began + took > time_s:
            break
        step_began = time.perf_counter()
        labels = kmeans_groups(np.asarray(positions, dtype=np.float64), r,
                               rng_from_seed(seed + tried)).astype(np.int64)
        w = _group_completion(tables.D, arrays.can_meet, labels, r)
        m = _masks(labels, r, arrays.n)
        cand = dataclasses.replace(tables, W=w[None], group_masks=m[None])
        probe = _probe(arrays, cand, 0, threshold, probe_s)
        tried += 1
        if probe.rank < kept[-1].rank:
            W[-1], gm[-1] = w, m
            kept[-1] = dataclasses.replace(probe, split=keep - 1)
            order_k = sorted(range(keep), key=lambda k: kept[k].rank)
            W, gm = [W[k] for k in order_k], [gm[k] for k in order_k]
            kept = [dataclasses.replace(kept[k], split=i) for i, k in enumerate(order_k)]
        took = time.perf_counter() - step_began
    log.info("probe threshold %.6g, %d candidates: kept live states %s", threshold, tried,
             [p.states_live for p in kept])
    out = dataclasses.replace(tables, W=np.ascontiguousarray(np.stack(W)),
                              group_masks=np.ascontiguousarray(np.stack(gm)))
    return out, kept, tried
