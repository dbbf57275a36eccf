r"""Integer costs for libraries that only take integers (OR-Tools routing; LKH).

Costs are multiplied by ``scale = max_arc_units / max(costs)`` and rounded to the nearest
integer, so the largest cost becomes ``max_arc_units`` units.  Rounding moves one arc of
cost ``c > 0`` by at most half a unit, ``0.5 / scale`` in cost units, which is at most
``min(1, 0.5 / (scale * c))`` of ``c`` itself (an arc that rounds to 0 loses all of its
cost, never more); an arc of cost 0 stays exactly 0.  Summing over the arcs of a path,

.. math::

    |\tilde L(P) - L(P)| \le \sum_{e \in P} \varepsilon\, c_e = \varepsilon\, L(P),
    \qquad \varepsilon = \min\bigl(1, \tfrac{0.5}{\mathrm{scale} \cdot c_{\min}}\bigr),

where ``c_min`` is the smallest positive cost and ``\tilde L`` the rounded length divided
by ``scale``.  This bound, :attr:`IntegerCosts.path_error_bound_rel`, holds for **every**
path and tour of every non-negative matrix (no triangle inequality needed), so it stays
true on adversarial matrices whose costs span many orders of magnitude.  There it is
honest rather than small: with a cost ratio ``R = max / c_min`` it is ``0.5 R /
max_arc_units``, so costs spanning 1e-6 to 1e6 need 5e13 units on the largest arc for a
bound of 1 %, and with fewer units than ``R / 2`` the smallest arcs round to 0 and the
bound is 1; the caller decides whether that is good enough.  On a metric matrix a tighter
bound exists (every Hamiltonian path is at least as long as its longest arc), which
:mod:`orderbench.solvers.tsp.routing` states.  Callers always recompute reported lengths in float64: the integers only steer the
library's search.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

#: Path sums must stay far from int64 overflow (libraries add penalties to them, too).
INT_SUM_LIMIT = 2**62
#: Slack for the float arithmetic of scaling and of dividing a path sum by the scale.
_FLOAT_SLACK_REL = 16 * float(np.finfo(np.float64).eps)


@dataclass(frozen=True)
class IntegerCosts:
    """Rounded integer costs and what the rounding may cost.

    Attributes
    ----------
    costs : ndarray of int64
        ``rint(original * scale)``, same shape as the input.
    scale : float
        Integer units per unit of the original cost.
    path_error_bound_rel : float
        For every path (any sequence of arcs), ``|costs-sum / scale - true length|`` is at
        most this fraction of the true length (see the module docstring).
    """

    costs: NDArray[np.int64]
    scale: float
    path_error_bound_rel: float

    def path_length(self, path: NDArray[np.int64]) -> float:
        """The rounded length of the open path ``path`` in original units (for checks)."""
        p = np.asarray(path, dtype=np.int64)
        return float(self.costs[p[:-1], p[1:]].sum()) / self.scale


def scale_to_integers(costs: NDArray[np.float64], *, max_arc_units: float) -> IntegerCosts:
    """Scale non-negative float costs so the largest is ``max_arc_units`` and round them.

    Parameters
    ----------
    costs : ndarray, shape (m, m)
        Non-negative finite costs.
    max_arc_units : float
        Integer value of the largest cost; more units mean less rounding error.  A tour of
        the m nodes must stay below :data:`INT_SUM_LIMIT`: ``max_arc_units * m`` may not
        exceed it.

    Returns
    -------
    IntegerCosts
        The integers, the scale and the whole-path relative error bound.

    Raises
    ------
    ValueError
        If a cost is negative or not finite, the matrix is not square, or
        ``max_arc_units`` is not positive or would let a tour overflow.
    """
    c = np.asarray(costs, dtype=np.float64)
    if c.ndim != 2 or c.shape[0] != c.shape[1]:
        raise ValueError(f"costs must be a square matrix, got shape {c.shape}")
    if not np.all(np.isfinite(c)) or (c.size and float(c.min()) < 0.0):
        raise ValueError("costs must be finite and >= 0")
    if not max_arc_units > 0:
        raise ValueError(f"max_arc_units must be > 0, got {max_arc_units!r}")
    if max_arc_units * max(c.shape[0], 1) > INT_SUM_LIMIT:
        raise ValueError(f"max_arc_units = {max_arc_units:g} on {c.shape[0]} nodes lets a tour "
                         f"exceed {INT_SUM_LIMIT} integer units")
    top = float(c.max()) if c.size else 0.0
    scale = float(max_arc_units) / top if top > 0 else 1.0
    positive = c[c > 0]
    if positive.size:
        bound = min(1.0, 0.5 / (scale * float(positive.min()))) + _FLOAT_SLACK_REL
    else:
        bound = 0.0  # every cost is 0 and stays 0
    return IntegerCosts(np.rint(c * scale).astype(np.int64), scale, bound)
