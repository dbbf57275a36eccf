"""The solver contract that built-ins and plug-ins follow.

A solver is a class whose constructor only stores its options (as attributes of the same
names, as in scikit-learn), so that options can be listed with :meth:`get_params`, stored
with results and the solver pickled and sent to a worker process.  It declares what it can
do in :class:`SolverTags` and solves one problem object at a time::

    class MySolver(BaseSolver):
        name = "my-solver"
        tags = SolverTags(problems=frozenset({"no-propagation"}), exact=False)

        def __init__(self, restarts: int = 10):
            self.restarts = restarts

        def _solve(self, problem, *, time_limit_s, seed):
            ...
            return SolverResult(Status.FEASIBLE, Solution.from_order(order))

Anytime reporting (docs/spec.md §10) is optional: a solver whose ``_solve`` (or ``solve``)
also takes ``progress`` gets an :class:`~orderbench.progress.Progress` to report its
incumbents and bounds to and to ask whether a stopping rule has fired; one that does not
keeps working and is recorded without a trace.
"""

from __future__ import annotations

import copy
import inspect
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, ClassVar, Protocol, Self, TypeVar, runtime_checkable

from orderbench.problems import Problem, ProblemKind
from orderbench.progress import Progress
from orderbench.solution import Solution, SolverResult, Status


@dataclass(frozen=True)
class SolverTags:
    """What a solver can do; the conformance kit chooses its checks from these.

    Attributes
    ----------
    problems : frozenset of str
        Problem kinds supported ("no-propagation", "propagation").
    exact : bool
        Proves optimality (given time); exact solvers are checked against brute force.
    deterministic : bool
        The seed does not change the result (same inputs, same result when the solver ends
        by its own rules), so the harness runs seed 0 only; a solver whose search draws from
        its seed is ``False`` ("seeded").
    anytime : bool
        Returns its best solution so far when the time limit is hit.
    returns_bound : bool
        Reports a proven lower bound.
    optional_dependencies : tuple of str
        Import names of packages the solver needs beyond the core dependencies.
    max_n : int or None
        Largest n the solver is meant for (larger instances are refused or slow).
    """

    problems: frozenset[str]
    exact: bool
    deterministic: bool = True
    anytime: bool = False
    returns_bound: bool = False
    optional_dependencies: tuple[str, ...] = ()
    max_n: int | None = None

    def __post_init__(self) -> None:
        probs = frozenset(str(ProblemKind(p)) for p in self.problems)
        if not probs:
            raise ValueError("SolverTags.problems must name at least one problem")
        object.__setattr__(self, "problems", probs)

    def supports(self, problem: str | ProblemKind) -> bool:
        """Whether ``problem`` (a kind or its name) is among :attr:`problems`."""
        return str(ProblemKind(problem)) in self.problems

    def to_dict(self) -> dict[str, Any]:
        return {
            "problems": sorted(self.problems),
            "exact": self.exact,
            "deterministic": self.deterministic,
            "anytime": self.anytime,
            "returns_bound": self.returns_bound,
            "optional_dependencies": list(self.optional_dependencies),
            "max_n": self.max_n,
        }


@runtime_checkable
class Solver(Protocol):
    """Protocol of a solver: ``name``, ``tags``, ``get_params()`` and ``solve()``.

    The contract beyond the signatures (checked by :mod:`orderbench.testing`):

    - the constructor only stores its options, unchanged, as attributes of the same
      names; ``get_params()`` returns exactly those, so ``clone()`` rebuilds an equal
      solver and the solver pickles;
    - ``solve`` leaves the problem, its instance and the solver's options unchanged
      (the arrays are read-only and shared), draws all randomness from ``seed``, keeps no
      state between calls, returns within ``time_limit_s`` (plus a little), and answers
      with a :class:`~orderbench.solution.SolverResult`: ``infeasible`` for instances
      without solutions, ``optimal`` only when proven, ``bound`` only when proven.
    """

    name: ClassVar[str]
    tags: ClassVar[SolverTags]

    def get_params(self) -> dict[str, Any]:
        """The constructor options and their current values."""
        ...

    def solve(self, problem: Problem, *, time_limit_s: float, seed: int) -> SolverResult:
        """Solve ``problem`` within ``time_limit_s`` seconds using ``seed`` for randomness.

        A solver may also take a keyword ``progress`` (docs/spec.md §10): the gate then
        passes a :class:`~orderbench.progress.Progress`.
        """
        ...


def accepts_progress(method: Any) -> bool:
    """Whether a ``solve`` / ``_solve`` method takes the optional ``progress`` keyword."""
    try:
        params = inspect.signature(method).parameters
    except (TypeError, ValueError):
        return False
    return "progress" in params or any(p.kind is p.VAR_KEYWORD for p in params.values())


def reports_progress(solver: Any) -> bool:
    """Whether ``solver`` reports progress: a :class:`BaseSolver` whose ``_solve`` takes
    ``progress``, or any other solver whose ``solve`` does."""
    if isinstance(solver, BaseSolver) and type(solver).solve is BaseSolver.solve:
        return accepts_progress(solver._solve)
    return accepts_progress(getattr(solver, "solve", None))


