"""A run against a baseline store: per case better / worse / tie, and a paired test.

``orderbench report --baseline OTHER`` pairs the jobs of the analysed store with those of
another store by case (instance content SHA-256, problem) and solver configuration.  On
each paired case the median verified cost over seeds is compared with the relative
tolerance of the report's wins (:data:`orderbench.report.references.REL_TOL`); over all
paired cases of a (problem, solver) the Wilcoxon signed-rank test (``scipy.stats.wilcoxon``,
two-sided, ties dropped as in Wilcoxon's original test) says whether the cost differences
are more than chance.  A case without a verified cost on one side is a loss for that side
and is left out of the test, which needs two numbers.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import stats

from orderbench.report.analysis import Analysis
from orderbench.report.references import ABS_TOL, REL_TOL

CASE_COLUMNS = ["problem", "solver", "instance", "n", "median_cost", "baseline_cost",
                "cost_ratio", "median_time", "baseline_time", "verdict"]
SUMMARY_COLUMNS = ["problem", "solver", "cases", "better", "worse", "tie", "p_value"]

#: Verdicts of one case, from the point of view of the analysed store.
BETTER, WORSE, TIE = "better", "worse", "tie"


@dataclass(frozen=True, eq=False)
class Comparison:
    """The analysed store against a baseline.

    Attributes
    ----------
    cases : DataFrame
        One row per paired case and solver configuration: :data:`CASE_COLUMNS` (costs in
        the instance's units, times in seconds; ``cost_ratio`` = median cost / baseline).
    summary : DataFrame
        Per (problem, solver): :data:`SUMMARY_COLUMNS`; ``p_value`` is the two-sided
        Wilcoxon signed-rank p-value of the paired cost differences (NaN with no
        non-zero difference to rank).
    baseline : str
        Where the baseline came from, for the report's text.
    """

    cases: pd.DataFrame
    summary: pd.DataFrame
    baseline: str


def _per_case(jobs: pd.DataFrame) -> pd.DataFrame:
    return (jobs.groupby(["problem", "solver", "instance_sha256"], sort=True)
            .agg(instance=("instance", "first"), n=("n", "first"), cost=("cost", "median"),
                 wall_s=("wall_s", "median"))
            .reset_index())


def _verdict(cost: float, base: float) -> str:
    if math.isnan(cost) and math.isnan(base):
        return TIE
    if math.isnan(cost):
        return WORSE
    if math.isnan(base):
        return BETTER
    if abs(cost - base) <= REL_TOL * max(abs(cost), abs(base)) + ABS_TOL:
        return TIE
    return BETTER if cost < base else WORSE


def wilcoxon_p_value(costs: np.ndarray, baseline: np.ndarray) -> float:
    """Two-sided Wilcoxon signed-rank p-value of paired costs (NaN when no pair differs).

    Differences within the tie tolerance count as zero and are dropped.
    """
    costs = np.asarray(costs, dtype=np.float64)
    baseline = np.asarray(baseline, dtype=np.float64)
    diff = costs - baseline
    tol = REL_TOL * np.maximum(np.abs(costs), np.abs(baseline)) + ABS_TOL
    diff = diff[np.abs(diff) > tol]
    if not len(diff):
        return math.nan
    with warnings.catch_warnings():
        # Few pairs: scipy warns that the normal approximation is poor; it uses the exact
        # distribution where it can, and the p-value is reported either way.
        warnings.simplefilter("ignore")
        return float(stats.wilcoxon(diff, zero_method="wilcox", alternative="two-sided").pvalue)


def compare(analysis: Analysis, baseline: Analysis, baseline_name: str) -> Comparison:
    """Pair the analysed store's cases with a baseline's and compare them.

    Parameters
    ----------
    analysis, baseline : Analysis
        The store reported on and the one it is compared with (each after the same
        selection); jobs are paired by (problem, solver configuration label, instance
        content SHA-256).
    baseline_name : str
        How the report names the baseline (its results directory).

    Returns
    -------
    Comparison
    """
    ours = _per_case(analysis.labelled_jobs)
    theirs = _per_case(baseline.labelled_jobs)
    paired = ours.merge(theirs[["problem", "solver", "instance_sha256", "cost", "wall_s"]],
                        on=["problem", "solver", "instance_sha256"], suffixes=("", "_base"))
    rows = []
    for r in paired.itertuples(index=False):
        cost, base = float(r.cost), float(r.cost_base)
        rows.append({"problem": r.problem, "solver": r.solver, "instance": r.instance,
                     "n": int(r.n), "median_cost": cost, "baseline_cost": base,
                     "cost_ratio": cost / base if base and not math.isnan(base) else math.nan,
                     "median_time": float(r.wall_s), "baseline_time": float(r.wall_s_base),
                     "verdict": _verdict(cost, base)})
    cases = pd.DataFrame(rows, columns=CASE_COLUMNS)
    summary_rows = []
    for (problem, solver), g in cases.groupby(["problem", "solver"], sort=True):
        both = g.dropna(subset=["median_cost", "baseline_cost"])
        counts = g["verdict"].value_counts()
        summary_rows.append({
            "problem": problem, "solver": solver, "cases": len(g),
            "better": int(counts.get(BETTER, 0)), "worse": int(counts.get(WORSE, 0)),
            "tie": int(counts.get(TIE, 0)),
            "p_value": wilcoxon_p_value(both["median_cost"].to_numpy(),
                                        both["baseline_cost"].to_numpy()),
        })
    summary = pd.DataFrame(summary_rows, columns=SUMMARY_COLUMNS)
    return Comparison(cases=cases, summary=summary, baseline=baseline_name)
