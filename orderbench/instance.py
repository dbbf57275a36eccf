"""The agent model: an instance is n agents with positions and orientations (docs/spec.md §1)."""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from orderbench import geometry

#: Largest instance accepted anywhere (generator, files, constructor).  A file of 100,000
#: agents is about 6 MB; its all-pairs meeting points would need 160 GB, so larger is not
#: solvable here.
MAX_AGENTS = 100_000

#: Orientations are compared modulo 2 pi with a double-length 2 pi whose absolute error
#: grows with the number of turns (about 1e-31 rad a turn): up to 1e9 rad (160 million
#: turns) the reduction stays below 1e-22 rad, far under the 1e-12 rad that decides whether
#: two agents can meet.  Beyond that the value says nothing about the direction.
MAX_ABS_ORIENTATION_RAD = 1e9

#: Start positions are bounded so that every meeting point (at most about 1e12 times a
#: start distance away, see :data:`geometry.ORIENTATION_TOLERANCE_RAD`) and every path
#: length over up to MAX_AGENTS legs stays finite in float64 with a wide margin.
MAX_ABS_COORDINATE = 1e100

#: ``conditioning()`` measures every pair up to this n (about 2e8 pairs, ten seconds);
#: above it the pair measures are ``None`` (not measured) so ``orderbench info`` returns.
CONDITIONING_MAX_N = 20_000


def _readonly(a: NDArray) -> NDArray:
    a = np.array(a, dtype=np.float64, copy=True)
    a.setflags(write=False)
    return a


AgentPair = tuple[int, int]


