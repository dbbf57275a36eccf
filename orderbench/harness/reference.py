"""Reference values per (instance, problem): best known value, best proven bound, gaps.

Sources, for each instance (by name and content hash) and problem:

- the instance file's ``reference`` block (SPEC 4): ``value`` is a best known cost,
  ``bound`` a proven lower bound;
- every stored job with a verified solution (its verifier cost) and every stored job's
  reported bound (``optimal``, ``feasible`` or ``timeout`` jobs; ``invalid`` and ``error``
  jobs are not trusted).

``best_known`` is the smallest of these values, ``best_bound`` the largest bound;
``gap = cost / best_known - 1``.  A verified cost below the best proven bound is
impossible for correct code (the verifier computed the cost, some solver or file claimed
the bound): :func:`bound_violations` lists every such job so the report can flag it.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd

#: Relative tolerance of "below the bound" and of ties between costs.
REL_TOL = 1e-6
#: Absolute slack for costs near zero.
ABS_TOL = 1e-9

SOLVED_STATUSES = ("optimal", "feasible", "infeasible")
SOLUTION_STATUSES = ("optimal", "feasible")
PROVEN_STATUSES = ("optimal", "infeasible")
TRUSTED_BOUND_STATUSES = ("optimal", "feasible", "timeout")

KEY = ["instance", "instance_sha256", "problem"]
REFERENCE_COLUMNS = KEY + ["best_known", "best_known_source", "best_bound", "best_bound_source",
                           "proven_optimal", "proven_infeasible"]


def _file_references(instances: pd.DataFrame) -> pd.DataFrame:
    rows = []
    for rec in instances.itertuples(index=False):
        try:
            ref = json.loads(rec.reference) if isinstance(rec.reference, str) else (rec.reference or {})
        except json.JSONDecodeError:
            ref = {}
        for problem, block in (ref or {}).items():
            if not isinstance(block, dict):
                continue
            value, bound = block.get("value"), block.get("bound")
            source = f"instance file ({block.get('source', 'reference')})"
            rows.append({"instance": rec.name, "instance_sha256": rec.sha256, "problem": problem,
                         "value": _finite(value), "bound": _finite(bound), "source": source})
    return pd.DataFrame(rows, columns=KEY + ["value", "bound", "source"])


def _finite(x: object) -> float | None:
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        return None
    return float(x) if math.isfinite(x) else None


def reference_table(jobs: pd.DataFrame, instances: pd.DataFrame | None = None) -> pd.DataFrame:
    """One row per (instance, sha256, problem) with the best known value and bound.

    Parameters
    ----------
    jobs : DataFrame
        Stored jobs with columns instance, instance_sha256, problem, solver, seed, status,
        cost, bound.
    instances : DataFrame, optional
        Stored instances with columns name, sha256, reference (JSON text or dict).
    """
    cands = []  # (key..., kind, value, source)
    if instances is not None and len(instances):
        for r in _file_references(instances).itertuples(index=False):
            if r.value is not None:
                cands.append((r.instance, r.instance_sha256, r.problem, "value", r.value, r.source))
            if r.bound is not None:
                cands.append((r.instance, r.instance_sha256, r.problem, "bound", r.bound, r.source))
    for r in jobs.itertuples(index=False):
        src = f"{r.solver} (seed {r.seed})"
        if r.status in SOLUTION_STATUSES and _finite(r.cost) is not None:
            cands.append((r.instance, r.instance_sha256, r.problem, "value", float(r.cost), src))
        if r.status in TRUSTED_BOUND_STATUSES and _finite(r.bound) is not None:
            cands.append((r.instance, r.instance_sha256, r.problem, "bound", float(r.bound), src))
        if r.status == "infeasible":
            cands.append((r.instance, r.instance_sha256, r.problem, "infeasible", 0.0, src))
    cand = pd.DataFrame(cands, columns=KEY + ["kind", "value", "source"])
    keys = pd.concat([jobs[KEY], cand[KEY]], ignore_index=True).drop_duplicates()
    out = []
    for key, group in cand.groupby(KEY, sort=True) if len(cand) else []:
        values = group[group.kind == "value"].sort_values("value", kind="stable")
        bounds = group[group.kind == "bound"].sort_values("value", ascending=False, kind="stable")
        best = float(values.value.iloc[0]) if len(values) else None
        bound = float(bounds.value.iloc[0]) if len(bounds) else None
        proven = bool(best is not None and bound is not None
                      and bound >= best * (1 - REL_TOL) - ABS_TOL)
        out.append(dict(zip(KEY, key), best_known=best,
                        best_known_source=values.source.iloc[0] if len(values) else None,
                        best_bound=bound,
                        best_bound_source=bounds.source.iloc[0] if len(bounds) else None,
                        proven_optimal=proven,
                        proven_infeasible=bool((group.kind == "infeasible").any())))
    table = pd.DataFrame(out, columns=REFERENCE_COLUMNS)
    table = keys.merge(table, on=KEY, how="left")
    table["proven_optimal"] = table["proven_optimal"].fillna(False).astype(bool)
    table["proven_infeasible"] = table["proven_infeasible"].fillna(False).astype(bool)
    return table.sort_values(KEY, kind="stable").reset_index(drop=True)


def gap(cost: float | None, best_known: float | None) -> float:
    """``cost / best_known - 1`` (NaN without a cost or reference; a zero optimum gives 0
    for a zero cost and inf otherwise)."""
    if cost is None or best_known is None or not np.isfinite(cost) or not np.isfinite(best_known):
        return math.nan
    if best_known <= ABS_TOL:
        return 0.0 if cost <= ABS_TOL else math.inf
    return max(0.0, cost / best_known - 1.0)


def with_references(jobs: pd.DataFrame, references: pd.DataFrame) -> pd.DataFrame:
    """The jobs with columns best_known, best_bound and gap added."""
    merged = jobs.merge(references[KEY + ["best_known", "best_bound"]], on=KEY, how="left")
    merged["gap"] = [gap(c, b) if pd.notna(c) and pd.notna(b) else math.nan
                     for c, b in zip(merged["cost"], merged["best_known"])]
    return merged


def bound_violations(jobs: pd.DataFrame, references: pd.DataFrame) -> pd.DataFrame:
    """Jobs whose verified cost lies below the best proven bound: a bug somewhere.

    Returns the offending jobs with the bound and where it came from.
    """
    merged = jobs.merge(references[KEY + ["best_bound", "best_bound_source"]], on=KEY, how="left")
    # As floats: a column of Nones (no job reported a bound) is object-typed, and comparing
    # it warned "invalid value encountered in less" into every report's output.
    cost = pd.to_numeric(merged["cost"], errors="coerce").astype(float)
    bound = pd.to_numeric(merged["best_bound"], errors="coerce").astype(float)
    has = cost.notna() & bound.notna()
    below = has & (cost.where(has, 0.0) < bound.where(has, 0.0) * (1 - REL_TOL) - ABS_TOL)
    cols = KEY + ["solver", "seed", "status", "cost", "best_bound", "best_bound_source"]
    return merged.loc[below, cols].reset_index(drop=True)


def reference_conflicts(references: pd.DataFrame) -> pd.DataFrame:
    """(instance, problem) whose instance-file value lies below the best proven bound.

    An instance file's ``reference.value`` is taken as a best known cost without a
    solution to verify.  When it lies below a proven lower bound, either the file or the
    bound is wrong, and every gap of that case is measured against an impossible value;
    the report flags it with the bound violations.  (A *verified* cost below the bound is
    already listed by :func:`bound_violations`.)
    """
    value = pd.to_numeric(references["best_known"], errors="coerce").astype(float)
    bound = pd.to_numeric(references["best_bound"], errors="coerce").astype(float)
    from_file = references["best_known_source"].fillna("").astype(str).str.startswith("instance file")
    has = value.notna() & bound.notna() & from_file
    below = has & (value.where(has, 0.0) < bound.where(has, 0.0) * (1 - REL_TOL) - ABS_TOL)
    cols = KEY + ["best_known", "best_known_source", "best_bound", "best_bound_source"]
    return references.loc[below, cols].reset_index(drop=True)
