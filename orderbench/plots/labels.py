"""Point labels that stay readable when points nearly coincide.

Near-parallel instances put several meeting points within a hair of each other; one
label per point then prints on top of the others.  :func:`merged_labels` joins the labels
of points closer than a small share of the drawing's extent into one label, so each
cluster of points is named once and every name stays legible.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

#: Points closer than this share of the largest extent of all points share one label.
MERGE_SHARE = 0.03


@dataclass(frozen=True)
class PlacedLabel:
    """One label to draw: where (the first point of its group) and the joined text."""

    x: float
    y: float
    text: str


def merged_labels(points: np.ndarray, labels: Sequence[str],
                  share: float = MERGE_SHARE, separator: str = "; ") -> list[PlacedLabel]:
    """Labels of nearby points joined, in the order of their first point.

    Parameters
    ----------
    points : (m, 2) array
        Where the labels belong.
    labels : sequence of str
        One label per point.
    share : float
        Points within ``share`` of the largest extent of ``points`` are one group
        (a point joins the group of the first earlier point that close).
    separator : str
        Between the joined labels.
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if len(pts) == 0:
        return []
    extent = float(np.ptp(pts, axis=0).max()) if len(pts) > 1 else 0.0
    tol = share * extent
    groups: list[list[int]] = []
    for k, p in enumerate(pts):
        for g in groups:
            if tol > 0 and float(np.hypot(*(pts[g[0]] - p))) <= tol:
                g.append(k)
                break
        else:
            groups.append([k])
    return [PlacedLabel(float(pts[g[0], 0]), float(pts[g[0], 1]),
                        separator.join(labels[k] for k in g)) for g in groups]
