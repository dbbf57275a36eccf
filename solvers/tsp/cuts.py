"""The cut pool of the TSP MILP: subtour-elimination, blossom and comb inequalities.

All kinds are valid for every tour, so the pool only grows.  Every cut is stored in
``<=`` form ``a x <= b`` with its coefficients defined for *all* node pairs, so that the
reduced cost of an edge outside the LP can be priced from the duals:

- subtour elimination for a node set S: ``-x(delta(S)) <= -2``;
- blossom (2-matching) with handle H and an odd number t >= 3 of disjoint teeth (edges
  with one end in H): ``x(E(H)) + x(teeth) <= |H| + (t - 1) / 2``;
- comb with handle H and an odd number k >= 3 of pairwise disjoint teeth T_i (node sets
  meeting H and leaving it): ``x(E(H)) + sum x(E(T_i)) <= |H| + sum (|T_i| - 1) - (k + 1) / 2``.
  This is the tooth form ``x(delta(H)) + sum x(delta(T_i)) >= 3k + 1`` (Grötschel and
  Padberg) rewritten with the degree equations ``x(E(S)) = |S| - x(delta(S)) / 2``; a
  blossom is the comb whose teeth are single edges.  Valid for every tour: say j teeth
  are crossed exactly twice.  Each of them holds its nodes on one sub-path that runs from
  H into the complement, so an edge of delta(H) lies inside it (distinct teeth, distinct
  edges) and x(delta(H)) >= j; the other teeth are crossed at least 4 times (cuts of a
  tour are even).  So the sum is at least j + 2j + 4(k - j) >= 3k, and being even with k
  odd, at least 3k + 1.

References
----------
M. W. Padberg and S. Hong, "On the symmetric travelling salesman problem: a computational
study", Math. Programming Study 12, 1980 (the odd-component blossom heuristic).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import csr_matrix


@dataclass(frozen=True)
class Blossom:
    """A blossom inequality: ``handle`` (node mask) and ``teeth`` (t x 2 node pairs)."""

    handle: NDArray[np.bool_]
    teeth: NDArray[np.int64]

    @property
    def rhs(self) -> float:
        return float(self.handle.sum()) + (len(self.teeth) - 1) / 2.0

    def coefficients(self, ei: NDArray[np.int64], ej: NDArray[np.int64]) -> NDArray[np.float64]:
        coef = (self.handle[ei] & self.handle[ej]).astype(np.float64)
        a = np.minimum(self.teeth[:, 0], self.teeth[:, 1])
        b = np.maximum(self.teeth[:, 0], self.teeth[:, 1])
        lo, hi = np.minimum(ei, ej), np.maximum(ei, ej)
        # One membership test over integer codes of (low end, high end): vectorised,
        # since the tree calls this for every blossom on tens of thousands of edges.
        shift = np.int64(1 << 32)
        is_tooth = np.isin(lo.astype(np.int64) * shift + hi, a.astype(np.int64) * shift + b)
        return coef + is_tooth


@dataclass(frozen=True)
class Comb:
    """A comb inequality: ``handle`` (node mask) and ``teeth`` (k x m node masks)."""

    handle: NDArray[np.bool_]
    teeth: NDArray[np.bool_]

    @property
    def rhs(self) -> float:
        k = self.teeth.shape[0]
        return float(self.handle.sum() + (self.teeth.sum(axis=1) - 1).sum()) - (k + 1) / 2.0

    def coefficients(self, ei: NDArray[np.int64], ej: NDArray[np.int64]) -> NDArray[np.float64]:
        """``1[e in E(H)] + #{i : e in E(T_i)}`` for every edge (ei, ej)."""
        coef = (self.handle[ei] & self.handle[ej]).astype(np.float64)
        coef += (self.teeth[:, ei] & self.teeth[:, ej]).sum(axis=0)
        return coef

    def key(self) -> bytes:
        """Identifies the comb (handle and teeth as sets) for de-duplication."""
        order = sorted(np.packbits(t).tobytes() for t in self.teeth)
        return np.packbits(self.handle).tobytes() + b"|" + b"|".join(order)


