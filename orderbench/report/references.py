"""Reference values per (instance, problem): best known value, best proven bound, gaps.

Sources, for each instance (by name and content hash) and problem:

- the instance file's ``reference`` block (docs/spec.md §4, written by :mod:`orderbench.references`):
  ``value`` is a best known cost, ``bound`` a proven lower bound;
- every stored job with a verified solution (:attr:`Status.has_solution
  <orderbench.solution.Status.has_solution>`: its verifier cost) and every stored job's
  reported bound when :attr:`~orderbench.solution.Status.bound_is_trusted` (``invalid`` and
  ``error`` jobs are not trusted).

``best_known`` is the smallest of these values, ``best_bound`` the largest bound;
``gap = cost / best_known - 1``.  A verified cost below the best proven bound is
impossible for correct code (the verifier computed the cost, some solver or file claimed
the bound): :func:`bound_violations` lists every such job so the report can flag it.

Everything here is a pure function of DataFrames; :func:`orderbench.report.analysis.analyse`
calls each once per store.
"""

from __future__ import annotations

import json
import math
from enum import Enum

import numpy as np
import pandas as pd

from orderbench.solution import Status

#: Relative tolerance of "below the bound" and of ties between costs.
REL_TOL = 1e-6
#: Absolute slack for costs near zero.
ABS_TOL = 1e-9

#: The columns that name one case: an instance (by name and content) and a problem kind.
KEY = ["instance", "instance_sha256", "problem"]
#: Columns of :func:`reference_table`.
REFERENCE_COLUMNS = KEY + ["best_known", "best_known_source", "best_bound", "best_bound_source",
                           "proven_optimal", "proven_infeasible"]
#: Columns of :func:`bound_violations`.
VIOLATION_COLUMNS = KEY + ["solver", "seed", "status", "cost", "best_bound", "best_bound_source"]
#: Columns of :func:`reference_conflicts`.
CONFLICT_COLUMNS = KEY + ["best_known", "best_known_source", "best_bound", "best_bound_source"]

#: Columns of the candidate frame: one claim about a case each.
_CANDIDATE_COLUMNS = KEY + ["kind", "value", "source"]


class _Claim(str, Enum):
    """What a candidate row claims about its case (the frame stores the values)."""

    CASE = "case"  # the case exists (an instance file's block), nothing more
    VALUE = "value"  # a cost is achievable: a verified cost or a file's best known value
    BOUND = "bound"  # a proven lower bound
    INFEASIBLE = "infeasible"  # a job proved that no solution exists


def _finite(x: object) -> float | None:
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        return None
    return float(x) if math.isfinite(x) else None


def _file_candidates(instances: pd.DataFrame | None) -> pd.DataFrame:
    """The values and bounds of the instance files' ``reference`` blocks, as candidates.

    Every block names its case (a ``CASE`` claim, no value), so a case the file mentions is
    in the reference table even without a number (a proof of infeasibility stores none).
    Text that is not valid JSON, or a block that is not an object, contributes nothing;
    so does a value or bound that is not a finite number.
    """
    rows = []
    for rec in (instances.itertuples(index=False) if instances is not None else ()):
        try:
            text = rec.reference
            ref = json.loads(text) if isinstance(text, str) else (text or {})
        except json.JSONDecodeError:
            ref = {}
        for problem, block in (ref if isinstance(ref, dict) else {}).items():
            if not isinstance(block, dict):
                continue
            source = f"instance file ({block.get('source', 'reference')})"
            rows.append((rec.name, rec.sha256, problem, _Claim.CASE.value, math.nan, source))
            for claim in (_Claim.VALUE, _Claim.BOUND):
                number = _finite(block.get(claim.value))
                if number is not None:
                    rows.append((rec.name, rec.sha256, problem, claim.value, number, source))
    return pd.DataFrame(rows, columns=_CANDIDATE_COLUMNS).astype({"value": float})


def _job_candidates(jobs: pd.DataFrame) -> pd.DataFrame:
    """Verified costs, trusted bounds and infeasibility proofs of the stored jobs."""
    status = jobs["status"]
    cost = pd.to_numeric(jobs["cost"], errors="coerce").astype(float)
    bound = pd.to_numeric(jobs["bound"], errors="coerce").astype(float)
    source = jobs["solver"].astype(str) + " (seed " + jobs["seed"].astype(str) + ")"
    parts = []
    for claim, mask, value in (
        (_Claim.VALUE, status.isin(Status.members_where("has_solution")) & np.isfinite(cost), cost),
        (_Claim.BOUND, status.isin(Status.members_where("bound_is_trusted")) & np.isfinite(bound),
         bound),
        (_Claim.INFEASIBLE, status == Status.INFEASIBLE.value, pd.Series(0.0, index=jobs.index)),
    ):
        part = jobs.loc[mask, KEY].assign(kind=claim.value, value=value[mask], source=source[mask])
        parts.append(part[_CANDIDATE_COLUMNS])
    return pd.concat(parts, ignore_index=True)


def _best(candidates: pd.DataFrame, claim: _Claim, *, smallest: bool) -> pd.DataFrame:
    """Per case, the smallest (or largest) candidate of one claim and its source.

    The sort is stable, so among equal values the first candidate wins: instance files
    before jobs, jobs in store order.
    """
    of_kind = candidates[candidates["kind"] == claim.value]
    best = (of_kind.sort_values("value", ascending=smallest, kind="stable")
            .drop_duplicates(KEY, keep="first"))
    return best[KEY + ["value", "source"]]


