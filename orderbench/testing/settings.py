"""How big and how long: the sizes and time limits of the conformance kit's two modes."""

from __future__ import annotations

import os

from dataclasses import dataclass

from orderbench.problems import ProblemKind
from orderbench.solver_api import SolverTags
from orderbench.testing.instances import InstanceSpec


#: Most the time-limit allowance stretches on a loaded machine.
MAX_LOAD_STRETCH = 4.0


def load_stretch() -> float:
    """``load average / CPUs`` (1-minute), between 1 and :data:`MAX_LOAD_STRETCH`."""
    try:
        load = os.getloadavg()[0]
    except (OSError, AttributeError):  # not on every platform
        return 1.0
    return min(MAX_LOAD_STRETCH, max(1.0, load / (os.cpu_count() or 1)))


@dataclass(frozen=True)
class KitSettings:
    """Instance sizes and time limits of one run of the kit.

    Use :meth:`quick` (seconds per solver, for test suites) or :meth:`full` (a minute
    or so, for ``orderbench check-solver``); both check the same contract, the full mode on
    more and larger instances.

    Attributes
    ----------
    quick_mode : bool
    family_n : int
        Agents per instance in the every-family, determinism and mutation checks (the
        paper family is always 4).
    family_n_exact : int
        The same for exact solvers, which run until they have proved optimality.
    family_seeds : tuple of int
    small_ns : tuple of int
        Sizes of the tiny-instance check.
    brute_force_specs : tuple of InstanceSpec
        Instances (n <= 6) compared with :func:`orderbench.brute_force`.
    claims_specs_heuristic : int
        How many of those a heuristic solves for the optimality-claims check.
    anytime_time_limit_s : float
        Time limit of ordinary checks for anytime heuristics (which may use all of it).
    time_limit_s : float
        Time limit of ordinary checks for the others (they return when done).
    limit_check_time_limit_s : float
        The limit the time-limit check imposes.
    limit_check_n : dict
        Instance size of the time-limit check per problem, heuristics.
    limit_check_n_exact : dict
        The same for exact solvers (further capped by ``tags.max_n``).
    limit_factor, limit_slack_s : float
        A solve honours limit L when it returns within ``L * limit_factor + limit_slack_s``;
        generous because the kit runs on loaded CI machines.
    limit_abandon_s : float
        The time-limit check stops waiting for an answer after twice the allowed time plus
        this, and fails (a solver that ignores its limit must not hang the kit).
    cost_rtol : float
        Relative tolerance of cost and bound comparisons (MILP solvers round a little).
    """

    quick_mode: bool
    family_n: int
    family_n_exact: int
    family_seeds: tuple[int, ...]
    small_ns: tuple[int, ...]
    brute_force_specs: tuple[InstanceSpec, ...]
    claims_specs_heuristic: int
    anytime_time_limit_s: float
    time_limit_s: float
    limit_check_time_limit_s: float
    limit_check_n: dict[str, int]
    limit_check_n_exact: dict[str, int]
    limit_factor: float = 1.5
    limit_slack_s: float = 0.5
    limit_abandon_s: float = 5.0
    cost_rtol: float = 1e-6

    @classmethod
    def quick(cls) -> KitSettings:
        """A few seconds per solver: small instances, 0.25 s for anytime solvers, a 1 s
        time-limit check."""
        specs = (InstanceSpec("uniform", 3, 1), InstanceSpec("uniform", 5, 2),
                 InstanceSpec("clustered", 6, 3), InstanceSpec("near-parallel", 6, 4),
                 InstanceSpec("ring", 5, 5), InstanceSpec("paper", 4, 0))
        return cls(quick_mode=True, family_n=6, family_n_exact=6, family_seeds=(0,), small_ns=(1, 2, 3),
                   brute_force_specs=specs, claims_specs_heuristic=3,
                   anytime_time_limit_s=0.25, time_limit_s=10.0, limit_check_time_limit_s=1.0,
                   limit_check_n={"no-propagation": 60, "propagation": 25},
                   limit_check_n_exact={"no-propagation": 40, "propagation": 12})

    @classmethod
    def full(cls) -> KitSettings:
        """Every family at n = 3..6 with two seeds against brute force, larger instances
        and a 2 s time-limit check."""
        specs = tuple(InstanceSpec(f, n, s) for f in ("uniform", "clustered", "near-parallel",
                                                      "ring")
                      for n in (3, 4, 5, 6) for s in (0, 1))
        specs += (InstanceSpec("paper", 4, 0), InstanceSpec("paper", 4, 1))
        return cls(quick_mode=False, family_n=9, family_n_exact=7, family_seeds=(0, 1), small_ns=(1, 2, 3),
                   brute_force_specs=specs, claims_specs_heuristic=8,
                   anytime_time_limit_s=1.0, time_limit_s=60.0, limit_check_time_limit_s=2.0,
                   limit_check_n={"no-propagation": 200, "propagation": 60},
                   limit_check_n_exact={"no-propagation": 100, "propagation": 16})

    def solve_time_limit_s(self, tags: SolverTags) -> float:
        """The time limit ordinary checks give a solver with these tags.

        Anytime heuristics may use all of their limit, so they get the short one; exact
        solvers (anytime or not) stop once they have proved optimality and need the room
        to do so on every machine, and other heuristics return when done.
        """
        return self.anytime_time_limit_s if tags.anytime and not tags.exact else self.time_limit_s

    def family_size(self, tags: SolverTags) -> int:
        """Agents per instance of the ordinary checks for this solver (never above ``max_n``)."""
        n = self.family_n_exact if tags.exact else self.family_n
        return n if tags.max_n is None else max(1, min(n, tags.max_n))

    def limit_check_size(self, kind: ProblemKind, tags: SolverTags) -> int:
        """Instance size of the time-limit check for this solver (never above ``max_n``)."""
        table = self.limit_check_n_exact if tags.exact else self.limit_check_n
        n = table[str(kind)]
        return n if tags.max_n is None else max(2, min(n, tags.max_n))

    def allowed_s(self, time_limit_s: float) -> float:
        """Wall-clock time within which a solve with this limit counts as on time:
        ``L * limit_factor + limit_slack_s`` on a quiet machine.

        A solver that honours a wall-clock limit L returns at L plus its overheads (setup,
        the chunk of work in progress, building the result), and only these overheads get
        slower on a machine busier than its CPUs.  So the part beyond L,
        ``L * (limit_factor - 1) + limit_slack_s``, is stretched by the load (load average
        / CPUs, at most :data:`MAX_LOAD_STRETCH`), never L itself: a check that failed an
        honest solver for the load would be flaky, and a solver that sleeps or works past
        its limit by more than the largest stretched allowance is caught at any load.
        """
        overhead_s = time_limit_s * (self.limit_factor - 1.0) + self.limit_slack_s
        return time_limit_s + overhead_s * load_stretch()
