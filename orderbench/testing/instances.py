"""The instances the conformance kit solves, and their brute-force optima.

Everything here is deterministic (seeded generator families and fixed hand-made
instances), so a check fails the same way on every machine, and cached, so checking many
solvers in one process enumerates each small instance only once.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

from orderbench.brute_force import BruteForceOptimum, brute_force
from orderbench.generate import FAMILIES, generate
from orderbench.instance import Instance
from orderbench.problems import ProblemKind

#: The paper's example family only exists with four agents.
PAPER_N = 4


@dataclass(frozen=True)
class InstanceSpec:
    """A generated instance: ``family``, ``n`` and ``seed`` of :func:`orderbench.generate`."""

    family: str
    n: int
    seed: int

    def make(self) -> Instance:
        return family_instance(self.family, self.n, self.seed)

    def capped(self, max_n: int | None) -> InstanceSpec:
        """The same family with n reduced to ``max_n`` (the paper family stays at 4)."""
        if max_n is None or self.n <= max_n or self.family == "paper":
            return self
        return InstanceSpec(self.family, max(1, max_n), self.seed)


@lru_cache(maxsize=256)
def family_instance(family: str, n: int, seed: int) -> Instance:
    """``generate(family, n, seed)``, with the paper family always at n = 4."""
    return generate(family, PAPER_N if family == "paper" else n, seed)


def family_specs(n: int, seeds: tuple[int, ...]) -> list[InstanceSpec]:
    """One spec per generator family and seed (every family the project has)."""
    return [InstanceSpec(f, PAPER_N if f == "paper" else n, s) for f in FAMILIES for s in seeds]


@lru_cache(maxsize=256)
def optimum(family: str, n: int, seed: int, kind: str) -> BruteForceOptimum:
    """The brute-force optimum of a generated instance (cached: problem B at n = 6
    enumerates 14,400 sequences)."""
    return brute_force(family_instance(family, n, seed), kind)


def infeasible_instance(kind: ProblemKind) -> Instance:
    """An instance with no solution for ``kind``.

    no-propagation: agent 2 has agent 0's orientation and another position, so they never
    meet.  propagation: all four agents share one orientation, so the can-meet graph has
    no edge at all.
    """
    positions = [[0.0, 0.0], [1.0, 0.2], [0.3, 0.9], [0.8, 0.7]]
    if kind is ProblemKind.NO_PROPAGATION:
        orientations = [0.4, 1.9, 0.4, -2.2]
    else:
        orientations = [0.4, 0.4, 0.4, 0.4]
    return Instance.from_arrays(positions, orientations, name=f"kit-infeasible-{kind}")


def equal_orientations_instance(kind: ProblemKind) -> Instance:
    """A feasible instance in which some pairs cannot meet (equal orientations).

    no-propagation: agents 1 and 2 share an orientation (not agent 0's), so ``u_12`` does
    not exist but agent 0 meets everybody.  propagation: agents 0 and 1 share one
    orientation and agents 2, 3 and 4 another, so the can-meet graph is complete bipartite:
    agent 1 can only be informed by 2, 3 or 4, after one of them was informed by 0.
    """
    positions = [[0.0, 0.0], [1.0, 0.1], [0.2, 1.0], [0.9, 0.8], [0.5, 0.4]]
    if kind is ProblemKind.NO_PROPAGATION:
        orientations = [0.3, 2.0, 2.0, -1.0, -2.5]
    else:
        orientations = [0.3, 0.3, 2.0, 2.0, 2.0]
    return Instance.from_arrays(positions, orientations, name=f"kit-equal-orientations-{kind}")
