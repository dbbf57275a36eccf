"""Which numba kernels got compiled while some code ran: for testing warm-up hooks.

A solver whose first timed solve compiles a kernel spends that solve's time on the compiler
(seconds on a cold cache), so its record measures the compiler, not the search.
:meth:`orderbench.solver_api.BaseSolver.warm_up` exists to prevent that; this module
checks it: snapshot the compiled signatures of every numba dispatcher alive in the process,
run a solve, and compare.

numba is optional here (a plug-in without compiled code has nothing to warm up): without
it every snapshot is empty.
"""

from __future__ import annotations

import gc
from collections.abc import Mapping

#: A dispatcher's qualified name (``module.function``) -> number of compiled signatures.
SignatureCounts = dict[str, int]


def _dispatchers() -> list[object]:
    try:
        from numba.core.registry import CPUDispatcher
    except ImportError:  # pragma: no cover - numba is a core dependency today
        return []
    # type(), not isinstance(): gc also holds dead weak proxies, which isinstance() would
    # dereference (ReferenceError).
    return [obj for obj in gc.get_objects() if type(obj) is CPUDispatcher]


def compiled_signatures() -> SignatureCounts:
    """The number of compiled signatures of every numba dispatcher alive now."""
    counts: SignatureCounts = {}
    for disp in _dispatchers():
        py_func = disp.py_func  # type: ignore[attr-defined]
        key = f"{py_func.__module__}.{py_func.__qualname__}"
        counts[key] = counts.get(key, 0) + len(disp.signatures)  # type: ignore[attr-defined]
    return counts


def new_compilations(before: Mapping[str, int], after: Mapping[str, int]) -> dict[str, int]:
    """Kernels with more signatures in ``after`` than in ``before`` (new ones included), and
    how many more: what was compiled (or loaded from the cache) in between."""
    return {name: count - before.get(name, 0) for name, count in after.items()
            if count > before.get(name, 0)}
