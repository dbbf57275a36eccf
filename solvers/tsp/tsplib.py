"""Reading TSPLIB ``.tsp`` files (symmetric EUC_2D instances).

Distances follow TSPLIB95's EUC_2D rule ``nint(sqrt(dx^2 + dy^2))`` with
``nint(v) = floor(v + 0.5)``; the published optima are for these integer distances.

References
----------
G. Reinelt, "TSPLIB 95", Universität Heidelberg, 1995.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from orderbench.errors import OrderbenchError

SUPPORTED_EDGE_WEIGHT_TYPES = ("EUC_2D",)


class TsplibFileError(OrderbenchError, ValueError):
    """A TSPLIB file cannot be read; the message names the file and the field."""

    def __init__(self, path: str | Path, field: str | None, problem: str) -> None:
        where = f"{path}: field '{field}'" if field else str(path)
        super().__init__(f"{where}: {problem}")


@dataclass(frozen=True)
class TsplibInstance:
    """A TSPLIB instance: its name, the coordinates in file order, and the weight type."""

    name: str
    coordinates: NDArray[np.float64]
    edge_weight_type: str
    comment: str = ""

    @property
    def n(self) -> int:
        return int(self.coordinates.shape[0])

    def distance_matrix(self) -> NDArray[np.float64]:
        """The integer EUC_2D distances (stored as float64, exact below 2^53)."""
        return euc_2d_matrix(self.coordinates)


def euc_2d_matrix(coordinates: NDArray[np.float64]) -> NDArray[np.float64]:
    """TSPLIB EUC_2D distances ``floor(sqrt(dx^2 + dy^2) + 0.5)``, shape (n, n)."""
    c = np.asarray(coordinates, dtype=np.float64)
    d = np.sqrt((c[:, None, 0] - c[None, :, 0]) ** 2 + (c[:, None, 1] - c[None, :, 1]) ** 2)
    return np.floor(d + 0.5)


def read_tsplib(path: str | Path) -> TsplibInstance:
    """Read a TSPLIB ``.tsp`` file with ``NODE_COORD_SECTION`` and EUC_2D weights.

    Raises
    ------
    TsplibFileError
        Missing file, missing or malformed ``DIMENSION``, unsupported
        ``EDGE_WEIGHT_TYPE``, malformed or missing coordinates.
    """
    p = Path(path)
    try:
        lines = p.read_text(encoding="utf-8", errors="replace").splitlines()
    except OSError as exc:
        raise TsplibFileError(p, None, f"cannot read ({exc.strerror or exc})") from None
    header: dict[str, str] = {}
    coords: dict[int, tuple[float, float]] = {}
    in_coords = False
    for lineno, raw in enumerate(lines, start=1):
        line = raw.strip()
        if not line:
            continue
        if line == "EOF":
            break
        if in_coords:
            parts = line.split()
            if len(parts) != 3 or not parts[0].lstrip("-").isdigit():
                if ":" in line or line.endswith("_SECTION"):
                    in_coords = False  # another section starts; TSPLIB allows several
                else:
                    raise TsplibFileError(p, "NODE_COORD_SECTION",
                                          f"line {lineno}: expected 'index x y', got {line!r}")
            else:
                try:
                    coords[int(parts[0])] = (float(parts[1]), float(parts[2]))
                except ValueError:
                    raise TsplibFileError(p, "NODE_COORD_SECTION",
                                          f"line {lineno}: non-numeric value in {line!r}") from None
                continue
        if line.startswith("NODE_COORD_SECTION"):
            in_coords = True
            continue
        if line.endswith("_SECTION"):
            raise TsplibFileError(p, line, "only NODE_COORD_SECTION is supported")
        key, sep, value = line.partition(":")
        if not sep:
            raise TsplibFileError(p, None, f"line {lineno}: expected 'KEY : VALUE', got {line!r}")
        header[key.strip().upper()] = value.strip()
    if "DIMENSION" not in header:
        raise TsplibFileError(p, "DIMENSION", "missing")
    try:
        n = int(header["DIMENSION"])
    except ValueError:
        raise TsplibFileError(p, "DIMENSION", f"not an integer: {header['DIMENSION']!r}") from None
    if n < 1:
        raise TsplibFileError(p, "DIMENSION", f"must be >= 1, got {n}")
    ewt = header.get("EDGE_WEIGHT_TYPE", "").upper()
    if ewt not in SUPPORTED_EDGE_WEIGHT_TYPES:
        raise TsplibFileError(p, "EDGE_WEIGHT_TYPE", f"{ewt or 'missing'}: only "
                              f"{', '.join(SUPPORTED_EDGE_WEIGHT_TYPES)} is supported")
    if header.get("TYPE", "TSP").upper() not in ("TSP",):
        raise TsplibFileError(p, "TYPE", f"{header['TYPE']}: only symmetric TSP is supported")
    expected = set(range(1, n + 1))
    if set(coords) != expected:
        missing = sorted(expected - set(coords))[:5]
        extra = sorted(set(coords) - expected)[:5]
        detail = f"missing nodes {missing}" if missing else f"unexpected node indices {extra}"
        raise TsplibFileError(p, "NODE_COORD_SECTION", f"DIMENSION is {n} but {detail}")
    xy = np.array([coords[i] for i in range(1, n + 1)], dtype=np.float64)
    if not np.all(np.isfinite(xy)):
        raise TsplibFileError(p, "NODE_COORD_SECTION", "coordinates must be finite")
    return TsplibInstance(header.get("NAME", p.stem), xy, ewt, header.get("COMMENT", ""))


@dataclass(frozen=True)
class PublishedOptimum:
    """A published optimal tour length from an ``optima.csv`` table."""

    name: str
    length: int
    source: str


def read_optima(path: str | Path) -> dict[str, PublishedOptimum]:
    """Read ``name,optimal_tour_length,...`` rows (the table in ``instances/tsplib``).

    Raises
    ------
    TsplibFileError
        Missing file, missing columns or a non-integer length.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise TsplibFileError(p, None, f"cannot read ({exc.strerror or exc})") from None
    reader = csv.DictReader(text.splitlines())
    # Check the header even when there are no rows: a file of another kind (JSON, say)
    # parses as a header line without rows and must not pass as "no optimum known".
    missing = [c for c in ("name", "optimal_tour_length") if c not in (reader.fieldnames or [])]
    if missing:
        raise TsplibFileError(p, "/".join(missing), "missing column (expected a CSV with a "
                              "header 'name,optimal_tour_length,...')")
    out: dict[str, PublishedOptimum] = {}
    for k, row in enumerate(reader, start=2):
        try:
            length = int(row["optimal_tour_length"])
        except (TypeError, ValueError):
            raise TsplibFileError(p, "optimal_tour_length",
                                  f"line {k}: not an integer: {row['optimal_tour_length']!r}") from None
        out[row["name"]] = PublishedOptimum(row["name"], length, row.get("source") or "")
    return out
