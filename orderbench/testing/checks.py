"""The named checks of the conformance kit.

Each check is a small function ``check_x(solver, kind, settings)`` that returns when the
solver keeps one part of the contract of :mod:`orderbench.solver_api` and raises
:class:`CheckFailed` with a reason a plug-in author can act on when it does not.  Checks
of the solver object itself take ``kind=None``; the others run once per problem the solver
supports.  Which checks apply follows from the solver's :class:`SolverTags` only, never from
its class or name.
"""

from __future__ import annotations

import copy
import hashlib
import importlib.util
import inspect
import json
import math
import pickle
import threading
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from orderbench.generate import generate
from orderbench.problems import Problem, ProblemKind, make_problem
from orderbench.solution import Status
from orderbench.solver_api import Solver, SolverTags, clone, constructor_params
from orderbench.testing._support import (
    CheckFailed,
    Findings,
    Run,
    close,
    has_verified_solution,
    params_difference,
    solve_instance,
    solve_problem,
    values_equal,
    where,
)
from orderbench.testing.instances import (
    InstanceSpec,
    equal_orientations_instance,
    family_instance,
    family_specs,
    infeasible_instance,
    optimum,
)
from orderbench.testing.settings import KitSettings

CheckFunc = Callable[[Any, "ProblemKind | None", KitSettings], None]


@dataclass(frozen=True)
class Check:
    """A named check and when it applies.

    Attributes
    ----------
    name : str
        Stable name, the key of ``expected_failed_checks``.
    description : str
        What the check pins down, one line.
    func : callable
        ``func(solver, kind, settings)``; raises CheckFailed or CheckSkipped.
    per_problem : bool
        Run once per supported problem (else once, with ``kind=None``).
    applies : callable
        ``applies(tags)`` returns None when the check applies, else why not.
    """

    name: str
    description: str
    func: CheckFunc
    per_problem: bool = True
    applies: Callable[[SolverTags], str | None] = lambda tags: None


def _require_solution(run: Run, findings: Findings) -> bool:
    if has_verified_solution(run):
        return True
    findings.add(f"{run.where}: expected a verified solution, got {run.describe()}")
    return False


# ---------------------------------------------------------------- the solver object


def check_protocol(solver: Any, kind: ProblemKind | None, settings: KitSettings) -> None:
    """``name`` (str), ``tags`` (SolverTags), ``get_params()`` (dict) and
    ``solve(problem, *, time_limit_s, seed)``."""
    findings = Findings()
    name = getattr(solver, "name", None)
    if not isinstance(name, str) or not name:
        findings.add(f"name must be a non-empty str, got {name!r}")
    tags = getattr(solver, "tags", None)
    if not isinstance(tags, SolverTags):
        findings.add(f"tags must be a SolverTags, got {type(tags).__name__}")
    get_params = getattr(solver, "get_params", None)
    if not callable(get_params):
        findings.add("get_params() is missing")
    else:
        params = get_params()
        if not isinstance(params, dict) or not all(isinstance(k, str) for k in params):
            findings.add(f"get_params() must return a dict with str keys, got {params!r}")
    solve = getattr(solver, "solve", None)
    if not callable(solve):
        findings.add("solve() is missing")
    else:
        sig = inspect.signature(solve)
        takes_kwargs = any(p.kind is p.VAR_KEYWORD for p in sig.parameters.values())
        for arg in ("time_limit_s", "seed"):
            p = sig.parameters.get(arg)
            if p is None and not takes_kwargs:
                findings.add(f"solve() must accept the keyword argument {arg}")
            elif p is not None and p.kind is p.POSITIONAL_ONLY:
                findings.add(f"solve() must accept {arg} by keyword")
    if not findings and not isinstance(solver, Solver):
        findings.add("the object does not satisfy orderbench.solver_api.Solver")
    findings.raise_if_any()


