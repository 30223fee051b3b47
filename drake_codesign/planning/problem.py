"""The planning problem of a mission: validated data, linear maps, objective with gradient.

:func:`build_problem` checks a mission for planning and builds, once, what
every solve shares: the sample maps of the mission's spline family (min-jerk or
min-snap, ``planner.spline``), the kinematic rows, the start
positions and velocities, the workspace.
:class:`RobustnessFunction` is the objective: the smooth robustness of the
free waypoints ``x`` (flat ``n_drones * K * 3``), evaluated as a matrix product
(:meth:`TrajectoryMap.sample_states`), :meth:`SmoothRobustness.value_and_gradient`,
and the transposed product for the gradient; it hands Drake floats or
AutoDiffXd as asked.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.autodiffutils import AutoDiffXd, ExtractGradient

from drake_codesign.errors import InputError
from drake_codesign.mission import Mission
from drake_codesign.planning.constraints import (
    AxisConstraints,
    kinematic_constraints,
    max_violation,
)
from drake_codesign.planning.minjerk import (
    SAMPLE_TOLERANCE,
    TrajectoryMap,
    build_trajectory_map,
    sample_times,
)
from drake_codesign.planning.shapes import segment_shape
from drake_codesign.stl import SmoothRobustness, horizon, robustness

#: A solution may violate a kinematic row or the workspace by at most this (m, m/s).
FEASIBILITY_TOLERANCE = 1e-9


@dataclass(frozen=True)
class PlanningProblem:
    """Everything fixed for planning one mission.

    Attributes:
        mission: the mission.
        trajectory_map: the sample maps of the mission's spline family (K segments
            covering the horizon).
        rows: the kinematic constraints of one axis.
        start_positions: (n_drones, 3) ``p_0``, m.  start_velocities: (n_drones, 3) ``v_0``, m/s.
        workspace_lower, workspace_upper: (3,) waypoint bounds, m.
        sample_period: dt, s.
    """

    mission: Mission
    trajectory_map: TrajectoryMap
    rows: AxisConstraints
    start_positions: np.ndarray
    start_velocities: np.ndarray
    workspace_lower: np.ndarray
    workspace_upper: np.ndarray
    sample_period: float

    @property
    def variable_shape(self) -> tuple[int, int, int]:
        """(n_drones, K, 3): the shape of the free waypoints."""
        return (self.start_positions.shape[0], self.trajectory_map.n_segments, 3)

    def waypoints(self, x: np.ndarray) -> np.ndarray:
        """All waypoints (n_drones, K + 1, 3) from the free ones ``x`` (flat or shaped), m."""
        free = np.asarray(x, dtype=float).reshape(self.variable_shape)
        return np.concatenate([self.start_positions[:, None, :], free], axis=1)

    def states(self, x: np.ndarray) -> np.ndarray:
        """Sampled ``[p, v, a]`` (n_drones, n, 9) of the free waypoints ``x``."""
        return self.trajectory_map.sample_states(self.waypoints(x), self.start_velocities)

    def exact_robustness(self, x: np.ndarray) -> float:
        """Exact robustness (m) of the spec at the samples of the plan ``x``."""
        mission = self.mission
        return robustness(
            mission.spec, self.states(x), mission.drone_names, mission.regions, self.sample_period
        )

    def smooth_robustness(self, smoothing: float) -> SmoothRobustness:
        """The spec's smooth robustness on this problem's samples, with parameter C (1/m)."""
        mission = self.mission
        return SmoothRobustness(
            mission.spec,
            mission.drone_names,
            mission.regions,
            self.trajectory_map.n_samples,
            self.sample_period,
            smoothing,
        )

    def is_feasible(self, x: np.ndarray) -> bool:
        """``x`` is finite and meets the kinematic rows and the workspace (to 1e-9)."""
        if not np.all(np.isfinite(x)):
            return False
        waypoints = self.waypoints(x)
        return bool(
            max_violation(self.rows, waypoints, self.start_velocities) <= FEASIBILITY_TOLERANCE
            and np.all(waypoints >= self.workspace_lower - FEASIBILITY_TOLERANCE)
            and np.all(waypoints <= self.workspace_upper + FEASIBILITY_TOLERANCE)
        )


def segment_count(mission: Mission) -> int:
    """K, the segments of ``mission``'s plan: ``ceil(horizon / T)`` (at least 1; a ratio
    within 1e-9 of an integer counts as that integer)."""
    T = mission.planner.segment_duration
    return max(1, math.ceil(mission.horizon / T - SAMPLE_TOLERANCE))


def build_problem(mission: Mission) -> PlanningProblem:
    """Checks ``mission`` for planning and builds its :class:`PlanningProblem`.

    The plan has ``K = ceil(horizon / T)`` segments; its samples cover ``[0, K T]``.

    Raises:
        InputError: the spec looks past the mission's horizon, a start is outside
            the workspace, or a start velocity exceeds the velocity limit.
    """
    source = mission.source
    T = float(mission.planner.segment_duration)
    dt = float(mission.planner.sample_period)
    spec_horizon = horizon(mission.spec)
    if mission.horizon < spec_horizon - SAMPLE_TOLERANCE * dt:
        raise InputError(
            source,
            "horizon",
            f"the spec looks {spec_horizon:g} s ahead, "
            f"past the plan's horizon {mission.horizon:g} s",
        )
    lower = np.asarray(mission.workspace.lower, dtype=float)
    upper = np.asarray(mission.workspace.upper, dtype=float)
    limits = mission.limits
    for drone in mission.drones:
        start = np.asarray(drone.start, dtype=float)
        if np.any(start < lower) or np.any(start > upper):
            raise InputError(
                source,
                f"drones.{drone.name}.start",
                f"start {start.tolist()} is outside the workspace "
                f"{lower.tolist()}..{upper.tolist()}",
            )
        speed = float(np.max(np.abs(drone.velocity)))
        if speed > limits.velocity:
            raise InputError(
                source,
                f"drones.{drone.name}.velocity",
                f"start speed {speed:g} m/s exceeds the velocity limit {limits.velocity:g} m/s",
            )
    n_segments = segment_count(mission)
    shape = segment_shape(mission.planner.spline)
    trajectory_map = build_trajectory_map(n_segments, T, sample_times(n_segments * T, dt), shape)
    return PlanningProblem(
        mission=mission,
        trajectory_map=trajectory_map,
        rows=kinematic_constraints(
            trajectory_map, limits.velocity, limits.acceleration, limits.jerk, limits.snap
        ),
        start_positions=np.array([d.start for d in mission.drones], dtype=float),
        start_velocities=np.array([d.velocity for d in mission.drones], dtype=float),
        workspace_lower=lower,
        workspace_upper=upper,
        sample_period=dt,
    )


class RobustnessFunction:
    """Smooth robustness of the free waypoints with its analytic gradient, for Drake.

    The last evaluation is memoized, so the cost and the margin constraint of one
    solver iterate share it.

    Args:
        problem: the planning problem.
        smoothing: C, 1/m.

    Attributes:
        smoothing: C, 1/m.
        epsilon_over: smooth - exact <= epsilon_over, m.
        evaluations: evaluations at a new point so far (a measure of the solver's work).
    """

    def __init__(self, problem: PlanningProblem, smoothing: float):
        self._problem = problem
        self._smooth = problem.smooth_robustness(smoothing)
        self.smoothing = float(smoothing)
        self.epsilon_over = self._smooth.epsilon_over
        self.evaluations = 0
        # a spec of positions only (no velocity or acceleration atoms): the other
        # sampled signals and their (zero) gradient are not computed
        self._positions_only = self._smooth.columns_read <= {0, 1, 2}
        self._last_x: np.ndarray | None = None
        self._last: tuple[float, np.ndarray] = (math.nan, np.zeros(0))

    def value_and_gradient(self, x: np.ndarray) -> tuple[float, np.ndarray]:
        """Smooth robustness (m) and its gradient (flat, like ``x``) at the free waypoints."""
        if self._last_x is None or not np.array_equal(x, self._last_x):
            problem, tm = self._problem, self._problem.trajectory_map
            if self._positions_only:
                positions = tm.sample_positions(problem.waypoints(x), problem.start_velocities)
                value, position_gradient = self._smooth.value_and_gradient(positions)
                gradient = tm.waypoint_gradient(position_gradient).ravel()
            else:
                value, state_gradient = self._smooth.value_and_gradient(problem.states(x))
                gradient = tm.waypoint_gradient(state_gradient).ravel()
            self._last_x, self._last = np.array(x, dtype=float), (value, gradient)
            self.evaluations += 1
        return self._last

    def _drake_value(self, x: np.ndarray, sign: float) -> float | AutoDiffXd:
        """``sign * smooth(x)`` as a float, or as AutoDiffXd when Drake passes AutoDiffXd.

        The AutoDiff gradient is the analytic gradient chained with the derivatives
        of ``x`` (no AutoDiff arithmetic in Python). Drake's solvers evaluate a cost
        or constraint at ``InitializeAutoDiff`` of its variables, whose derivatives
        are the identity: then the gradient is the derivative as it is, which skips
        the (n, n) derivative matrix (pybind copies it element by element; in a
        93 s plan of map0 with 16 UAVs the copies took 7.5 s, the robustness 26 s).
        Any other seeding is chained through the full matrix.
        """
        if x.dtype != object:
            return sign * self.value_and_gradient(np.asarray(x, dtype=float))[0]
        # the unbound method mapped over x: no generator frame (10 us of 40 at 72 entries)
        values = np.fromiter(map(AutoDiffXd.value, x.flat), dtype=float, count=x.size)
        value, gradient = self.value_and_gradient(values)
        if _identity_seeded(x):
            return AutoDiffXd(sign * value, sign * gradient)
        return AutoDiffXd(sign * value, sign * (gradient @ ExtractGradient(x)))

    def cost(self, x: np.ndarray) -> float | AutoDiffXd:
        """The cost Drake minimizes: minus the smooth robustness."""
        return self._drake_value(x, -1.0)

    def constraint(self, x: np.ndarray) -> np.ndarray:
        """The margin constraint's value: the smooth robustness, as a length-1 array."""
        return np.array([self._drake_value(x, 1.0)])


def _identity_seeded(x: np.ndarray) -> bool:
    """``x`` (flat AutoDiffXd, n) looks seeded as Drake's solvers seed it: entry i's
    derivatives are the i-th unit vector of length n.

    Checked on the first and the last entry (O(n), not the O(n^2) matrix): a seed
    over other variables (another length), or one scaled or permuted at either end,
    fails it; one that differs from the identity only in between is not caught (the
    program hands its cost to Drake's solvers only).
    """
    n = x.size
    for i in (0, n - 1):
        derivatives = np.asarray(x.flat[i].derivatives())
        if derivatives.shape != (n,) or derivatives[i] != 1.0 or np.count_nonzero(derivatives) != 1:
            return False
    return True
