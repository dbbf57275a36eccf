"""An example orderbench solver plug-in (see ``docs/plugins.md`` of orderbench)."""

from orderbench_example_solver.solver import RandomRestartNearestNeighbour

__all__ = ["RandomRestartNearestNeighbour"]
__version__ = "0.1.0"
