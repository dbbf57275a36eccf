"""Machine-speed calibration, after the DIMACS TSP Challenge's benchmark codes.

Runtimes measured on different machines cannot be compared as they are.  The DIMACS
Implementation Challenge for the TSP asked every participant to time a fixed benchmark
code on their machine and reported times normalised by it.  orderbench does the same:
:func:`calibrate` times a fixed workload that does not change between orderbench versions
(kernels defined here, not the solvers, which improve), and the **speed factor** is
``reference time / this machine's time`` (greater than 1 on a faster machine than the
reference machine).  A normalised runtime is ``raw runtime * speed factor``: seconds on the
reference machine.

The workload has two single-threaded kernels, each timed as the minimum of several
repetitions (the minimum is the least disturbed by other work on a shared machine):

- ``scalar``: 2-opt passes over a fixed random tour of 2,000 points, compiled with numba
  (branchy scalar code, like the local searches and the DP);
- ``vector``: Held-Karp's dynamic program over 17 cities in numpy (memory-bound array work,
  like the LP and matrix code).

The factor is the geometric mean of the two kernels' ratios.  Reference times are those of
the machine the first leaderboard was measured on (:data:`REFERENCE_SECONDS`), so the
factor there is 1 on a quiet machine and drops below 1 when other work slows the kernels.
They stay fixed when the leaderboard is regenerated elsewhere: its ``machine.json`` records
the machine and the factor it was measured with (so normalised times of every leaderboard
are seconds on this one reference machine).
"""

from __future__ import annotations

import json
import math
import os
import platform
import time
from dataclasses import asdict, dataclass
from enum import StrEnum
from pathlib import Path
from typing import Any, NamedTuple

import numba as nb
import numpy as np

#: Version of the workload; a new version needs new reference times.
WORKLOAD_VERSION = 1

#: Seconds each kernel takes on the reference machine: the 2-core x86_64 Intel Xeon VM
#: (Linux, Python 3.11.7, numpy 2.4, numba 0.68) the first leaderboard was measured on,
#: minimum of 7 repetitions, measured at load average 1.8 (one other single-threaded job).
#: The shipped leaderboard was regenerated on another machine (an AMD EPYC VM, factor 0.92:
#: ``results/leaderboard/machine.json``).
REFERENCE_SECONDS = {"scalar": 0.0731, "vector": 0.0773}

#: Where ``orderbench calibrate`` stores its result for later runs (per user and machine).
DEFAULT_CACHE = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "orderbench" / "calibration.json"


@dataclass(frozen=True)
class Calibration:
    """The result of one calibration."""

    speed_factor: float
    kernel_seconds: dict[str, float]
    reference_seconds: dict[str, float]
    workload_version: int
    machine: str
    measured_at: str

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, doc: dict[str, Any]) -> Calibration:
        return cls(**{k: doc[k] for k in cls.__dataclass_fields__})

    def normalised(self, seconds: float) -> float:
        """Seconds on the reference machine for ``seconds`` measured here."""
        return seconds * self.speed_factor


@nb.njit(cache=True)
def _two_opt_passes(x: np.ndarray, y: np.ndarray, tour: np.ndarray, passes: int) -> float:
    """First-improvement 2-opt over all pairs, ``passes`` times; returns the tour length."""
    n = tour.shape[0]
    for _ in range(passes):
        for a in range(n - 2):
            i, i1 = tour[a], tour[a + 1]
            for b in range(a + 2, n - 1):
                j, j1 = tour[b], tour[b + 1]
                d_old = math.hypot(x[i] - x[i1], y[i] - y[i1]) + math.hypot(x[j] - x[j1], y[j] - y[j1])
                d_new = math.hypot(x[i] - x[j], y[i] - y[j]) + math.hypot(x[i1] - x[j1], y[i1] - y[j1])
                if d_new < d_old - 1e-12:
                    lo, hi = a + 1, b
                    while lo < hi:
                        tour[lo], tour[hi] = tour[hi], tour[lo]
                        lo += 1
                        hi -= 1
                    i1 = tour[a + 1]
    length = 0.0
    for a in range(n - 1):
        length += math.hypot(x[tour[a]] - x[tour[a + 1]], y[tour[a]] - y[tour[a + 1]])
    return length


def _scalar_kernel() -> float:
    rng = np.random.default_rng(20261215)
    n = 2000
    x, y = rng.random(n), rng.random(n)
    tour = rng.permutation(n).astype(np.int64)
    return float(_two_opt_passes(x, y, tour, 1))


