"""The agent model: an instance is n agents with positions and orientations (SPEC 1)."""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from orderbench import geometry


def _readonly(a: NDArray) -> NDArray:
    a = np.array(a, dtype=np.float64, copy=True)
    a.setflags(write=False)
    return a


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
        If the arrays have the wrong shape, contain NaN or inf, or n < 1, or the name is
        empty.
    TypeError
        If the name is not a string or meta / reference are not dicts.
    """

    positions: NDArray[np.float64]
    orientations: NDArray[np.float64]
    name: str = "unnamed"
    meta: dict[str, Any] = field(default_factory=dict)
    reference: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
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
        if not np.all(np.isfinite(pos)):
            raise ValueError("positions contain NaN or inf")
        if not np.all(np.isfinite(ori)):
            raise ValueError("orientations contain NaN or inf")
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
        """Pairs ``(i, j)``, ``i < j``, that have no meeting point."""
        iu, ju = np.triu_indices(self.n, k=1)
        mask = ~self.can_meet[iu, ju]
        return [(int(i), int(j)) for i, j in zip(iu[mask], ju[mask])]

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

    def conditioning(self) -> dict[str, Any]:
        """Numbers that tell how hard the geometry is (used by ``orderbench info``).

        Returns
        -------
        dict
            ``n``; ``smallest_orientation_gap_rad`` (modulo 2 pi, over all pairs) and
            ``smallest_orientation_gap_pair``; ``largest_meeting_norm`` (the largest
            ``|u_ij|`` over pairs that can meet) and ``largest_meeting_norm_pair``;
            ``cannot_meet``, the pairs ``(i, j)`` (``i < j``) without a meeting point;
            ``colocated``, the pairs that start at the same place (degenerate: they meet
            at ``u = 0``).  Values are ``None`` where there is no pair to measure.
        """
        n = self.n
        out: dict[str, Any] = {
            "n": n,
            "smallest_orientation_gap_rad": None,
            "smallest_orientation_gap_pair": None,
            "largest_meeting_norm": None,
            "largest_meeting_norm_pair": None,
            "cannot_meet": [],
            "colocated": [],
        }
        if n < 2:
            return out
        iu, ju = np.triu_indices(n, k=1)
        gaps = geometry.orientation_gap(self.orientations[iu], self.orientations[ju])
        norms = np.hypot(self.meeting_points[iu, ju, 0], self.meeting_points[iu, ju, 1])
        meet = self.can_meet[iu, ju]
        k = int(np.argmin(gaps))
        out["smallest_orientation_gap_rad"] = float(gaps[k])
        out["smallest_orientation_gap_pair"] = [int(iu[k]), int(ju[k])]
        if meet.any():
            k = int(np.argmax(np.where(meet, norms, -1.0)))
            out["largest_meeting_norm"] = float(norms[k])
            out["largest_meeting_norm_pair"] = [int(iu[k]), int(ju[k])]
        out["cannot_meet"] = self.cannot_meet_pairs()
        same = np.all(self.positions[iu] == self.positions[ju], axis=1)
        out["colocated"] = [(int(i), int(j)) for i, j in zip(iu[same], ju[same])]
        return out

    def __repr__(self) -> str:
        return f"Instance(name={self.name!r}, n={self.n})"