@dataclass(frozen=True)
class Conditioning:
    """How hard an instance's geometry is (:meth:`Instance.conditioning`, ``orderbench info``).

    Attributes
    ----------
    n : int
        Number of agents.
    smallest_orientation_gap_rad, smallest_orientation_gap_pair
        The smallest orientation difference modulo 2 pi over all pairs, and its pair
        (``None`` with fewer than two agents).
    largest_meeting_norm, largest_meeting_norm_pair
        The largest ``|u_ij|`` over pairs that can meet, and its pair (``None`` if no pair
        can meet or the pairs were not measured).
    cannot_meet : tuple of (i, j), i < j
        Pairs without a meeting point.
    colocated : tuple of (i, j), i < j
        Pairs that start at the same place (degenerate: they meet at ``u = 0``).
    pairs_measured : bool
        False when n > :data:`CONDITIONING_MAX_N` and the all-pairs arrays are not
        computed: then the largest ``|u_ij|`` is not measured and the smallest gap is only
        reported if it is within the meeting tolerance.
    """

    n: int
    smallest_orientation_gap_rad: float | None = None
    smallest_orientation_gap_pair: AgentPair | None = None
    largest_meeting_norm: float | None = None
    largest_meeting_norm_pair: AgentPair | None = None
    cannot_meet: tuple[AgentPair, ...] = ()
    colocated: tuple[AgentPair, ...] = ()
    pairs_measured: bool = True

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: pairs as two-element lists (the shape ``orderbench info --json`` prints)."""
        def pair(p: AgentPair | None) -> list[int] | None:
            return None if p is None else [p[0], p[1]]

        return {
            "n": self.n,
            "smallest_orientation_gap_rad": self.smallest_orientation_gap_rad,
            "smallest_orientation_gap_pair": pair(self.smallest_orientation_gap_pair),
            "largest_meeting_norm": self.largest_meeting_norm,
            "largest_meeting_norm_pair": pair(self.largest_meeting_norm_pair),
            "cannot_meet": [pair(p) for p in self.cannot_meet],
            "colocated": [pair(p) for p in self.colocated],
            "pairs_measured": self.pairs_measured,
        }


@dataclass(frozen=True, eq=False)
class Instance:
    """n agents in the plane; agent 0 holds the information at the start.

    Parameters
    ----------
    positions : array_like, shape (n, 2)
        Start positions ``x_i``.
    orientations : array_like, shape (n,)
        Orientations ``theta_i`` in radians (any real value; compared modulo 2 pi).
    name : str
        Identifier used in results.
    meta : dict
        Free-form provenance (family, seed, generator).
    reference : dict
        Reference values per problem, e.g. ``{"no-propagation": {"value": 1.2, "bound": 1.2}}``.

    Raises
    ------
    ValueError
        If the arrays have the wrong shape, contain NaN or inf or values beyond
        :data:`MAX_ABS_COORDINATE` / :data:`MAX_ABS_ORIENTATION_RAD`, n < 1 or
        n > :data:`MAX_AGENTS`, or the name is empty or not valid Unicode.
    TypeError
        If the name is not a string or meta / reference are not dicts.
    """

    positions: NDArray[np.float64]
    orientations: NDArray[np.float64]
    name: str = "unnamed"
    meta: dict[str, Any] = field(default_factory=dict)
    reference: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if isinstance(self.name, str):
            try:
                self.name.encode("utf-8")
            except UnicodeEncodeError:
                raise ValueError(f"name {self.name!r} is not valid Unicode text "
                                 "(it holds a lone surrogate)") from None
        try:
            pos = np.asarray(self.positions, dtype=np.float64)
            ori = np.asarray(self.orientations, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"positions and orientations must be numeric arrays ({exc})") from None
        if ori.ndim != 1:
            raise ValueError(f"orientations must have shape (n,), got {ori.shape}")
        n = ori.shape[0]
        if n < 1:
            raise ValueError("an instance needs at least one agent (n >= 1)")
        if pos.shape != (n, 2):
            raise ValueError(f"positions must have shape (n, 2) = ({n}, 2), got {pos.shape}")
        if n > MAX_AGENTS:
            raise ValueError(f"n = {n} agents is more than the {MAX_AGENTS} supported")
        if not np.all(np.isfinite(pos)):
            raise ValueError("positions contain NaN or inf")
        if not np.all(np.isfinite(ori)):
            raise ValueError("orientations contain NaN or inf")
        big = np.flatnonzero(np.abs(pos).max(axis=1) > MAX_ABS_COORDINATE)
        if big.size:
            raise ValueError(f"positions row {int(big[0])} is {pos[big[0]].tolist()}: coordinates "
                             f"must lie within +-{MAX_ABS_COORDINATE:g}")
        big = np.flatnonzero(np.abs(ori) > MAX_ABS_ORIENTATION_RAD)
        if big.size:
            raise ValueError(f"orientations entry {int(big[0])} is {float(ori[big[0]])!r}: "
                             f"must lie within +-{MAX_ABS_ORIENTATION_RAD:g} rad")
        if not isinstance(self.name, str):
            raise TypeError(f"name must be a string, got {type(self.name).__name__}")
        if not self.name:
            raise ValueError("name must be a non-empty string")
        for label, value in (("meta", self.meta), ("reference", self.reference)):
            if not isinstance(value, dict):
                raise TypeError(f"{label} must be a dict, got {type(value).__name__}")
        object.__setattr__(self, "positions", _readonly(pos))
        object.__setattr__(self, "orientations", _readonly(ori))
        object.__setattr__(self, "meta", dict(self.meta))
        object.__setattr__(self, "reference", dict(self.reference))

    @classmethod
    def from_arrays(cls, positions: ArrayLike, orientations: ArrayLike, **kwargs: Any) -> Instance:
        return cls(np.asarray(positions), np.asarray(orientations), **kwargs)

    @property
    def n(self) -> int:
        """Number of agents."""
        return int(self.orientations.shape[0])

    @cached_property
    def _pairs(self) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        points, can_meet = geometry.all_meeting_points(self.positions, self.orientations)
        points.setflags(write=False)
        can_meet.setflags(write=False)
        return points, can_meet

    @property
    def meeting_points(self) -> NDArray[np.float64]:
        """``u_ij`` for all pairs, shape (n, n, 2); see :func:`geometry.all_meeting_points`."""
        return self._pairs[0]

    @property
    def can_meet(self) -> NDArray[np.bool_]:
        """Boolean (n, n) matrix: the pair has a meeting point (False on the diagonal)."""
        return self._pairs[1]

    def meeting_point(self, i: int, j: int) -> NDArray[np.float64]:
        """``u_ij`` of one pair, computed afresh (bitwise equal to ``meeting_points[i, j]``).

        Raises
        ------
        ValueError
            When the pair cannot meet.
        """
        # Lower index first, as in geometry.all_meeting_points, so both give the same bits.
        a, b = (i, j) if i <= j else (j, i)
        return geometry.meeting_point(
            self.positions[a], self.orientations[a], self.positions[b], self.orientations[b]
        )

    def meeting_place(self, i: int, j: int) -> NDArray[np.float64]:
        """``xhat_ij``: where in the workspace agents i and j meet."""
        return geometry.meeting_place(self.positions[i], self.orientations[i], self.meeting_point(i, j))

    def cannot_meet_pairs(self) -> list[tuple[int, int]]:
        """Pairs ``(i, j)``, ``i < j``, that have no meeting point, in sorted order.

        Found without the all-pairs arrays, in O(n log n + pairs): only agents whose
        orientations are equal within the tolerance can fail to meet, and those lie next to
        each other once the orientations are sorted modulo 2 pi.  Each candidate is then
        decided by the exact orientation gap, as :func:`geometry.all_meeting_points` does.
        """
        if "_pairs" in self.__dict__:
            iu, ju = np.triu_indices(self.n, k=1)
            mask = ~self.can_meet[iu, ju]
            return [(int(i), int(j)) for i, j in zip(iu[mask], ju[mask])]
        return [p for p in self._near_parallel_pairs()
                if not np.array_equal(self.positions[p[0]], self.positions[p[1]])]

    def _near_parallel_pairs(self) -> list[tuple[int, int]]:
        """Pairs whose orientation gap (exact, modulo 2 pi) is within the tolerance."""
        n = self.n
        if n < 2:
            return []
        wrapped = geometry.wrap_angle(self.orientations)
        order = np.argsort(wrapped, kind="stable")
        # Append the first agents once more, a full turn up, for pairs across +-pi.
        angles = np.concatenate([wrapped[order], wrapped[order] + 2.0 * np.pi])
        agents = np.concatenate([order, order])
        # wrap_angle is accurate to a few ulps of pi; the slack keeps every true pair.
        reach = geometry.ORIENTATION_TOLERANCE_RAD + 1e-14
        found: set[tuple[int, int]] = set()
        for a in range(n):
            b = a + 1
            while b < a + n and angles[b] - angles[a] <= reach:
                i, j = sorted((int(agents[a]), int(agents[b])))
                found.add((i, j))
                b += 1
        pairs = sorted(found)
        if not pairs:
            return []
        iu, ju = np.array(pairs).T
        gap = geometry.orientation_gap(self.orientations[iu], self.orientations[ju])
        return [p for p, g in zip(pairs, gap) if g <= geometry.ORIENTATION_TOLERANCE_RAD]

    def positions_at(self, u: ArrayLike) -> NDArray[np.float64]:
        """Agent positions for one input (n, 2) or many inputs (m, n, 2)."""
        return geometry.positions_at(self.positions, self.orientations, u)

    def positions_along(self, polyline: ArrayLike, samples_per_leg: int = 32) -> NDArray[np.float64]:
        """Agent positions sampled along a polyline of inputs, shape (m, n, 2)."""
        return geometry.positions_along(self.positions, self.orientations, polyline, samples_per_leg)

    def content_sha256(self) -> str:
        """SHA-256 of the agents alone (positions and orientations, canonical JSON).

        Name, metadata and reference values do not change it, so two files holding the
        same agents have the same content hash.
        """
        doc = {"orientations": self.orientations.tolist(), "positions": self.positions.tolist()}
        text = json.dumps(doc, sort_keys=True, separators=(",", ":"), allow_nan=False)
        return hashlib.sha256(text.encode("utf-8")).hexdigest()

    def conditioning(self) -> Conditioning:
        """Numbers that tell how hard the geometry is (used by ``orderbench info``).

        The pair measures are over all pairs up to :data:`CONDITIONING_MAX_N` agents (see
        :class:`Conditioning`); values are ``None`` where there is no pair to measure.
        """
        n = self.n
        if n < 2:
            return Conditioning(n)
        if n > CONDITIONING_MAX_N and "_pairs" not in self.__dict__:
            # Too many pairs to measure them all: what needs no pair scan is still exact.
            gap: float | None = None
            gap_pair: AgentPair | None = None
            near = self._near_parallel_pairs()
            if near:
                iu, ju = np.array(near).T
                gaps = geometry.orientation_gap(self.orientations[iu], self.orientations[ju])
                k = int(np.argmin(gaps))
                gap, gap_pair = float(gaps[k]), (int(iu[k]), int(ju[k]))
            return Conditioning(n, gap, gap_pair, cannot_meet=tuple(self.cannot_meet_pairs()),
                                colocated=tuple(self._colocated_pairs()), pairs_measured=False)
        best_gap: tuple[float, AgentPair | None] = (math.inf, None)
        best_norm: tuple[float, AgentPair | None] = (-1.0, None)
        cannot: list[AgentPair] = []
        colocated: list[AgentPair] = []
        # Row blocks of the upper triangle, so memory stays O(block * n) at any n.
        for r0 in range(0, n - 1, _CONDITIONING_BLOCK_ROWS):
            r1 = min(n - 1, r0 + _CONDITIONING_BLOCK_ROWS)
            iu, ju = _upper_pairs(r0, r1, n)
            gaps = geometry.orientation_gap(self.orientations[iu], self.orientations[ju])
            k = int(np.argmin(gaps))
            if gaps[k] < best_gap[0]:
                best_gap = (float(gaps[k]), (int(iu[k]), int(ju[k])))
            points, meet = self._pair_points(iu, ju)
            norms = np.where(meet, np.hypot(points[:, 0], points[:, 1]), -1.0)
            k = int(np.argmax(norms))
            if meet[k] and norms[k] > best_norm[0]:
                best_norm = (float(norms[k]), (int(iu[k]), int(ju[k])))
            cannot += [(int(i), int(j)) for i, j in zip(iu[~meet], ju[~meet])]
            same = np.all(self.positions[iu] == self.positions[ju], axis=1)
            colocated += [(int(i), int(j)) for i, j in zip(iu[same], ju[same])]
        norm, norm_pair = best_norm if best_norm[1] is not None else (None, None)
        return Conditioning(n, best_gap[0], best_gap[1], norm, norm_pair,
                            tuple(cannot), tuple(colocated), pairs_measured=True)

    def _colocated_pairs(self) -> list[tuple[int, int]]:
        """Pairs ``(i, j)``, ``i < j``, with identical start positions (by sorting)."""
        order = np.lexsort((self.positions[:, 1], self.positions[:, 0]))
        pos = self.positions[order]
        same = np.all(pos[1:] == pos[:-1], axis=1)
        pairs: set[tuple[int, int]] = set()
        start = 0
        for k in range(1, self.n + 1):
            if k == self.n or not same[k - 1]:
                group = sorted(int(a) for a in order[start:k])
                pairs.update((a, b) for x, a in enumerate(group) for b in group[x + 1:])
                start = k
        return sorted(pairs)

    def _pair_points(self, iu: NDArray[np.intp], ju: NDArray[np.intp]
                     ) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        """``u_ij`` and can-meet of the pairs ``(iu[k], ju[k])``, ``iu < ju``.

        Taken from the all-pairs arrays when they are already computed, else evaluated
        for these pairs only, lower index first, as the all-pairs function does (same bits).
        """
        if "_pairs" in self.__dict__:
            return self.meeting_points[iu, ju], self.can_meet[iu, ju]
        pos, ori = self.positions, self.orientations
        ux, uy, parallel = geometry.pair_meeting_inputs(pos[iu], ori[iu], pos[ju], ori[ju])
        colocated = np.all(pos[iu] == pos[ju], axis=1)
        meet = ~parallel | colocated
        points = np.where(parallel[:, None], 0.0, np.stack([ux, uy], axis=1))
        return points, meet

    def __repr__(self) -> str:
        return f"Instance(name={self.name!r}, n={self.n})"


#: Rows of the upper triangle per block in :meth:`Instance.conditioning`.
_CONDITIONING_BLOCK_ROWS = 256


def _upper_pairs(r0: int, r1: int, n: int) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """The pairs ``(i, j)``, ``r0 <= i < r1``, ``i < j < n``, row by row."""
    rows = np.arange(r0, r1)
    counts = n - 1 - rows
    iu = np.repeat(rows, counts)
    starts = np.repeat(np.cumsum(counts) - counts, counts)
    ju = np.arange(iu.size) - starts + np.repeat(rows + 1, counts)
    return iu, ju
