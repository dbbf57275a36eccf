"""Seeded instance families.

The same (family, n, seed, options) gives a byte-identical instance file on any machine:
every value is made from ``numpy.random.Generator(PCG64(...)).random()`` draws with
IEEE-exact arithmetic only (+, -, *, /, sqrt), never with libm's sin/cos/exp whose last bit
may differ between platforms.  The stream is seeded with ``SeedSequence([crc32(family),
seed])``, so two families with the same seed do not share draws (with one stream per seed,
``uniform`` and ``ring`` instances had identical orientations).  Points on circles use the rational parametrisation
``((1 - t^2) / (1 + t^2), 2t / (1 + t^2))`` for the same reason.

Families
--------
uniform
    Positions uniform in the unit square, orientations uniform on (-pi, pi].
clustered
    Positions in ``clusters`` small squares (side ``spread``) whose centres are uniform in the
    unit square; orientations uniform.
near-parallel
    Positions uniform in the unit square, orientations within a band of width ``band_rad``
    around a random heading: meeting points lie very far away (badly conditioned).
ring
    Positions on a circle of radius 1/2 around (1/2, 1/2), orientations uniform.
paper
    Four agents whose optima have the structure of the paper's Figs. 3-4.  The paper gives
    its example only as figures, with no coordinates; these four agents were found by a
    seeded search for that structure (:data:`PAPER_POSITIONS`).  Seed 0 is that instance,
    other seeds jitter it by ``jitter``.  It is not the paper's data.
"""

from __future__ import annotations

import inspect
import math
import zlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from orderbench import instance as instance_module
from orderbench.instance import Instance

#: Bumped whenever a family's output changes; recorded in every generated file.
#: 2: one random stream per (family, seed) instead of per seed.
GENERATOR_VERSION = 2

TWO_PI = 2.0 * math.pi

#: Largest instance the generator makes: the model's own limit, which the reader applies too.
MAX_AGENTS = instance_module.MAX_AGENTS


def _orientations_uniform(rng: np.random.Generator, n: int) -> NDArray[np.float64]:
    # pi - 2 pi U with U in [0, 1) lies in (-pi, pi].
    return math.pi - TWO_PI * rng.random(n)


def _uniform(rng: np.random.Generator, n: int) -> tuple[NDArray, NDArray]:
    positions = rng.random((n, 2))
    return positions, _orientations_uniform(rng, n)


def _clustered(rng: np.random.Generator, n: int, clusters: int | None = None,
               spread: float = 0.08) -> tuple[NDArray, NDArray]:
    k = clusters if clusters is not None else max(2, round(math.sqrt(n) / 1.5))
    # More clusters than the largest instance has agents is a typo; 10**12 would be a
    # MemoryError while drawing the centres.
    if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or not 1 <= k <= MAX_AGENTS:
        raise ValueError(f"clustered: clusters must be >= 1 and <= {MAX_AGENTS} (an integer), "
                         f"got {k!r}")
    if not spread > 0:
        raise ValueError(f"clustered: spread must be positive, got {spread}")
    centres = rng.random((k, 2))
    label = np.minimum((rng.random(n) * k).astype(np.int64), k - 1)
    offsets = (rng.random((n, 2)) - 0.5) * spread
    return centres[label] + offsets, _orientations_uniform(rng, n)


def _near_parallel(rng: np.random.Generator, n: int, band_rad: float = 0.01) -> tuple[NDArray, NDArray]:
    if not 0 < band_rad < math.pi:
        raise ValueError(f"near-parallel: band_rad must be in (0, pi), got {band_rad}")
    positions = rng.random((n, 2))
    heading = math.pi - TWO_PI * rng.random()
    orientations = heading + band_rad * (rng.random(n) - 0.5)
    return positions, orientations


def _circle_points(rng: np.random.Generator, n: int) -> NDArray[np.float64]:
    # t = tan(phi / 2) in [-1, 1) covers the right half circle (phi in [-pi/2, pi/2)); the
    # flip mirrors half of the points to the left half.  The angle density is not uniform
    # (it varies by a factor 2 over a half turn), which is harmless for a test family and
    # keeps the file bytes free of libm rounding.
    t = 2.0 * rng.random(n) - 1.0
    flip = rng.random(n) < 0.5
    denom = 1.0 + t * t
    x = (1.0 - t * t) / denom
    y = 2.0 * t / denom
    x = np.where(flip, -x, x)
    return np.stack([x, y], axis=1)


def _ring(rng: np.random.Generator, n: int, radius: float = 0.5) -> tuple[NDArray, NDArray]:
    if not radius > 0:
        raise ValueError(f"ring: radius must be positive, got {radius}")
    positions = 0.5 + radius * _circle_points(rng, n)
    return positions, _orientations_uniform(rng, n)


#: The paper gives its example only as figures.  These four agents were found by a seeded
#: search so that the optima have the figures' structure (0-based agents): without
#: propagation agent 0 meets 2, 1, 3 in turn (Fig. 3); with propagation the meetings are
#: (0, 2), (2, 1), (2, 3) and the input is about 10 % shorter (Fig. 4).
PAPER_POSITIONS = ((0.53, 1.46), (0.44, 1.1), (0.19, 1.21), (0.34, 0.67))
PAPER_ORIENTATIONS = (-2.84, -1.22, 1.29, -0.99)


