"""Continuous-time kinematic limits as linear inequalities in the waypoints.

For one axis and segment ``j`` of the min-jerk spline (:mod:`.minjerk`), with
``s = (t - jT)/T`` in ``[0, 1]`` and ``dp_j = p_{j+1} - p_j - T v_j``::

    v(t) = v_j + dp_j h'(s) / T,  a(t) = dp_j h''(s) / T^2,  j(t) = dp_j h'''(s) / T^3
    h'(s)   = 7.5 s^2 - 7.5 s^3 + 1.875 s^4
    h''(s)  = 7.5 s (s - 1)(s - 2)
    h'''(s) = 15 - 45 s + 22.5 s^2

Derivation of the bounds, for all t in the segment (not only at samples):

- **velocity**: ``h''(s) = 7.5 s (s - 1)(s - 2) >= 0`` on ``[0, 1]``, so ``v`` is
  monotone on the segment and its extremes are the end values ``v_j`` and
  ``v_{j+1}``. Hence ``|v(t)| <= vmax`` on every segment iff
  ``|v_k| <= vmax`` for ``k = 0 .. K``; ``v_k`` is linear in the waypoints.
  ``v_0`` is given (checked by the planner), the rows here constrain ``v_1 .. v_K``.
- **acceleration**: ``h''`` vanishes at both ends; its only critical point in
  ``[0, 1]`` is ``s* = 1 - 1/sqrt(3)`` (root of ``h''' = 0``), where
  ``h''(s*) = 5/sqrt(3)``. So ``max |a| = (5/sqrt(3)) |dp_j| / T^2`` and
  ``|a(t)| <= amax`` iff ``|dp_j| <= sqrt(3) amax T^2 / 5``.
- **jerk**: ``h'''`` is a parabola with its minimum at ``s = 1``, so on ``[0, 1]``
  it ranges over ``[h'''(1), h'''(0)] = [-7.5, 15]`` and ``max |j| = 15 |dp_j| / T^3``.
  ``|j(t)| <= jmax`` iff ``|dp_j| <= jmax T^3 / 15``. (The paper's appendix bounds
  the jerk by a ``min(...)`` of two velocity-dependent terms on both sides; the
  bound here is exact and symmetric.)

The acceleration and jerk limits both bound ``|dp_j|``; the rows keep the tighter
of the two. Workspace bounds apply to the waypoints ``p_1 .. p_K`` only, as in
DESIGN.md; the spline between waypoints may leave the box slightly.

**Snap and the min-snap family.** The snap on segment ``j`` is
``dp_j h''''(s) / T^4``; its exact sup is ``peak_snap |dp_j| / T^4`` (45 for
min-jerk, 140 for min-snap), so an optional snap limit is one more bound on
``|dp_j|``. The min-snap segments (:mod:`.shapes`) have the same structure with
their own factors: ``h'' >= 0`` on ``[0, 1]`` (velocity monotone, extremes at the
waypoints), ``max|h''| = 3.6639``, ``max|h'''| = 11.9611``, ``max|h''''| = 140``.
Every factor comes from the map's :class:`~.shapes.SegmentShape`. Note that the
min-jerk snap bound holds inside each segment; at a waypoint its jerk jumps, so
its snap there is not a function (a min-snap spline has no such jump).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.solvers import MathematicalProgram

from drake_codesign.planning.minjerk import TrajectoryMap
from drake_codesign.planning.shapes import MIN_JERK, SegmentShape

#: max over s in [0, 1] of |h''(s)| (min-jerk), attained at s = 1 - 1/sqrt(3).
PEAK_ACCELERATION_FACTOR = MIN_JERK.peak_acceleration

#: max over s in [0, 1] of |h'''(s)| (min-jerk), attained at s = 0.
PEAK_JERK_FACTOR = MIN_JERK.peak_jerk


@dataclass(frozen=True)
class AxisConstraints:
    """Two-sided linear constraints ``lower <= matrix @ z <= upper`` on one axis.

    ``z = [p_0, p_1, ..., p_K, v_0]`` (K + 2,) is one axis of one UAV, as in
    :class:`~drake_codesign.planning.minjerk.TrajectoryMap`; the same rows apply
    to every axis and UAV.

    Attributes:
        matrix: (m, K + 2).
        lower: (m,), upper: (m,).
        labels: m names such as ``velocity v_3`` or ``displacement dp_2``.
    """

    matrix: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    labels: tuple[str, ...]

    def restrict_to_free(
        self, start_position: float, start_velocity: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The constraints on the free waypoints ``p_1 .. p_K`` of one axis.

        Args:
            start_position: p_0 on this axis, m.
            start_velocity: v_0 on this axis, m/s.

        Returns:
            ``(A, lb, ub)`` with ``A`` (m, K) such that ``lb <= A @ p_{1..K} <= ub``.
        """
        fixed = self.matrix[:, 0] * start_position + self.matrix[:, -1] * start_velocity
        return self.matrix[:, 1:-1], self.lower - fixed, self.upper - fixed


