"""PuLP's HiGHS interface with a MIP start, silenced.

PuLP 3.3's ``HiGHS`` interface passes HiGHS no initial solution even when variables have
initial values (CBC gets them with ``warmStart=True``).  :class:`HighsWithStart` hands the
variables' values to ``Highs.setSolution`` before the run, so a warm start reaches HiGHS as
a MIP start, and keeps HiGHS's C++ banner off standard output (:mod:`.silence`).
"""

from __future__ import annotations

from typing import Any

import pulp

from orderbench.solvers.kit.silence import stdout_silenced


class HighsWithStart(pulp.HiGHS):  # type: ignore[misc, valid-type]
    """``pulp.HiGHS`` that uses the variables' initial values as a MIP start.

    Parameters
    ----------
    warm_start : bool
        Give HiGHS the variables' current values (when any is set) as a start.
    **options
        Passed to ``pulp.HiGHS`` (``msg``, ``timeLimit``, ``gapRel``, ``threads``, and
        HiGHS options by name).
    """

    def __init__(self, warm_start: bool = True, **options: Any) -> None:
        super().__init__(**options)
        self.warm_start = warm_start

    def createAndConfigureSolver(self, lp: pulp.LpProblem) -> None:
        with stdout_silenced():
            super().createAndConfigureSolver(lp)

    def callSolver(self, lp: pulp.LpProblem) -> None:
        values = [float(v.varValue) if v.varValue is not None else 0.0 for v in lp.variables()]
        if self.warm_start and any(values):
            import highspy

            start = highspy.HighsSolution()
            start.col_value = values
            start.value_valid = True
            lp.solverModel.setSolution(start)
        with stdout_silenced():
            lp.solverModel.run()