def check_constructor_stores_params(solver: Any, kind: ProblemKind | None,
                                    settings: KitSettings) -> None:
    """The constructor only stores its options, unchanged, under their own names (and sets
    no other attribute), so that ``get_params()`` lists them and ``clone`` rebuilds an
    equal solver."""
    cls = type(solver)
    sig = inspect.signature(cls.__init__)
    if any(p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD) for p in sig.parameters.values()):
        raise CheckFailed("the constructor takes *args or **kwargs: name every option, so "
                          "get_params() can list it")
    names = constructor_params(cls)
    params = solver.get_params()
    findings = Findings()
    if set(params) != set(names):
        findings.add(f"get_params() returns {sorted(params)}, the constructor takes {names}")
    for name in names:
        if not hasattr(solver, name):
            findings.add(f"option {name!r} is not stored as the attribute self.{name}")
        elif name in params and not values_equal(getattr(solver, name), params[name]):
            findings.add(f"get_params()[{name!r}] differs from self.{name}")
    defaults = {p.name: p.default for p in sig.parameters.values()
                if p.name in names and p.default is not p.empty}
    if len(defaults) == len(names):
        stored = cls().get_params()
        for name, default in defaults.items():
            if name in stored and not values_equal(stored[name], default):
                findings.add(f"{cls.__name__}() stores {name}={stored[name]!r}, but the default "
                             f"is {default!r}: store options unchanged (validate them in solve)")
    try:
        copy_ = clone(solver)
    except TypeError as exc:
        findings.add(str(exc))
    else:
        extra = sorted(set(getattr(copy_, "__dict__", {})) - set(names))
        if extra:
            findings.add(f"the constructor sets attributes that are not options: "
                         f"{', '.join(extra)} (compute them in solve)")
        diff = params_difference(params, copy_.get_params())
        if type(copy_) is not cls:
            findings.add(f"clone() returned a {type(copy_).__name__}")
        elif diff:
            findings.add(f"clone(solver) has other options than the solver: {'; '.join(diff)}")
    findings.raise_if_any()


def check_solver_pickles(solver: Any, kind: ProblemKind | None, settings: KitSettings) -> None:
    """The solver pickles and unpickles to an equal-options solver (for worker processes)."""
    try:
        loaded = pickle.loads(pickle.dumps(solver))
    except Exception as exc:
        raise CheckFailed(f"pickling the solver failed: {type(exc).__name__}: {exc}") from exc
    if type(loaded) is not type(solver):
        raise CheckFailed(f"unpickled a {type(loaded).__name__}, not a {type(solver).__name__}")
    diff = params_difference(solver.get_params(), loaded.get_params())
    if diff:
        raise CheckFailed(f"the unpickled solver has other options: {'; '.join(diff)}")


# ---------------------------------------------------------------- solutions


def check_verified_on_families(solver: Any, kind: ProblemKind, settings: KitSettings) -> None:
    """Returns a solution that passes the verifier on every generator family."""
    findings = Findings()
    for spec in family_specs(settings.family_size(solver.tags), settings.family_seeds):
        run = solve_instance(solver, spec.make(), kind,
                             time_limit_s=settings.solve_time_limit_s(solver.tags))
        _require_solution(run, findings)
    findings.raise_if_any()


def check_small_n(solver: Any, kind: ProblemKind, settings: KitSettings) -> None:
    """Handles n = 1, 2, 3: a verified solution (no meetings and cost 0 for n = 1)."""
    findings = Findings()
    for n in settings.small_ns:
        run = solve_instance(solver, family_instance("uniform", n, 7), kind,
                             time_limit_s=settings.solve_time_limit_s(solver.tags))
        if _require_solution(run, findings) and n == 1 and run.record.cost != 0.0:
            findings.add(f"{run.where}: n = 1 costs 0, got {run.record.cost}")
    findings.raise_if_any()


def check_infeasible_instance(solver: Any, kind: ProblemKind, settings: KitSettings) -> None:
    """Reports an instance without solutions as status ``infeasible`` (no crash, no answer)."""
    run = solve_instance(solver, infeasible_instance(kind), kind,
                         time_limit_s=settings.solve_time_limit_s(solver.tags))
    if run.status is not Status.INFEASIBLE:
        raise CheckFailed(f"{run.where}: expected status infeasible, got {run.describe()}")


def check_equal_orientations(solver: Any, kind: ProblemKind, settings: KitSettings) -> None:
    """Solves a feasible instance in which some pairs have equal orientations (cannot meet)."""
    findings = Findings()
    run = solve_instance(solver, equal_orientations_instance(kind), kind,
                         time_limit_s=settings.solve_time_limit_s(solver.tags))
    _require_solution(run, findings)
    findings.raise_if_any()


def _array_digest(a: np.ndarray) -> tuple[str, bool]:
    arr = np.ascontiguousarray(a)
    return hashlib.sha256(arr.tobytes()).hexdigest(), bool(a.flags.writeable)