def displacement_bound(
    segment_duration: float,
    acceleration: float,
    jerk: float,
    snap: float | None = None,
    shape: SegmentShape = MIN_JERK,
) -> float:
    """Largest ``|dp_j|`` (m) keeping ``|a| <= acceleration``, ``|j| <= jerk`` and, when
    given, ``|snap| <= snap`` (m/s^4) on a segment of the family ``shape``."""
    T = float(segment_duration)
    bound = min(acceleration * T**2 / shape.peak_acceleration, jerk * T**3 / shape.peak_jerk)
    if snap is not None:
        bound = min(bound, snap * T**4 / shape.peak_snap)
    return bound


def kinematic_constraints(
    trajectory_map: TrajectoryMap,
    velocity: float,
    acceleration: float,
    jerk: float,
    snap: float | None = None,
) -> AxisConstraints:
    """Rows that guarantee per-axis ``|v| <= velocity``, ``|a| <= acceleration``, ``|j| <= jerk``
    and, when ``snap`` is given, ``|snap| <= snap``.

    The guarantee holds for all t in every segment, given ``|v_0| <= velocity``
    (see the module docstring for the derivation); the factors are those of the
    map's spline family (``trajectory_map.shape``).

    Args:
        trajectory_map: the linear maps of the spline.
        velocity: vmax, m/s; acceleration: amax, m/s^2; jerk: jmax, m/s^3 (all > 0).
        snap: smax, m/s^4 (> 0), or None for no snap limit.
    """
    limits = [("velocity", velocity), ("acceleration", acceleration), ("jerk", jerk)]
    for name, value in limits + ([("snap", snap)] if snap is not None else []):
        if not (value > 0.0 and np.isfinite(value)):
            raise ValueError(f"{name} limit must be positive and finite, got {value}")
    K = trajectory_map.n_segments
    d_max = displacement_bound(
        trajectory_map.segment_duration, acceleration, jerk, snap, trajectory_map.shape
    )
    matrix = np.vstack([trajectory_map.waypoint_velocity[1:], trajectory_map.displacement])
    bound = np.concatenate([np.full(K, float(velocity)), np.full(K, d_max)])
    labels = tuple(f"velocity v_{k}" for k in range(1, K + 1)) + tuple(
        f"displacement dp_{j}" for j in range(K)
    )
    return AxisConstraints(matrix=matrix, lower=-bound, upper=bound, labels=labels)


def add_waypoint_constraints(
    prog: MathematicalProgram,
    variables: np.ndarray,
    rows: AxisConstraints,
    start_positions: np.ndarray,
    start_velocities: np.ndarray,
    workspace_lower: np.ndarray,
    workspace_upper: np.ndarray,
    tightening: float = 0.0,
) -> None:
    """Adds the kinematic rows and the workspace box for every UAV and axis to ``prog``.

    Args:
        prog: the program to extend.
        variables: (n_drones, K, 3) decision variables, the free waypoints ``p_1 .. p_K``.
        rows: the kinematic constraints of one axis (:func:`kinematic_constraints`).
        start_positions: (n_drones, 3) ``p_0``, m.  start_velocities: (n_drones, 3) ``v_0``, m/s.
        workspace_lower, workspace_upper: (3,) waypoint bounds, m.
        tightening: the kinematic bounds shrink by ``tightening * |bound|`` so that a
            solver's feasibility tolerance cannot push the solution past the limits.
    """
    lower = rows.lower + tightening * np.abs(rows.lower)
    upper = rows.upper - tightening * np.abs(rows.upper)
    shrunk = AxisConstraints(rows.matrix, lower, upper, rows.labels)
    n_drones = variables.shape[0]
    for d in range(n_drones):
        for axis in range(3):
            A, lb, ub = shrunk.restrict_to_free(start_positions[d, axis], start_velocities[d, axis])
            prog.AddLinearConstraint(A, lb, ub, variables[d, :, axis])
        box_lower = np.broadcast_to(workspace_lower, variables[d].shape).ravel()
        box_upper = np.broadcast_to(workspace_upper, variables[d].shape).ravel()
        prog.AddBoundingBoxConstraint(box_lower, box_upper, variables[d].ravel())


def max_violation(
    rows: AxisConstraints, waypoints: np.ndarray, start_velocities: np.ndarray
) -> float:
    """Largest violation of the kinematic rows by the waypoints of all UAVs (0 if none).

    Args:
        waypoints: (n_drones, K + 1, 3) including ``p_0``, m.  start_velocities: (n_drones, 3).
    """
    z = np.concatenate([waypoints, start_velocities[:, None, :]], axis=1)  # (n_drones, K + 2, 3)
    values = np.einsum("rc,dca->dra", rows.matrix, z)
    excess = np.maximum(values - rows.upper[None, :, None], rows.lower[None, :, None] - values)
    return float(max(0.0, excess.max()))
