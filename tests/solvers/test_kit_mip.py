"""The kit's MIP plumbing: backend parsing and "auto" resolution, running a PuLP model on
each backend (bound, MIP start, silence), and the relative gap."""

from __future__ import annotations

import os

import pulp
import pytest

from orderbench.solvers.kit import mip
from orderbench.solvers.kit.mip import (
    AUTO_PREFERENCE,
    BACKEND_CHOICES,
    MIP_GAP_REL,
    MipBackend,
    gap_lower_bound,
    parse_backend,
    resolve_backend,
)
from orderbench.solvers.kit.pulp_backends import MipSettings, add_variable, run_model
from orderbench.solvers.kit.silence import stdout_silenced


def test_backend_choices_are_auto_cbc_highs():
    """One vocabulary for every milp: auto, cbc, highs; auto prefers CBC."""
    assert BACKEND_CHOICES == ("auto", "cbc", "highs")
    assert AUTO_PREFERENCE == (MipBackend.CBC, MipBackend.HIGHS)
    assert parse_backend("auto") is None
    assert parse_backend("cbc") is MipBackend.CBC and parse_backend("highs") is MipBackend.HIGHS
    assert parse_backend(MipBackend.HIGHS) is MipBackend.HIGHS


@pytest.mark.parametrize("bad", ["gurobi", "CBC", "", None, 1])
def test_unknown_backends_are_refused_with_the_choices(bad):
    """Anything else is a ValueError naming the solver, the option and the choices."""
    with pytest.raises(ValueError, match=r"milp: backend must be one of auto, cbc, highs"):
        resolve_backend(bad, solver="milp")


def test_auto_resolves_to_cbc_here():
    """Both backends are installed in the test environment (CBC ships with PuLP, highspy
    is a dependency); auto is CBC, as the milps defaulted to before the kit."""
    assert mip.backend_available(MipBackend.CBC) and mip.backend_available(MipBackend.HIGHS)
    assert resolve_backend("auto") is MipBackend.CBC
    assert resolve_backend("highs") is MipBackend.HIGHS


def test_auto_falls_back_and_missing_backends_are_named(monkeypatch):
    """Without CBC auto takes HiGHS; a named backend that is missing, or none at all for
    auto, is a ValueError saying what to install."""
    monkeypatch.setattr(mip, "backend_available", lambda b: b is MipBackend.HIGHS)
    assert resolve_backend("auto") is MipBackend.HIGHS
    with pytest.raises(ValueError, match="milp: backend 'cbc' needs PuLP's bundled CBC"):
        resolve_backend("cbc")
    monkeypatch.setattr(mip, "backend_available", lambda b: False)
    with pytest.raises(ValueError, match="backend 'auto' found no MILP solver"):
        resolve_backend("auto")
    with pytest.raises(ValueError, match="needs the highspy package, which is not installed"):
        resolve_backend("highs")


def test_gap_lower_bound_is_the_objective_less_the_relative_gap():
    """A run optimal within MIP_GAP_REL proves objective * (1 - MIP_GAP_REL)."""
    assert MIP_GAP_REL == 1e-9
    assert gap_lower_bound(100.0) == pytest.approx(100.0 - 1e-7, rel=1e-15)
    assert gap_lower_bound(0.0) == 0.0


def _knapsack() -> tuple[pulp.LpProblem, list[pulp.LpVariable]]:
    """max 5a + 4b + 3c s.t. 2a + 3b + c <= 5 (binaries), as a minimisation: optimum -9 at
    a = b = 1, c = 0."""
    prob = pulp.LpProblem("knapsack", pulp.LpMinimize)
    xs = [add_variable(prob, name, 0, 1, cat="Binary") for name in ("a", "b", "c")]
    prob += -5 * xs[0] - 4 * xs[1] - 3 * xs[2]
    prob += 2 * xs[0] + 3 * xs[1] + xs[2] <= 5, "capacity"
    return prob, xs


@pytest.mark.parametrize("backend", list(MipBackend))
def test_run_model_solves_and_proves_on_each_backend(backend):
    """Both backends find the optimum -9 and report a proven bound at it."""
    prob, xs = _knapsack()
    run = run_model(prob, backend, MipSettings(10.0, seed=3))
    assert [x.varValue for x in xs] == [1, 1, 0]
    assert pulp.value(prob.objective) == pytest.approx(-9.0)
    assert run.bound is not None and run.bound == pytest.approx(-9.0, abs=1e-6)
    assert run.finished == (backend is MipBackend.CBC)


def test_highs_gets_the_warm_start(monkeypatch):
    """With warm_start the variables' initial values reach Highs.setSolution."""
    import highspy

    given: list[list[float]] = []

    class Recording(highspy.Highs):
        def setSolution(self, solution):  # noqa: N802 - highspy's name
            given.append(list(solution.col_value))
            return super().setSolution(solution)

    monkeypatch.setattr(highspy, "Highs", Recording)
    for warm in (True, False):
        prob, xs = _knapsack()
        for x, v in zip(xs, (1, 0, 1)):
            x.setInitialValue(v)
        run_model(prob, MipBackend.HIGHS, MipSettings(10.0, warm_start=warm))
    assert given == [[1.0, 0.0, 1.0]]


def test_backend_runs_print_nothing(capfd):
    """Neither backend writes to standard output (it would corrupt --json output)."""
    for backend in MipBackend:
        prob, _ = _knapsack()
        run_model(prob, backend, MipSettings(10.0))
    assert capfd.readouterr().out == ""


def test_stdout_silenced_discards_file_descriptor_1(capfd):
    """C-level writes to fd 1 vanish inside the block and come through after it."""
    with stdout_silenced():
        os.write(1, b"banner\n")
    os.write(1, b"after\n")
    assert capfd.readouterr().out == "after\n"