def constructor_params(cls: type) -> list[str]:
    """Names of the options a solver class's constructor takes (``self`` and ``*args`` /
    ``**kwargs`` excluded): the keys its :meth:`~Solver.get_params` must return."""
    sig = inspect.signature(cls.__init__)
    return [
        p.name for p in sig.parameters.values()
        if p.name != "self" and p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)
    ]


class BaseSolver(ABC):
    """Convenience base: parameter listing, ``repr``, and the trivial cases of ``solve``.

    Subclasses implement :meth:`_solve`; :meth:`solve` first answers instances that are
    infeasible (with the reason) or have one agent, so every solver handles them alike.
    """

    name: ClassVar[str] = ""
    tags: ClassVar[SolverTags]
    #: A version string stored with results; bump when the algorithm changes.
    version: ClassVar[str] = "1"

    @classmethod
    def warm_up(cls) -> None:
        """Compile (or load from numba's cache) the kernels a timed solve would otherwise
        compile itself; by default nothing.

        Called at most once per process and class by :func:`warm_up_once`, outside the timed
        region: by :func:`orderbench.solve.solve` before it starts the clock and by the
        harness's worker in its warm-up phase.  Override it when the warm-up solves of
        small instances do not reach some compiled code path (for example an engine used
        only for large n), calling those kernels on tiny inputs of the types the solve uses.
        It must not depend on options, and must take well under a second once the kernels
        are cached.
        """

    def get_params(self) -> dict[str, Any]:
        return {name: getattr(self, name) for name in constructor_params(type(self))}

    def set_params(self, **params: Any) -> BaseSolver:
        valid = set(constructor_params(type(self)))
        for key, value in params.items():
            if key not in valid:
                raise ValueError(f"{type(self).__name__} has no option {key!r}; options: {sorted(valid)}")
            setattr(self, key, value)
        return self

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.get_params().items())
        return f"{type(self).__name__}({args})"

    def clone(self) -> Self:
        """A new solver of the same class with (deep copies of) the same options."""
        return clone(self)

    def solve(self, problem: Problem, *, time_limit_s: float, seed: int,
              progress: Progress | None = None) -> SolverResult:
        """Solve ``problem``; ``progress`` (optional) receives incumbents and bounds.

        Without ``progress`` a private one is used, so :meth:`_solve` may always report.
        """
        if str(problem.kind) not in self.tags.problems:
            raise ValueError(f"solver {self.name!r} does not solve {problem.kind} problems")
        if time_limit_s <= 0:
            raise ValueError(f"time_limit_s must be positive, got {time_limit_s}")
        if not problem.is_feasible():
            return SolverResult(Status.INFEASIBLE, message=problem.infeasibility_reason() or "")
        if problem.n == 1:
            if progress is not None:
                progress.incumbent(Solution(()), 0.0)
                progress.bound(0.0)
            return SolverResult(Status.OPTIMAL, Solution(()), bound=0.0, objective=0.0)
        if accepts_progress(self._solve):
            return self._solve(problem, time_limit_s=time_limit_s, seed=seed,
                               progress=progress if progress is not None else Progress())
        return self._solve(problem, time_limit_s=time_limit_s, seed=seed)

    @abstractmethod
    def _solve(self, problem: Problem, *, time_limit_s: float, seed: int) -> SolverResult:
        """Solve a feasible problem with n >= 2 (the cases :meth:`solve` leaves over).

        Built-in solvers add a keyword ``progress: Progress`` (always given then) and report
        to it; see :mod:`orderbench.progress`.
        """


#: Solver classes whose :meth:`BaseSolver.warm_up` ran in this process.
_WARMED_UP: set[type] = set()


def warm_up_once(cls: type) -> None:
    """Run ``cls.warm_up()`` the first time it is asked for in this process (a class without
    one, such as a plug-in that does not derive from :class:`BaseSolver`, needs nothing)."""
    if cls in _WARMED_UP:
        return
    hook = getattr(cls, "warm_up", None)
    if callable(hook):
        hook()
    _WARMED_UP.add(cls)


SolverT = TypeVar("SolverT")


def clone(solver: SolverT) -> SolverT:
    """A fresh solver of the same class, built from deep copies of ``solver.get_params()``.

    This is the operation the protocol's "constructor only stores options" rule makes
    possible: a benchmark harness clones a configured solver for every job, so no state
    of one solve leaks into the next, and stores ``get_params()`` with the result.

    Raises
    ------
    TypeError
        If the solver has no ``get_params`` or its constructor rejects what
        ``get_params`` returned (the constructor does not store its options as given).
    """
    get_params = getattr(solver, "get_params", None)
    if not callable(get_params):
        raise TypeError(f"{type(solver).__name__} has no get_params(): it cannot be cloned")
    params = copy.deepcopy(get_params())
    try:
        return type(solver)(**params)
    except TypeError as exc:
        raise TypeError(f"{type(solver).__name__}(**get_params()) failed ({exc}): the "
                        "constructor must take exactly the options get_params() returns") from None