def _snapshot(problem: Problem) -> dict[str, Any]:
    """Everything of the input a solver could change: agents, metadata, derived arrays."""
    inst = problem.instance
    snap: dict[str, Any] = {
        "instance content (content_sha256)": inst.content_sha256(),
        "instance.name": inst.name,
        "instance.meta": json.dumps(inst.meta, sort_keys=True, default=repr),
        "instance.reference": json.dumps(inst.reference, sort_keys=True, default=repr),
        "instance.positions": _array_digest(inst.positions),
        "instance.orientations": _array_digest(inst.orientations),
        "instance.meeting_points": _array_digest(inst.meeting_points),
        "instance.can_meet": _array_digest(inst.can_meet),
    }
    names = (("points", "distance_matrix", "cost_matrix") if problem.kind is
             ProblemKind.NO_PROPAGATION else ("candidate_meetings",))
    for name in names:
        snap[f"problem.{name}"] = _array_digest(getattr(problem, name))
    return snap


def check_does_not_mutate_input(solver: Any, kind: ProblemKind, settings: KitSettings) -> None:
    """Leaves the problem, its instance (content hash, metadata, read-only arrays) and its
    own options as they were."""
    # A fresh instance, not the kit's cached one: a mutating solver must not spoil others.
    instance = generate("uniform", settings.family_size(solver.tags), 3)
    problem = make_problem(instance, kind)
    before = _snapshot(problem)
    params_before = copy.deepcopy(solver.get_params())
    solve_problem(solver, problem, time_limit_s=settings.solve_time_limit_s(solver.tags))
    after = _snapshot(problem)
    findings = Findings()
    for key, value in before.items():
        if after[key] == value:
            continue
        if isinstance(value, tuple) and value[0] == after[key][0]:
            findings.add(f"{key} was made writeable")
        else:
            findings.add(f"{key} changed during solve()")
    diff = params_difference(params_before, solver.get_params())
    if diff:
        findings.add(f"solve() changed the solver's options: {'; '.join(diff)}")
    findings.raise_if_any()


def check_deterministic(solver: Any, kind: ProblemKind, settings: KitSettings) -> None:
    """The same seed gives the same result: again after solving another instance, and with
    a fresh clone."""
    tl = settings.solve_time_limit_s(solver.tags)
    n = settings.family_size(solver.tags)
    first_inst = family_instance("uniform", n, 11)
    other_inst = family_instance("clustered", n, 12)
    first = solve_instance(solver, first_inst, kind, time_limit_s=tl, seed=5)
    solve_instance(solver, other_inst, kind, time_limit_s=tl, seed=5)
    again = solve_instance(solver, first_inst, kind, time_limit_s=tl, seed=5)
    fresh = solve_instance(clone(solver), first_inst, kind, time_limit_s=tl, seed=5)
    findings = Findings()
    if solver.tags.anytime:
        hint = (" (a solver that stops on wall-clock time depends on machine speed: stop on "
                "an iteration budget, or set tags.deterministic=False)")
    else:
        hint = (" (draw every random choice from numpy.random.default_rng(seed), never from "
                "global random state, and keep no state between solves)")
    for label, run in (("solving it again after another instance", again),
                       ("a fresh clone", fresh)):
        if (run.status, run.meetings) != (first.status, first.meetings):
            findings.add(f"{first.where} with seed 5: {label} gave {run.describe()} "
                         f"{_meetings_text(run)}, the first solve {first.describe()} "
                         f"{_meetings_text(first)}")
    if findings:
        findings.items[-1] += hint
    findings.raise_if_any()


def _meetings_text(run: Run) -> str:
    m = run.meetings
    return "[no solution]" if m is None else "[" + " ".join(f"{i}->{j}" for i, j in m) + "]"


# ---------------------------------------------------------------- claims


#: Runs on the brute-force instances, shared by the claim checks of one solver
#: configuration (they look at different parts of the same results), oldest dropped first.
_CLAIM_RUNS: OrderedDict[tuple[Any, ...], Run] = OrderedDict()
_CLAIM_RUNS_MAX = 512


def _brute_force_runs(solver: Any, kind: ProblemKind, settings: KitSettings,
                      specs: tuple[InstanceSpec, ...]) -> list[tuple[Run, float]]:
    out = []
    tl = settings.solve_time_limit_s(solver.tags)
    config = (type(solver).__module__, type(solver).__qualname__, repr(solver.get_params()))
    for spec in specs:
        spec = spec.capped(solver.tags.max_n)
        opt = optimum(spec.family, spec.n, spec.seed, str(kind))
        if not opt.feasible or opt.cost is None:
            continue  # generated families are feasible; keep the kit robust all the same
        key = (*config, spec, str(kind), tl)
        run = _CLAIM_RUNS.get(key)
        if run is None:
            run = solve_instance(solver, spec.make(), kind, time_limit_s=tl)
            _CLAIM_RUNS[key] = run
            while len(_CLAIM_RUNS) > _CLAIM_RUNS_MAX:
                _CLAIM_RUNS.popitem(last=False)
        out.append((run, opt.cost))
    return out