def _paper(rng: np.random.Generator, n: int, jitter: float = 0.05) -> tuple[NDArray, NDArray]:
    if n != 4:
        raise ValueError(f"paper: the paper-like example has n = 4 agents, got n = {n}")
    positions = np.array(PAPER_POSITIONS, dtype=np.float64)
    orientations = np.array(PAPER_ORIENTATIONS, dtype=np.float64)
    return positions, orientations


@dataclass(frozen=True)
class Family:
    name: str
    make: Callable[..., tuple[NDArray, NDArray]]
    default_n: int
    description: str


FAMILIES: dict[str, Family] = {
    "uniform": Family("uniform", _uniform, 10, "positions uniform in the unit square"),
    "clustered": Family("clustered", _clustered, 10, "positions in a few small clusters"),
    "near-parallel": Family("near-parallel", _near_parallel, 10,
                            "orientations in a narrow band: far meeting points"),
    "ring": Family("ring", _ring, 10, "positions on a circle"),
    "paper": Family("paper", _paper, 4, "4 agents found by a seeded search to have the structure of the paper's Figs. 3-4 "
                    "(the paper gives no coordinates)"),
}


def generate(family: str, n: int | None = None, seed: int = 0, **options: Any) -> Instance:
    """A random instance of a family.

    Parameters
    ----------
    family : str
        One of :data:`FAMILIES`.
    n : int, optional
        Number of agents (the family's default if omitted).
    seed : int
        Seed of the ``numpy.random.Generator`` (PCG64).
    **options
        Family parameters (``clusters``, ``spread``, ``band_rad``, ``radius``, ``jitter``).

    Raises
    ------
    ValueError
        Unknown family or option, n < 1 or n > :data:`MAX_AGENTS`, negative seed.
    """
    if family not in FAMILIES:
        raise ValueError(f"unknown family {family!r}; choose one of {', '.join(FAMILIES)}")
    fam = FAMILIES[family]
    n = fam.default_n if n is None else int(n)
    if n < 1:
        raise ValueError(f"n must be >= 1, got {n}")
    if n > MAX_AGENTS:
        # The file alone would be gigabytes and every problem has ~n^2 meeting points;
        # refusing here beats being killed by the OS half-way through writing.
        raise ValueError(f"n must be <= {MAX_AGENTS:,} (n = {n:,} has about {n * n // 2:.2e} "
                         "meeting points)")
    if int(seed) < 0:
        raise ValueError(f"seed must be >= 0, got {seed}")
    _check_options(fam, options)
    rng = family_rng(family, int(seed))
    try:
        positions, orientations = fam.make(rng, n, **options)
    except TypeError as exc:
        raise ValueError(f"{family}: bad option ({exc})") from None
    if family == "paper" and seed != 0:
        jitter = float(options.get("jitter", 0.05))
        positions = positions + jitter * (rng.random((n, 2)) - 0.5)
        orientations = orientations + jitter * (rng.random(n) - 0.5)
    meta: dict[str, Any] = {"family": family, "n": n, "seed": int(seed),
                            "generator": f"orderbench.generate/{GENERATOR_VERSION}"}
    if options:
        meta["options"] = {k: options[k] for k in sorted(options)}
    try:
        return Instance.from_arrays(positions, orientations,
                                    name=instance_name(family, n, seed, options), meta=meta)
    except ValueError as exc:  # an option that puts the agents beyond the model's range
        shown = ", ".join(f"{k}={v!r}" for k, v in sorted(options.items()))
        raise ValueError(f"{family} with {shown or f'n = {n}'}: {exc}") from None


def family_options(family: str) -> tuple[str, ...]:
    """The parameter names a family takes (its ``**options``)."""
    params = inspect.signature(FAMILIES[family].make).parameters
    return tuple(name for name in params if name not in ("rng", "n"))


def _check_options(fam: Family, options: dict[str, Any]) -> None:
    """Unknown names and non-finite numbers are errors before anything is drawn.

    A NaN or inf option would reach the instance's ``meta`` (and its name), which must be
    valid JSON, or silently make every position NaN.
    """
    known = family_options(fam.name)
    unknown = sorted(set(options) - set(known))
    if unknown:
        takes = ", ".join(known) if known else "no options"
        raise ValueError(f"{fam.name}: bad option: unknown {', '.join(map(repr, unknown))} "
                         f"(this family takes {takes})")
    for key, value in options.items():
        # Every family option is a number; a string or a list would fail deep inside the
        # family's arithmetic with a message about operators, not about the option.
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"{fam.name}: option {key} must be a number, got {value!r}")
        if isinstance(value, float) and not math.isfinite(value):
            raise ValueError(f"{fam.name}: option {key} must be a finite number, got {value}")


def family_rng(family: str, seed: int) -> np.random.Generator:
    """The random stream of one (family, seed): PCG64 seeded with ``[crc32(family), seed]``."""
    key = zlib.crc32(family.encode("utf-8"))
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence([key, seed])))


def instance_name(family: str, n: int, seed: int, options: dict[str, Any] | None = None) -> str:
    """The generator's name for an instance: ``family-nN-sS``, then ``-keyvalue`` per option.

    Options are part of the name so that instances made with different parameters never
    share a file name in one directory.
    """
    name = f"{family}-n{n}-s{seed}"
    for key in sorted(options or {}):
        value = options[key]  # type: ignore[index]
        name += f"-{key}{value!r}" if isinstance(value, float) else f"-{key}{value}"
    return name
