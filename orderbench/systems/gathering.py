"""Gathering (docs/spec.md §6.1, paper IV-C): one displacement that packs all agents into the
smallest disc.

Agent i ends at ``p_i(u) = x_i + R(theta_i) u``.  The problem is

    minimise r  over (u, z, r)  subject to  ||R(theta_i) u + x_i - z|| <= r  for all i,

a second-order cone program.  Two independent methods solve it:

``socp``
    The SOCP above built with cvxpy as *one* vectorised second-order-cone constraint over
    the stacked rows (so building it costs O(n) numpy work, not n Python constraints) and
    solved by Clarabel's interior-point method.
``cutting-plane``
    ``g(u) = radius of the smallest disc containing p_1(u), ..., p_n(u)`` is convex (a
    partial minimum over z of a jointly convex function) and is evaluated exactly by
    Welzl's algorithm, which also yields a subgradient.  Kelley's cutting-plane method
    minimises g over a box known to contain every minimiser; the linear program over the
    cuts gives a certified lower bound, so the method stops with a proven gap.

Both report the radius as Welzl's exact radius at the returned input, so the value is
always achieved (never a solver's approximate claim).
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import linprog, nnls

from orderbench import geometry
from orderbench.instance import Instance
from orderbench.systems.enclosing_circle import Circle, smallest_enclosing_circle

logger = logging.getLogger(__name__)

GatheringMethod = Literal["socp", "cutting-plane"]
GATHERING_METHODS: tuple[str, ...] = ("socp", "cutting-plane")


@dataclass(frozen=True, eq=False)
class GatheringResult:
    """The best common displacement for gathering and the discs before and after.

    Attributes
    ----------
    instance : Instance
    u : ndarray, shape (2,)
        The input (displacement in every agent's own frame).
    centre : ndarray, shape (2,)
        Centre of the smallest disc containing the agents at ``u``.
    radius : float
        ``r``: exact smallest enclosing radius at ``u`` (Welzl).
    centre_at_zero : ndarray, shape (2,)
    radius_at_zero : float
        ``r0``: the smallest enclosing radius of the start positions.
    lower_bound : float or None
        A proven lower bound on the optimal radius (cutting-plane method), else None.
    method : str
    iterations : int
        Interior-point iterations (socp) or cuts (cutting-plane).
    runtime_s : float
        Wall-clock time of the solve, including building the model.
    """

    instance: Instance
    u: NDArray[np.float64]
    centre: NDArray[np.float64]
    radius: float
    centre_at_zero: NDArray[np.float64]
    radius_at_zero: float
    lower_bound: float | None
    method: str
    iterations: int
    runtime_s: float

    @property
    def ratio(self) -> float:
        """``r / r0``; 1.0 when the agents start at one point (``r0 = 0``)."""
        return self.radius / self.radius_at_zero if self.radius_at_zero > 0 else 1.0

    @property
    def positions_after(self) -> NDArray[np.float64]:
        """Agent positions at ``u``, shape (n, 2)."""
        return self.instance.positions_at(self.u)

    def to_dict(self) -> dict[str, object]:
        """Numbers for ``orderbench gather --json``."""
        return {
            "instance": self.instance.name,
            "n": self.instance.n,
            "method": self.method,
            "status": "optimal",
            "u": self.u.tolist(),
            "centre": self.centre.tolist(),
            "radius": self.radius,
            "centre_at_zero": self.centre_at_zero.tolist(),
            "radius_at_zero": self.radius_at_zero,
            "ratio": self.ratio,
            "lower_bound": self.lower_bound,
            "iterations": self.iterations,
            "runtime_s": self.runtime_s,
            "positions_after": self.positions_after.tolist(),
        }


def enclosing_circle_at(instance: Instance, u: NDArray[np.float64]) -> Circle:
    """The smallest disc containing every agent at input ``u`` (exact, Welzl)."""
    return smallest_enclosing_circle(instance.positions_at(np.asarray(u, dtype=np.float64)))


def gather(instance: Instance, method: GatheringMethod = "socp", *, tolerance: float = 1e-9,
           max_iterations: int = 2000) -> GatheringResult:
    """The input u that minimises the radius of the smallest disc holding all agents.

    Parameters
    ----------
    instance : Instance
    method : {"socp", "cutting-plane"}
        See the module docstring.
    tolerance : float
        Relative optimality tolerance (Clarabel's gap tolerances; the cutting-plane
        method's certified relative gap).
    max_iterations : int
        Cap on Clarabel iterations or on cuts.

    Returns
    -------
    GatheringResult

    Raises
    ------
    ValueError
        Unknown method or a tolerance that is not positive.
    RuntimeError
        If the solver fails (Clarabel reports no solution; cuts reach the cap with a
        gap above the tolerance).
    """
    if method not in GATHERING_METHODS:
        raise ValueError(f"unknown gathering method {method!r}; choose one of "
                         f"{', '.join(GATHERING_METHODS)}")
    if not tolerance > 0:
        raise ValueError(f"tolerance must be positive, got {tolerance}")
    start = time.perf_counter()
    at_zero = smallest_enclosing_circle(instance.positions)
    r0 = at_zero.radius
    if r0 == 0.0 or instance.n == 1:
        u, iterations, lower = np.zeros(2), 0, 0.0
    else:
        # Work in coordinates centred on the starting disc and scaled by r0, so that the
        # solvers see numbers of order one whatever the instance's units.
        x = (instance.positions - at_zero.centre) / r0
        theta = instance.orientations
        if method == "socp":
            u_scaled, iterations = _solve_socp(x, theta, tolerance, max_iterations)
            lower = None
        else:
            u_scaled, lower_scaled, iterations = _solve_cutting_plane(x, theta, tolerance,
                                                                     max_iterations)
            lower = lower_scaled * r0
        u = u_scaled * r0
    after = enclosing_circle_at(instance, u)
    if after.radius > r0:
        # The solver stopped within its tolerance of an optimum at (or next to) u = 0;
        # u = 0 itself is feasible and better, so never report a disc larger than r0.
        u, after = np.zeros(2), at_zero
    runtime = time.perf_counter() - start
    logger.info("gather %s: r = %.12g, r0 = %.12g (%d iterations, %.3f s)", method,
                after.radius, r0, iterations, runtime)
    return GatheringResult(instance=instance, u=np.asarray(u, dtype=np.float64),
                           centre=after.centre, radius=after.radius,
                           centre_at_zero=at_zero.centre, radius_at_zero=r0,
                           lower_bound=None if lower is None else min(lower, after.radius),
                           method=method, iterations=iterations, runtime_s=runtime)


def build_socp(x: NDArray, theta: NDArray):
    """The cvxpy model of the gathering SOCP: ``(problem, w)`` with ``w = (u, z)``.

    All n cones form one vectorised SOC constraint, so building the model is O(n) numpy
    work (the benchmark times this separately from the solve).
    """
    import cvxpy as cp

    n = len(theta)
    c, s = np.cos(theta), np.sin(theta)
    # Row i of Ax (Ay) maps w = (u_1, u_2, z_1, z_2) to the x (y) coordinate of
    # R(theta_i) u - z; all n cones are one SOC constraint over the stacked columns.
    Ax = np.column_stack([c, -s, -np.ones(n), np.zeros(n)])
    Ay = np.column_stack([s, c, np.zeros(n), -np.ones(n)])
    w = cp.Variable(4)
    r = cp.Variable()
    rows = cp.vstack([Ax @ w + x[:, 0], Ay @ w + x[:, 1]])  # shape (2, n)
    problem = cp.Problem(cp.Minimize(r), [cp.SOC(r * np.ones(n), rows, axis=0)])
    return problem, w


def _solve_socp(x: NDArray, theta: NDArray, tolerance: float,
                max_iterations: int) -> tuple[NDArray, int]:
    import cvxpy as cp

    problem, w = build_socp(x, theta)
    problem.solve(solver=cp.CLARABEL, tol_gap_abs=tolerance, tol_gap_rel=tolerance,
                  tol_feas=tolerance, max_iter=max_iterations)
    if problem.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE) or w.value is None:
        raise RuntimeError(f"Clarabel did not solve the gathering SOCP (status {problem.status})")
    if problem.status == cp.OPTIMAL_INACCURATE:
        logger.warning("Clarabel reports an inaccurate optimum for the gathering SOCP")
    iterations = int(problem.solver_stats.num_iters or 0)
    return np.array(w.value[:2], dtype=np.float64), iterations


def _radius_and_subgradient(x: NDArray, c: NDArray, s: NDArray,
                            u: NDArray) -> tuple[float, NDArray]:
    """``g(u)`` and a subgradient, from the smallest enclosing circle at ``u``."""
    p = np.column_stack([x[:, 0] + c * u[0] - s * u[1], x[:, 1] + s * u[0] + c * u[1]])
    circle = smallest_enclosing_circle(p)
    if circle.radius == 0.0:
        return 0.0, np.zeros(2)
    idx = np.array(circle.support)
    y = (p[idx] - circle.centre) / circle.radius  # unit outward normals of the support
    # Multipliers lambda >= 0, sum 1, sum lambda_i y_i = 0 (the centre is optimal); then
    # (sum lambda_i R_i^T y_i, 0) lies in the subdifferential of max_i ||p_i(u) - z||.
    system = np.vstack([y.T, np.ones(len(idx))])
    lam, _ = nnls(system, np.array([0.0, 0.0, 1.0]))
    lam = lam / lam.sum()
    ci, si = c[idx], s[idx]
    grad = np.array([np.sum(lam * (ci * y[:, 0] + si * y[:, 1])),
                     np.sum(lam * (-si * y[:, 0] + ci * y[:, 1]))])
    return circle.radius, grad


def _search_box(x: NDArray, theta: NDArray) -> tuple[NDArray, float] | None:
    """A disc (centre, radius) in u-space containing every minimiser, or None if g is constant.

    Agents i and j are ``s_ij ||u - u_ij||`` apart with ``s_ij = 2 |sin((theta_i -
    theta_j) / 2)|``; both lie in a disc of radius ``r <= r0 = 1`` at any minimiser, so
    ``||u - u_ij|| <= 2 / s_ij``.  Agent 0 and the agent most differently oriented from
    it give the tightest such disc among the n - 1 pairs with agent 0.
    """
    half = 0.5 * (theta - theta[0])
    scale = 2.0 * np.abs(np.sin(half))
    j = int(np.argmax(scale))
    if scale[j] <= 1e-12:
        return None
    return geometry.meeting_point(x[0], theta[0], x[j], theta[j]), 2.0 / float(scale[j])


#: Below this fraction of r0 the cutting-plane gap is measured absolutely.
ABSOLUTE_GAP_FLOOR = 1e-3

#: HiGHS accepts constraint violations up to 1e-7 by default, which would let the lower
#: bound stall far above the gap we want to certify.
_LP_OPTIONS = {"primal_feasibility_tolerance": 1e-10, "dual_feasibility_tolerance": 1e-10}


def _solve_cutting_plane(x: NDArray, theta: NDArray, tolerance: float,
                         max_iterations: int) -> tuple[NDArray, float, int]:
    c, s = np.cos(theta), np.sin(theta)
    box = _search_box(x, theta)
    if box is None:  # all agents parallel: g does not depend on u
        return np.zeros(2), _radius_and_subgradient(x, c, s, np.zeros(2))[0], 0
    centre, half_width = box
    bounds = [(centre[0] - half_width, centre[0] + half_width),
              (centre[1] - half_width, centre[1] + half_width), (None, None)]
    cuts_a: list[list[float]] = []
    cuts_b: list[float] = []
    best_u, best_g = np.zeros(2), math.inf
    lower = -math.inf
    u = np.zeros(2)
    for iteration in range(1, max_iterations + 1):
        g, grad = _radius_and_subgradient(x, c, s, u)
        if g < best_g:
            best_u, best_g = u.copy(), g
        # Cut  t >= g + grad . (v - u)   <=>   grad . v - t <= grad . u - g
        cuts_a.append([grad[0], grad[1], -1.0])
        cuts_b.append(float(grad @ u - g))
        lp = linprog(np.array([0.0, 0.0, 1.0]), A_ub=np.array(cuts_a), b_ub=np.array(cuts_b),
                     bounds=bounds, method="highs", options=_LP_OPTIONS)
        if lp.status != 0:
            raise RuntimeError(f"cutting-plane LP failed: {lp.message}")
        lower = max(lower, float(lp.fun))
        # Relative gap, with an absolute floor (scaled units: a fraction of r0) for
        # instances whose optimum is r = 0, where no relative gap can be certified.
        if best_g - lower <= tolerance * max(best_g, ABSOLUTE_GAP_FLOOR):
            return best_u, max(lower, 0.0), iteration
        u = np.array(lp.x[:2])
    raise RuntimeError(f"cutting-plane gathering: gap {best_g - lower:.3g} above tolerance "
                       f"after {max_iterations} cuts")