def check_matches_brute_force(solver: Any, kind: ProblemKind, settings: KitSettings) -> None:
    """An exact solver proves optimality on small instances (n <= 6) of several families
    and its cost equals the brute-force optimum."""
    findings = Findings()
    for run, opt in _brute_force_runs(solver, kind, settings, settings.brute_force_specs):
        if run.status is not Status.OPTIMAL:
            findings.add(f"{run.where}: an exact solver should prove optimality here, got "
                         f"{run.describe()}")
        elif not close(run.record.cost, opt, settings.cost_rtol):
            findings.add(f"{run.where}: claims optimal at cost {run.record.cost:.12g}, the "
                         f"brute-force optimum is {opt:.12g}")
    findings.raise_if_any()


def check_optimal_claims_true(solver: Any, kind: ProblemKind, settings: KitSettings) -> None:
    """A heuristic that reports status ``optimal`` is right: its cost is the brute-force
    optimum."""
    findings = Findings()
    specs = settings.brute_force_specs[:settings.claims_specs_heuristic]
    for run, opt in _brute_force_runs(solver, kind, settings, specs):
        if run.status is Status.OPTIMAL and not close(run.record.cost, opt, settings.cost_rtol):
            findings.add(f"{run.where}: claims optimal at cost {run.record.cost:.12g}, the "
                         f"brute-force optimum is {opt:.12g}")
    findings.raise_if_any()


def check_bound_not_above_cost(solver: Any, kind: ProblemKind, settings: KitSettings) -> None:
    """A reported lower bound never exceeds the verified cost or the brute-force optimum,
    and a solver tagged ``returns_bound`` reports one."""
    findings = Findings()
    seen_bound = False
    tol = settings.cost_rtol
    for run, opt in _brute_force_runs(solver, kind, settings, settings.brute_force_specs):
        bound = run.result.bound
        if bound is None:
            # The record of an optimal result carries its cost as the (implied) bound.
            seen_bound = seen_bound or run.status is Status.OPTIMAL
            continue
        seen_bound = True
        cost = run.record.cost
        if not math.isfinite(bound):
            findings.add(f"{run.where}: bound {bound!r} is not a finite number (use None for "
                         "no bound)")
        elif cost is None and run.result.solution is not None:
            findings.add(f"{run.where}: {run.describe()}")
        elif cost is not None and bound > cost * (1 + tol) + 1e-12:
            findings.add(f"{run.where}: bound {bound:.12g} exceeds the verified cost {cost:.12g}")
        elif bound > opt * (1 + tol) + 1e-12:
            findings.add(f"{run.where}: bound {bound:.12g} exceeds the brute-force optimum "
                         f"{opt:.12g}")
    if solver.tags.returns_bound and not seen_bound:
        findings.add("tags.returns_bound is True, but no result carried a bound")
    findings.raise_if_any()


def check_result_pickles(solver: Any, kind: ProblemKind, settings: KitSettings) -> None:
    """The result pickles to an equal result, and its stats serialise as docs/spec.md §5 JSON."""
    run = solve_instance(solver, family_instance("uniform", min(5, solver.tags.max_n or 5), 2),
                         kind, time_limit_s=settings.solve_time_limit_s(solver.tags))
    result = run.result
    try:
        loaded = pickle.loads(pickle.dumps(result))
    except Exception as exc:
        raise CheckFailed(f"{run.where}: pickling the SolverResult failed: "
                          f"{type(exc).__name__}: {exc}") from exc
    findings = Findings()
    for attr in ("status", "solution", "bound", "objective", "stats", "message"):
        if not values_equal(getattr(result, attr), getattr(loaded, attr)):
            findings.add(f"{run.where}: result.{attr} changed in a pickle round trip")
    try:
        run.record.to_json()
    except (TypeError, ValueError) as exc:
        findings.add(f"{run.where}: the result does not serialise to JSON (stats must be "
                     f"JSON values, finite numbers): {exc}")
    findings.raise_if_any()