@dataclass
class CutPool:
    """Subtour sets, blossoms and combs, in the order they were added (duals follow this
    order: subtours, then blossoms, then combs)."""

    m: int
    subtours: list[NDArray[np.bool_]] = field(default_factory=list)
    blossoms: list[Blossom] = field(default_factory=list)
    combs: list[Comb] = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.subtours) + len(self.blossoms) + len(self.combs)

    def copy(self) -> CutPool:
        return CutPool(self.m, list(self.subtours), list(self.blossoms), list(self.combs))

    def extend(self, other: CutPool) -> None:
        """Append every cut of ``other`` (same node count)."""
        self.subtours.extend(other.subtours)
        self.blossoms.extend(other.blossoms)
        self.combs.extend(other.combs)

    def rows(self, ei: NDArray[np.int64], ej: NDArray[np.int64]
             ) -> tuple[csr_matrix | None, NDArray[np.float64] | None]:
        """``A_ub`` (cuts x edges) and ``b_ub`` for the edges (ei, ej); subtours first."""
        if not len(self):
            return None, None
        blocks = []
        if self.subtours:
            memb = np.array(self.subtours)
            blocks.append(-(memb[:, ei] != memb[:, ej]).astype(np.float64))
        if self.blossoms:
            blocks.append(np.array([b.coefficients(ei, ej) for b in self.blossoms]))
        if self.combs:
            blocks.append(np.array([c.coefficients(ei, ej) for c in self.combs]))
        return csr_matrix(np.vstack(blocks)), self.rhs()

    def rhs(self) -> NDArray[np.float64]:
        return np.concatenate([-2.0 * np.ones(len(self.subtours)),
                               np.array([b.rhs for b in self.blossoms]),
                               np.array([c.rhs for c in self.combs])])

    def dual_term(self, lam: NDArray[np.float64]) -> NDArray[np.float64]:
        """``sum_k lam_k a_k(i, j)`` for every node pair (dense m x m)."""
        m = self.m
        out = np.zeros((m, m))
        ns = len(self.subtours)
        if ns:
            y = -lam[:ns]
            memb = np.array(self.subtours, dtype=np.float64)
            a = memb.T @ y
            q = (memb * y[:, None]).T @ memb
            # a_k(ij) = -1 for pairs crossing S, so lam_k a_k(ij) = y_k on crossing pairs.
            out += a[:, None] + a[None, :] - 2.0 * q
        if self.blossoms:
            lb = lam[ns:ns + len(self.blossoms)]
            hm = np.array([b.handle for b in self.blossoms], dtype=np.float64)
            out += (hm * lb[:, None]).T @ hm
            for k, b in enumerate(self.blossoms):
                out[b.teeth[:, 0], b.teeth[:, 1]] += lb[k]
                out[b.teeth[:, 1], b.teeth[:, 0]] += lb[k]
        if self.combs:
            nb = len(self.blossoms)
            lc = lam[ns + nb:]
            hm = np.array([c.handle for c in self.combs], dtype=np.float64)
            out += (hm * lc[:, None]).T @ hm
            tm = np.concatenate([c.teeth for c in self.combs]).astype(np.float64)
            lt = np.repeat(lc, [c.teeth.shape[0] for c in self.combs])
            out += (tm * lt[:, None]).T @ tm
        np.fill_diagonal(out, 0.0)
        return out


def separate_blossoms(m: int, ei: NDArray[np.int64], ej: NDArray[np.int64],
                      x: NDArray[np.float64], tol: float = 1e-6) -> list[Blossom]:
    """Violated blossoms by the odd-component heuristic (Padberg and Hong).

    Handles are the connected components of the fractional edges; teeth are the edges at
    1 leaving a handle.  A handle with an odd number (>= 3) of disjoint teeth whose
    inequality is violated gives a cut.
    """
    from orderbench.solvers.tsp.separation import components

    # Only the support matters (edges at 0 add nothing to either side), and the tree
    # passes tens of thousands of edges of which about 2 m are in it.
    support = x > tol
    ei, ej, x = ei[support], ej[support], x[support]
    frac = x < 1 - tol
    if not frac.any():
        return []
    ones = ~frac
    out = []
    for comp in components(m, ei[frac], ej[frac]):
        if comp.sum() < 3:
            continue
        leaving = ones & (comp[ei] != comp[ej])
        t = int(leaving.sum())
        if t < 3 or t % 2 == 0:
            continue
        teeth = np.stack([ei[leaving], ej[leaving]], axis=1)
        ends = teeth.ravel()
        if np.unique(ends).size != ends.size:
            continue  # teeth share a node: not a blossom
        inside = comp[ei] & comp[ej]
        lhs = x[inside].sum() + x[leaving].sum()
        rhs = comp.sum() + (t - 1) / 2.0
        if lhs > rhs + tol:
            out.append(Blossom(comp.copy(), teeth))
    return out
