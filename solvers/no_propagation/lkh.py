"""``lkh``: LKH-3 through elkai (optional extra ``orderbench[lkh]``)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from orderbench.solver_api import SolverTags
from orderbench.solvers.kit.anytime import AnytimeReporter
from orderbench.solvers.no_propagation.base import NO_PROPAGATION, TspCoreSolver
from orderbench.solvers.tsp.lkh import solve_tsp_lkh
from orderbench.solvers.tsp.tours import TspResult


class LkhSolver(TspCoreSolver):
    """Helsgaun's LKH-3 (see :mod:`orderbench.solvers.tsp.lkh`), one run by default.

    The open path from agent 0 is a symmetric closed tour through a dummy node; costs are
    scaled to integers with a whole-path rounding error below ``5e-9 * n`` relative (bound
    derived in :mod:`orderbench.solvers.tsp.lkh`); the reported cost is the verifier's.
    LKH runs in a child process, in slices that resume from the best tour, and the child
    is killed at the time limit (LKH's own limit is on CPU time and its preprocessing
    cannot be interrupted): every call returns within its limit with the last slice's
    tour, each slice's tour is reported as an incumbent, and when no tour arrives in time
    (a limit shorter than LKH's preprocessing) the answer is the nearest-neighbour path.
    With a time limit that is reached the result depends on the machine's speed
    (``deterministic=False``); with ``max_trials`` (one slice) and a limit that is not
    reached it depends on the seed only.

    Parameters
    ----------
    runs : int
        LKH runs (restarts), default 1.
    max_trials : int, optional
        Trials per run (LKH's default: the number of nodes).
    """

    name = "lkh"
    # 2: LKH runs in sliced child processes that honour the time limit.
    version = "2"
    tags = SolverTags(problems=NO_PROPAGATION, exact=False, deterministic=False, anytime=True,
                      optional_dependencies=("elkai",))

    def __init__(self, runs: int = 1, max_trials: int | None = None) -> None:
        self.runs = runs
        self.max_trials = max_trials

    def solve_matrix(self, dist: NDArray[np.float64], start: int | None, *,
                     time_limit_s: float, seed: int,
                     reporter: AnytimeReporter | None = None) -> TspResult:
        # Keep a little time for the caller's conversion and verification.
        budget = max(time_limit_s - min(0.02, 0.05 * time_limit_s), 1e-3)
        return solve_tsp_lkh(dist, start, time_limit_s=budget, seed=seed, runs=self.runs,
                             max_trials=self.max_trials, reporter=reporter)