def check_honours_time_limit(solver: Any, kind: ProblemKind, settings: KitSettings) -> None:
    """Returns within the time limit (with slack) on a moderately sized instance, with a
    valid status, and an anytime solver with a solution."""
    tags = solver.tags
    # Warm up first, so one-off costs (JIT compilation, imports) are not timed.
    solve_instance(solver, family_instance("uniform", min(5, tags.max_n or 5), 22), kind,
                   time_limit_s=settings.solve_time_limit_s(tags))
    n = settings.limit_check_size(kind, tags)
    limit = settings.limit_check_time_limit_s
    allowed = settings.allowed_s(limit)
    instance = family_instance("uniform", n, 21)
    run = _solve_with_deadline(solver, instance, kind, limit,
                               wait_s=2 * allowed + settings.limit_abandon_s)
    findings = Findings()
    if run.elapsed_s > allowed:
        findings.add(f"{run.where}: took {run.elapsed_s:.2f} s with time_limit_s={limit:g} "
                     f"(allowed {allowed:.2f} s)")
    if not (run.status.has_solution or run.status is Status.TIMEOUT):
        findings.add(f"{run.where}: expected optimal, feasible or timeout, got {run.describe()}")
    elif tags.anytime and run.status is Status.TIMEOUT:
        findings.add(f"{run.where}: an anytime solver should return its best solution at the "
                     "time limit, got status timeout")
    findings.raise_if_any()


def _solve_with_deadline(solver: Any, instance: Any, kind: ProblemKind, limit: float,
                         wait_s: float) -> Run:
    """:func:`solve_instance` in a daemon thread, abandoned after ``wait_s`` seconds.

    A solver that ignores its limit altogether must fail this check, not hang the kit.
    Python cannot stop the thread: it runs on in the background until the solver returns
    or the process exits, which is acceptable for a solver that has already failed.
    """
    box: dict[str, Any] = {}

    def target() -> None:
        try:
            box["run"] = solve_instance(solver, instance, kind, time_limit_s=limit)
        except CheckFailed as exc:
            box["failed"] = exc

    thread = threading.Thread(target=target, name="orderbench-time-limit-check", daemon=True)
    thread.start()
    thread.join(wait_s)
    if thread.is_alive():
        raise CheckFailed(f"{where(instance, kind)}: no answer {wait_s:.1f} s after a "
                          f"time_limit_s={limit:g} solve started (abandoned)")
    if "failed" in box:
        raise box["failed"]
    return box["run"]


# ---------------------------------------------------------------- the list


def _only_exact(tags: SolverTags) -> str | None:
    return None if tags.exact else "not an exact solver"


def _only_heuristic(tags: SolverTags) -> str | None:
    return None if not tags.exact else "exact solvers are held to matches_brute_force"


def _only_deterministic(tags: SolverTags) -> str | None:
    return None if tags.deterministic else "tags.deterministic is False"


def _only_with_bounds(tags: SolverTags) -> str | None:
    return None if tags.returns_bound or tags.exact else "reports no bound"


CHECKS: tuple[Check, ...] = (
    Check("protocol", "name, tags, get_params() and solve(problem, *, time_limit_s, seed)",
          check_protocol, per_problem=False),
    Check("constructor_stores_params", "the constructor only stores its options; clone() "
          "gives an equal-options solver", check_constructor_stores_params, per_problem=False),
    Check("solver_pickles", "the solver pickles", check_solver_pickles, per_problem=False),
    Check("verified_on_families", "a verified solution on every generator family",
          check_verified_on_families),
    Check("small_n", "n = 1, 2, 3 are handled", check_small_n),
    Check("infeasible_instance", "an infeasible instance gives status infeasible",
          check_infeasible_instance),
    Check("equal_orientations", "pairs that cannot meet are handled", check_equal_orientations),
    Check("does_not_mutate_input", "the input and the options are left unchanged",
          check_does_not_mutate_input),
    Check("deterministic", "the same seed gives the same result", check_deterministic,
          applies=_only_deterministic),
    Check("matches_brute_force", "an exact solver matches brute force for n <= 6",
          check_matches_brute_force, applies=_only_exact),
    Check("optimal_claims_true", "status optimal only at the optimum",
          check_optimal_claims_true, applies=_only_heuristic),
    Check("bound_not_above_cost", "a reported bound never exceeds the cost",
          check_bound_not_above_cost, applies=_only_with_bounds),
    Check("result_pickles", "the result pickles and serialises", check_result_pickles),
    Check("honours_time_limit", "returns within the time limit", check_honours_time_limit),
)

CHECK_NAMES: tuple[str, ...] = tuple(c.name for c in CHECKS)


def missing_dependencies(tags: SolverTags) -> list[str]:
    """The optional dependencies of a solver that cannot be imported here."""
    missing = []
    for dep in tags.optional_dependencies:
        try:
            found = importlib.util.find_spec(dep) is not None
        except (ImportError, ValueError):  # a dotted name whose parent is missing
            found = False
        if not found:
            missing.append(dep)
    return missing