def _vector_kernel() -> float:
    """Held-Karp over 17 cities with numpy: ``best[S, j]`` over subsets S of 1..16."""
    rng = np.random.default_rng(20261216)
    m = 16
    pts = rng.random((m + 1, 2))
    d = np.hypot(pts[:, None, 0] - pts[None, :, 0], pts[:, None, 1] - pts[None, :, 1])
    full = 1 << m
    best = np.full((full, m), np.inf)
    for j in range(m):
        best[1 << j, j] = d[0, j + 1]
    masks = np.arange(full)
    popcount = np.array([bin(s).count("1") for s in range(full)])
    for size in range(2, m + 1):
        subsets = masks[popcount == size]
        for j in range(m):
            sub = subsets[(subsets >> j) & 1 == 1]
            prev = sub ^ (1 << j)
            # best[prev, k] + d[k+1, j+1] minimised over k in prev.
            cand = best[prev] + d[1:, j + 1][None, :]
            best[sub, j] = cand.min(axis=1)
    return float((best[full - 1] + d[1:, 0]).min())


_KERNELS = {"scalar": _scalar_kernel, "vector": _vector_kernel}


def _time_kernel(kernel, repeats: int) -> float:
    kernel()  # warm-up: numba compilation or loading, caches, page faults
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        kernel()
        times.append(time.perf_counter() - start)
    return min(times)


def calibrate(*, repeats: int = 5) -> Calibration:
    """Time the fixed workload on this machine and return its speed factor.

    Parameters
    ----------
    repeats : int
        Timed repetitions per kernel (the minimum is used); at least 1.
    """
    if repeats < 1:
        raise ValueError(f"repeats must be at least 1, got {repeats}")
    seconds = {name: _time_kernel(k, repeats) for name, k in _KERNELS.items()}
    ratios = [REFERENCE_SECONDS[name] / seconds[name] for name in _KERNELS]
    factor = math.exp(sum(math.log(r) for r in ratios) / len(ratios))
    return Calibration(speed_factor=factor, kernel_seconds=seconds,
                       reference_seconds=dict(REFERENCE_SECONDS),
                       workload_version=WORKLOAD_VERSION, machine=_machine(),
                       measured_at=time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()))


def _machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} cores, {platform.system()} {platform.release()}"


def save(calibration: Calibration, path: Path = DEFAULT_CACHE) -> Path:
    """Store a calibration (atomically) for later runs on this machine."""
    from orderbench.instance_io import atomic_write_text

    atomic_write_text(path, json.dumps(calibration.to_dict(), indent=1) + "\n")
    return path


def load(path: Path = DEFAULT_CACHE) -> Calibration | None:
    """The stored calibration of this machine, or None (none stored, unreadable, or of
    another workload version or machine)."""
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
        cal = Calibration.from_dict(doc)
    except (OSError, ValueError, KeyError, TypeError):
        return None
    if cal.workload_version != WORKLOAD_VERSION or cal.machine != _machine():
        return None
    return cal


#: Set to ``1`` to let runs reuse this machine's stored calibration instead of measuring
#: (the test suite does: hundreds of tiny runs would each spend a second calibrating).
REUSE_ENV = "ORDERBENCH_REUSE_CALIBRATION"
#: Repetitions per kernel of the calibration at the start of a run.
RUN_REPEATS = 3


class CalibrationSource(StrEnum):
    """Where a run's calibration came from (stored with it as ``calibration.source``)."""

    MEASURED = "measured"  # timed when the run started
    CACHE = "cache"        # this machine's stored calibration (ORDERBENCH_REUSE_CALIBRATION=1)


class RunCalibration(NamedTuple):
    """A run's calibration and its source (a named pair: ``cal, source = for_run()``)."""

    calibration: Calibration
    source: CalibrationSource


def for_run(path: Path | None = None) -> RunCalibration:
    """The calibration stored with a benchmark run, and where it came from.

    Measured at the start of the run (``"measured"``, about a second): the factor then
    describes the machine as the run found it, load included, which is what normalising
    that run's times needs (a factor cached while the machine was busy would misstate a
    quiet run by the same ratio).  With the environment variable :data:`REUSE_ENV` set to
    ``1``, the stored calibration of this machine (``orderbench calibrate``) is used when
    there is one (``"cache"``), and one is measured and stored when there is none.
    """
    path = DEFAULT_CACHE if path is None else path  # read at call time (tests move it)
    reuse = os.environ.get(REUSE_ENV) == "1"
    if reuse:
        cached = load(path)
        if cached is not None:
            return RunCalibration(cached, CalibrationSource.CACHE)
    cal = calibrate(repeats=RUN_REPEATS)
    if reuse:
        try:
            save(cal, path)
        except OSError:
            pass  # a read-only home: the next run measures again
    return RunCalibration(cal, CalibrationSource.MEASURED)
