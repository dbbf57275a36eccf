"""Dolan-Moré performance profiles (Dolan & Moré, Math. Program. 91, 2002).

For a set of cases P (here: the (instance, problem) pairs of one problem kind) and solvers
S, with a measure ``v[p, s]`` (runtime, or cost) that is +inf when s failed on p:

    r[p, s] = v[p, s] / min_s' v[p, s']            (performance ratio)
    rho_s(tau) = |{p : r[p, s] <= tau}| / |P|       (fraction within a factor tau)

``rho_s(1)`` is the fraction of cases where s was best; ``rho_s(tau)`` for large tau the
fraction s solved at all.  A case nobody solved counts against every solver.  The cost
profile leaves out the cases proven infeasible (a verified answer that has no cost: the
ratio is undefined, and counting them would charge every correct solver with a failure);
the runtime profile keeps them (proving infeasibility takes time too).

The value of a solver on a case is the median over its jobs there (several seeds), a
failed job counting as +inf.  Only the cases every solver of the table ran are compared
(:func:`common_cases`): a case some solver was not run on says nothing about it.
Runtimes are floored at :data:`RUNTIME_FLOOR_S` so that timer noise on sub-millisecond
jobs does not make huge ratios.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from orderbench.solution import Status

RUNTIME_FLOOR_S = 1e-3
#: Added to numerator and denominator of cost ratios so a zero optimum (n = 1) gives 1.
COST_EPS = 1e-12

PROFILE_COLUMNS = ["problem", "solver", "tau", "fraction"]


def _values(jobs: pd.DataFrame, measure: str) -> pd.DataFrame:
    """Cases x solvers matrix of the measure (inf where the solver failed)."""
    df = jobs.copy()
    if measure == "runtime":
        ok = df["status"].isin(Status.members_where("is_solved"))
        df["value"] = np.where(ok, np.maximum(df["wall_s"].astype(float), RUNTIME_FLOOR_S), np.inf)
    elif measure == "cost":
        proofs = df["status"] == Status.INFEASIBLE.value
        infeasible = df.loc[proofs, ["instance", "instance_sha256"]]
        proven = set(map(tuple, infeasible.to_numpy()))
        df = df[[(a, b) not in proven for a, b in zip(df["instance"], df["instance_sha256"])]]
        ok = df["status"].isin(Status.members_where("has_solution")) & df["cost"].notna()
        df = df.assign(value=np.where(ok, df["cost"].astype(float), np.inf))
    else:
        raise ValueError(f"measure must be 'runtime' or 'cost', got {measure!r}")
    table = df.pivot_table(index=["instance", "instance_sha256"], columns="solver", values="value",
                           aggfunc="median")
    # NaN: the solver has no job on that case (not run, or skipped above its max_n).  Such
    # a case is left out for every solver: counting it as a failure would charge a solver
    # for a case it was never given, and its curve would plateau below 1 for that reason.
    return table.dropna(axis=0, how="any")


def performance_ratios(jobs: pd.DataFrame, measure: str) -> pd.DataFrame:
    """The ratio matrix ``r[p, s]`` of one problem kind's jobs (cases x solvers)."""
    v = _values(jobs, measure)
    if measure == "cost":
        v = v + COST_EPS
    best = v.min(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        r = v.div(best, axis=0)
    r.loc[~np.isfinite(best)] = np.inf  # nobody solved the case: it counts against all
    return r.fillna(np.inf)


def common_cases(jobs: pd.DataFrame, measure: str = "runtime") -> int:
    """How many cases of one problem kind's jobs every solver ran (what a profile ranks)."""
    return len(_values(jobs, measure))


def performance_profile(jobs: pd.DataFrame, measure: str = "runtime") -> pd.DataFrame:
    """The step points of every solver's profile, per problem kind.

    Returns
    -------
    DataFrame
        Columns ``problem, solver, tau, fraction``: for each solver the sorted finite
        ratios ``tau`` and ``fraction = rho_s(tau)`` just after each step (ties merged).
    """
    rows = []
    for problem, g in jobs.groupby("problem", sort=True):
        r = performance_ratios(g, measure)
        n_cases = len(r)
        for solver in r.columns:
            ratios = np.sort(r[solver].to_numpy())
            ratios = ratios[np.isfinite(ratios)]
            taus, counts = np.unique(ratios, return_counts=True)
            for tau, frac in zip(taus, np.cumsum(counts) / n_cases):
                rows.append({"problem": problem, "solver": solver, "tau": float(tau),
                             "fraction": float(frac)})
    return pd.DataFrame(rows, columns=PROFILE_COLUMNS)


def profile_at(profile: pd.DataFrame, solver: str, tau: float, problem: str | None = None) -> float:
    """``rho_s(tau)`` read off a profile table."""
    p = profile[profile["solver"] == solver]
    if problem is not None:
        p = p[p["problem"] == problem]
    below = p[p["tau"] <= tau]
    return float(below["fraction"].max()) if len(below) else 0.0