def reference_table(jobs: pd.DataFrame, instances: pd.DataFrame | None = None) -> pd.DataFrame:
    """One row per (instance, sha256, problem) with the best known value and bound.

    Parameters
    ----------
    jobs : DataFrame
        Stored jobs with columns instance, instance_sha256, problem, solver, seed, status,
        cost, bound.
    instances : DataFrame, optional
        Stored instances with columns name, sha256, reference (JSON text or dict).

    Returns
    -------
    DataFrame
        Columns :data:`REFERENCE_COLUMNS`, sorted by :data:`KEY`: ``best_known`` (smallest
        verified cost or file value, cost units; NaN when there is none) and
        ``best_known_source``; ``best_bound`` (largest trusted bound, NaN when none) and
        ``best_bound_source``; ``proven_optimal`` (the bound reaches the best known value
        within the tolerances) and ``proven_infeasible`` (some job proved infeasibility).
        A source is ``"<solver> (seed <k>)"`` or ``"instance file (<source>)"``.  Cases
        that appear only in the instance files are included.
    """
    files, runs = _file_candidates(instances), _job_candidates(jobs)
    # Without file references, concatenating their empty (object-typed) frame would change
    # the key columns' dtype in every output.
    candidates = pd.concat([files, runs], ignore_index=True) if len(files) else runs
    keys = pd.concat([jobs[KEY], candidates[KEY]], ignore_index=True).drop_duplicates()
    values = _best(candidates, _Claim.VALUE, smallest=True).rename(
        columns={"value": "best_known", "source": "best_known_source"})
    bounds = _best(candidates, _Claim.BOUND, smallest=False).rename(
        columns={"value": "best_bound", "source": "best_bound_source"})
    proofs = candidates["kind"] == _Claim.INFEASIBLE.value
    infeasible = candidates.loc[proofs, KEY].drop_duplicates()
    table = (keys.merge(values, on=KEY, how="left").merge(bounds, on=KEY, how="left")
             .merge(infeasible.assign(proven_infeasible=True), on=KEY, how="left"))
    best = table["best_known"].astype(float)
    bound = table["best_bound"].astype(float)
    table["proven_optimal"] = (best.notna() & bound.notna()
                               & (bound >= best * (1 - REL_TOL) - ABS_TOL))
    table["proven_infeasible"] = table["proven_infeasible"].notna()
    return table[REFERENCE_COLUMNS].sort_values(KEY, kind="stable").reset_index(drop=True)


def gap(cost: float | None, best_known: float | None) -> float:
    """``cost / best_known - 1`` (NaN without a cost or reference; a zero optimum gives 0
    for a zero cost and inf otherwise)."""
    if cost is None or best_known is None or not np.isfinite(cost) or not np.isfinite(best_known):
        return math.nan
    if best_known <= ABS_TOL:
        return 0.0 if cost <= ABS_TOL else math.inf
    return max(0.0, cost / best_known - 1.0)


def with_references(jobs: pd.DataFrame, references: pd.DataFrame) -> pd.DataFrame:
    """The jobs, in their order, with columns best_known, best_bound (cost units) and gap
    (a fraction: 0.1 is 10 %; see :func:`gap`) added."""
    merged = jobs.merge(references[KEY + ["best_known", "best_bound"]], on=KEY, how="left")
    merged["gap"] = [gap(c, b) if pd.notna(c) and pd.notna(b) else math.nan
                     for c, b in zip(merged["cost"], merged["best_known"])]
    return merged


def _below(values: pd.Series, bounds: pd.Series) -> pd.Series:
    """Where a value lies below its bound beyond the tolerances (False where either is missing)."""
    # As floats: a column of Nones (no job reported a bound) is object-typed, and comparing
    # it warned "invalid value encountered in less" into every report's output.
    value = pd.to_numeric(values, errors="coerce").astype(float)
    bound = pd.to_numeric(bounds, errors="coerce").astype(float)
    has = value.notna() & bound.notna()
    return has & (value.where(has, 0.0) < bound.where(has, 0.0) * (1 - REL_TOL) - ABS_TOL)


def bound_violations(jobs: pd.DataFrame, references: pd.DataFrame) -> pd.DataFrame:
    """Jobs whose verified cost lies below the best proven bound: a bug somewhere.

    Returns
    -------
    DataFrame
        Columns :data:`VIOLATION_COLUMNS`: the offending jobs with the bound and where it
        came from.
    """
    merged = jobs.merge(references[KEY + ["best_bound", "best_bound_source"]], on=KEY, how="left")
    below = _below(merged["cost"], merged["best_bound"])
    return merged.loc[below, VIOLATION_COLUMNS].reset_index(drop=True)


def reference_conflicts(references: pd.DataFrame) -> pd.DataFrame:
    """(instance, problem) whose instance-file value lies below the best proven bound.

    An instance file's ``reference.value`` is taken as a best known cost without a
    solution to verify.  When it lies below a proven lower bound, either the file or the
    bound is wrong, and every gap of that case is measured against an impossible value;
    the report flags it with the bound violations.  (A *verified* cost below the bound is
    already listed by :func:`bound_violations`.)

    Returns
    -------
    DataFrame
        Columns :data:`CONFLICT_COLUMNS`.
    """
    source = references["best_known_source"].fillna("").astype(str)
    from_file = source.str.startswith("instance file")
    below = from_file & _below(references["best_known"], references["best_bound"])
    return references.loc[below, CONFLICT_COLUMNS].reset_index(drop=True)
