"""The global optimum of the planner's own problem, by mixed-integer linear programming.

The planner maximizes the exact sampled robustness over the free waypoints ``x``
subject to its kinematic rows and the workspace box, all linear in ``x``; every
sampled position, velocity and acceleration is linear in ``x`` too
(:class:`~drake_codesign.planning.minjerk.TrajectoryMap`). The exact robustness
is built from those linear functions by ``min`` and ``max`` only (a box atom is
the min of its six face distances, ``not`` swaps the faces' signs and min with max,
``always``/``eventually``/``until`` are min/max over sample windows). So the set
``{(x, r): exact sampled robustness(x) >= r}`` is mixed-integer linear: ``r <=
min(...)`` is one row per operand, ``r <= max(a_1, .., a_m)`` is ``r <= a_i + M (1 -
b_i)`` with binaries ``sum b_i >= 1`` (big-M, with M larger than any difference
of two values on the feasible set). Maximizing ``r`` over it is the global
optimum of the planner's problem, not a local one.

:func:`robustness_bound` solves it with HiGHS (``scipy.optimize.milp``) and
returns the MILP's dual bound (no plan of the formulation -- the mission's spline
family, segment duration, limits, workspace and sample period -- has a larger
exact sampled robustness) and the best plan it found, re-evaluated by the
planner's own exact robustness and feasibility check. The dual bound is a
floating-point computation with the solver's tolerances (feasibility 1e-7,
times M in the big-M rows), a numerically checked bound, not a proof in exact
arithmetic. Cost: one binary per operand of every max; fine at a 1 s sample
period, large at 0.05 s (see ``analysis/milp_bound.py``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from scipy.optimize import Bounds, LinearConstraint, milp
from scipy.sparse import coo_array

from drake_codesign.planning.problem import PlanningProblem
from drake_codesign.stl.formula import (
    SIGNALS,
    Always,
    And,
    Compare,
    Distance,
    Eventually,
    Formula,
    Implies,
    In,
    Not,
    Or,
    Until,
)
from drake_codesign.stl.windows import window_offsets


@dataclass(frozen=True)
class RobustnessBound:
    """What the MILP says about the best exact sampled robustness of a problem.

    Attributes:
        upper_bound: the MILP's dual bound, m: no feasible plan has a larger exact
            sampled robustness (up to the solver's tolerances).
        best: exact sampled robustness (the planner's evaluator) of the best plan the
            MILP found, m; -inf when it found none.
        x: that plan's free waypoints (n_drones, K, 3), m; None when none.
        feasible: that plan meets the kinematic rows and the workspace (the planner's
            check, 1e-9).
        optimal: HiGHS proved optimality (within its gap) before the time limit.
        binaries: number of binary variables.  seconds: wall time of the solve, s.
        message: HiGHS's status message.
    """

    upper_bound: float
    best: float
    x: np.ndarray | None
    feasible: bool
    optimal: bool
    binaries: int
    seconds: float
    message: str


#: A linear expression: constant and {column: coefficient}.
Linear = tuple[float, dict[int, float]]


class _Model:
    """Rows ``lower <= A v <= upper`` over the columns ``v = [x, robustness vars, binaries]``."""

    def __init__(self, problem: PlanningProblem, kinematics: bool = True):
        self.problem = problem
        n_drones, n_segments, _ = problem.variable_shape
        self.n_x = n_drones * n_segments * 3
        self.lower_bounds = list(np.tile(problem.workspace_lower, n_drones * n_segments))
        self.upper_bounds = list(np.tile(problem.workspace_upper, n_drones * n_segments))
        self.integer = [0] * self.n_x
        self.entries: list[tuple[int, int, float]] = []
        self.row_lower: list[float] = []
        self.row_upper: list[float] = []
        if kinematics:
            self._kinematic_rows()

    def column(self, lower: float, upper: float, integer: bool = False) -> int:
        self.lower_bounds.append(lower)
        self.upper_bounds.append(upper)
        self.integer.append(int(integer))
        return len(self.integer) - 1

    def row(self, coefficients: dict[int, float], lower: float, upper: float) -> None:
        index = len(self.row_lower)
        self.entries += [(index, c, v) for c, v in coefficients.items() if v != 0.0]
        self.row_lower.append(lower)
        self.row_upper.append(upper)

    def range(self, expression: Linear) -> tuple[float, float]:
        """Bounds of a linear expression over the columns' bounds (interval arithmetic)."""
        constant, terms = expression
        low = high = constant
        for c, v in terms.items():
            a, b = v * self.lower_bounds[c], v * self.upper_bounds[c]
            low, high = low + min(a, b), high + max(a, b)
        return low, high

    def x_column(self, drone: int, segment: int, axis: int) -> int:
        """Column of free waypoint p_{segment+1} of ``drone`` on ``axis`` (planner's layout)."""
        n_segments = self.problem.variable_shape[1]
        return (drone * n_segments + segment) * 3 + axis

    def _kinematic_rows(self) -> None:
        problem = self.problem
        for d in range(problem.variable_shape[0]):
            for axis in range(3):
                A, lb, ub = problem.rows.restrict_to_free(
                    problem.start_positions[d, axis], problem.start_velocities[d, axis]
                )
                for r in range(A.shape[0]):
                    columns = {self.x_column(d, j, axis): A[r, j] for j in range(A.shape[1])}
                    self.row(columns, lb[r], ub[r])

    def signal(self, drone: int, column: int, k: int) -> Linear:
        """Sample ``k`` of signal ``column`` (SIGNALS order) of ``drone`` as a linear expression."""
        problem = self.problem
        tm = problem.trajectory_map
        matrix = (tm.position, tm.velocity, tm.acceleration)[column // 3][k]
        axis = column % 3
        constant = (matrix[0] * problem.start_positions[drone, axis]
                    + matrix[-1] * problem.start_velocities[drone, axis])  # fmt: skip
        terms = {self.x_column(drone, j, axis): matrix[1 + j] for j in range(len(matrix) - 2)}
        return float(constant), terms


def _scaled(expression: Linear, sign: float, offset: float) -> Linear:
    """``sign * expression + offset``."""
    constant, terms = expression
    return sign * constant + offset, {c: sign * v for c, v in terms.items()}


class _Encoder:
    """Hypograph columns ``y <= rho(node, k)`` of the spec's nodes (negation pushed down)."""

    def __init__(self, model: _Model):
        self.model = model
        problem = model.problem
        self.n = problem.trajectory_map.n_samples
        self.dt = problem.sample_period
        self.drones = {name: d for d, name in enumerate(problem.mission.drone_names)}
        self.regions = problem.mission.regions
        self.binaries = 0
        self._memo: dict[tuple[int, int, bool], int] = {}
        self._keep: list[Formula] = []  # memo keys are ids: keep the nodes alive

    def root(self, phi: Formula) -> int:
        return self.node(phi, 0, False)

    def node(self, phi: Formula, k: int, negated: bool) -> int:
        """A column y with rows making ``y <= rho(phi, k)`` (of ``not phi`` when negated)."""
        key = (id(phi), min(k, self.n - 1), negated)
        if key not in self._memo:
            self._keep.append(phi)
            kind, parts = self.expand(phi, key[1], negated)
            self._memo[key] = self.hypograph(kind, parts)
        return self._memo[key]

    def hypograph(self, kind: str, parts: list[Linear]) -> int:
        """A new column y with rows ``y <= min(parts)`` (kind "and") or ``y <= max(parts)``
        (kind "or"), its bounds those of the min / max by interval arithmetic.

        The big-M of operand i of a max is ``ub(y) - lb(part_i)``, the smallest that
        leaves the row inactive for every value on the box of the columns' bounds.
        """
        model = self.model
        ranges = [model.range(part) for part in parts]
        pick = min if kind == "and" else max
        lower = pick(r[0] for r in ranges)
        upper = pick(r[1] for r in ranges)
        y = model.column(lower, upper)
        if kind == "and" or len(parts) == 1:
            for constant, terms in parts:
                model.row({y: 1.0, **{c: -v for c, v in terms.items()}}, -np.inf, constant)
            return y
        chosen = []
        for (constant, terms), (part_lower, _) in zip(parts, ranges, strict=True):
            big_m = upper - part_lower
            if big_m <= 0:  # this operand is never below y: no binary needed
                continue
            b = model.column(0.0, 1.0, integer=True)
            chosen.append(b)
            model.row(
                {y: 1.0, b: big_m, **{c: -v for c, v in terms.items()}},
                -np.inf,
                constant + big_m,
            )
        self.binaries += len(chosen)
        if len(chosen) == len(parts):
            model.row(dict.fromkeys(chosen, 1.0), 1.0, np.inf)
        return y

    def child(self, phi: Formula, k: int, negated: bool) -> Linear:
        """``rho(phi, k)`` (negated: of ``not phi``) as a linear expression of its column."""
        return 0.0, {self.node(phi, k, negated): 1.0}

    def window(self, a: float, b: float, k: int) -> range:
        lo, hi = window_offsets(a, b, self.dt)
        return range(min(k + lo, self.n - 1), min(k + hi, self.n - 1) + 1)

    def expand(self, phi: Formula, k: int, negated: bool) -> tuple[str, list[Linear]]:
        """``rho(phi, k)`` (negated: of ``not phi``) as ("and" | "or", linear parts)."""
        model = self.model
        if isinstance(phi, In):
            box = self.regions[phi.region]
            d = self.drones[phi.drone]
            faces = []
            for axis in range(3):
                p = model.signal(d, axis, k)
                faces.append(_scaled(p, 1.0, -float(box.lower[axis])))  # p - lower
                faces.append(_scaled(p, -1.0, float(box.upper[axis])))  # upper - p
            if negated:
                return "or", [_scaled(f, -1.0, 0.0) for f in faces]
            return "and", faces
        if isinstance(phi, Compare):
            sign = 1.0 if phi.op in (">=", ">") else -1.0
            value = _scaled(model.signal(self.drones[phi.drone], SIGNALS.index(phi.signal), k),
                            sign, -sign * phi.c)  # fmt: skip
            return "and", [_scaled(value, -1.0, 0.0) if negated else value]
        if isinstance(phi, Distance):
            gaps = []
            for axis in range(3):
                pa = model.signal(self.drones[phi.a], axis, k)
                pb = model.signal(self.drones[phi.b], axis, k)
                gap = (pa[0] - pb[0], {**pa[1]})
                for c, v in pb[1].items():
                    gap[1][c] = gap[1].get(c, 0.0) - v
                gaps += [gap, _scaled(gap, -1.0, 0.0)]
            # dist >= c: max(gaps) - c (an "or"); dist <= c: c - max(gaps) = min(c - gaps)
            if (phi.op in (">=", ">")) != negated:
                return "or", [_scaled(g, 1.0, -phi.c) for g in gaps]
            return "and", [_scaled(g, -1.0, phi.c) for g in gaps]
        if isinstance(phi, Not):
            return "and", [self.child(phi.phi, k, not negated)]
        if isinstance(phi, Implies):  # (not left) or right; negated: left and not right
            parts = [self.child(phi.left, k, not negated), self.child(phi.right, k, negated)]
            return ("and" if negated else "or"), parts
        if isinstance(phi, And | Or):
            kind = "and" if isinstance(phi, And) != negated else "or"
            return kind, [self.child(c, k, negated) for c in phi.operands]
        if isinstance(phi, Always | Eventually):
            kind = "and" if isinstance(phi, Always) != negated else "or"
            return kind, [self.child(phi.phi, j, negated) for j in self.window(phi.a, phi.b, k)]
        if isinstance(phi, Until):
            return self.until(phi, k, negated)
        raise NotImplementedError(f"no MILP encoding of {type(phi).__name__}")

    def until(self, phi: Until, k: int, negated: bool) -> tuple[str, list[Linear]]:
        """max over ends e of min(right(e), left(k..e)); negated: min over e of
        max(not right(e), not left(k..e))."""
        parts = []
        for e in self.window(phi.a, phi.b, k):
            terms = [self.child(phi.right, e, negated)]
            terms += [self.child(phi.left, j, negated) for j in range(k, e + 1)]
            parts.append((0.0, {self.hypograph("or" if negated else "and", terms): 1.0}))
        return ("and" if negated else "or"), parts


def robustness_bound(
    problem: PlanningProblem,
    time_limit: float = 600.0,
    gap: float = 1e-4,
    x: np.ndarray | None = None,
) -> RobustnessBound:
    """Maximizes the exact sampled robustness of ``problem`` globally (HiGHS MILP).

    Args:
        problem: the planning problem (the mission's spline family, limits, workspace,
            sample period).
        time_limit: HiGHS's time limit, s; the dual bound holds also when it is hit.
        gap: relative MIP gap at which HiGHS stops.
        x: free waypoints (any shape holding ``n_drones * K * 3`` values, m) to fix
            the plan to, without the kinematic rows; the optimum is then the exact
            robustness of ``x`` (a check of the encoding). None: free.

    Raises:
        NotImplementedError: a spec node without an encoding here.
    """
    model = _Model(problem, kinematics=x is None)
    if x is not None:
        fixed = np.asarray(x, dtype=float).ravel()
        model.lower_bounds[: model.n_x] = list(fixed)
        model.upper_bounds[: model.n_x] = list(fixed)
    encoder = _Encoder(model)
    root = encoder.root(problem.mission.spec)
    n_columns = len(model.integer)
    objective = np.zeros(n_columns)
    objective[root] = -1.0  # milp minimizes
    rows, columns, values = zip(*model.entries, strict=True)
    matrix = coo_array((values, (rows, columns)), shape=(len(model.row_lower), n_columns))
    started = time.perf_counter()
    result = milp(
        objective,
        constraints=LinearConstraint(matrix.tocsr(), model.row_lower, model.row_upper),
        integrality=np.array(model.integer),
        bounds=Bounds(model.lower_bounds, model.upper_bounds),
        options={"time_limit": time_limit, "mip_rel_gap": gap, "disp": False},
    )
    seconds = time.perf_counter() - started
    dual = getattr(result, "mip_dual_bound", None)
    upper = -float(dual) if dual is not None and np.isfinite(dual) else np.inf
    if result.x is None:
        return RobustnessBound(upper, -np.inf, None, False, False, encoder.binaries, seconds,
                               result.message)  # fmt: skip
    found = np.asarray(result.x[: model.n_x]).reshape(problem.variable_shape)
    return RobustnessBound(
        upper_bound=upper,
        best=problem.exact_robustness(found.ravel()),
        x=found,
        feasible=problem.is_feasible(found.ravel()),
        optimal=result.status == 0,
        binaries=encoder.binaries,
        seconds=seconds,
        message=str(result.message),
    )
