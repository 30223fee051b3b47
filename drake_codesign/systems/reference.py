"""Reference sources: a planned position trajectory -> [p, v, a, j] for the tracking controller.

The planner's trajectories are ``PiecewisePolynomial`` s of position (3 rows,
1 column); Drake's ``TrajectorySource`` with ``output_derivative_order = 3``
outputs the position and its first three derivatives, which is exactly the
reference (12,) the controller needs. :func:`rest_to_rest_min_jerk` builds a
plain minimum-jerk reference through waypoints, for tests and benchmarks that
do not need the planner.
"""

from __future__ import annotations

import numpy as np
from pydrake.polynomial import Polynomial
from pydrake.systems.primitives import TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from drake_codesign.errors import InputError

REFERENCE_SIZE = 12
"""[p (3) m, v (3) m/s, a (3) m/s^2, j (3) m/s^3]."""

_TIME_TOLERANCE = 1e-9


def check_position_trajectory(
    trajectory: PiecewisePolynomial, duration: float, source: str, where: str
) -> None:
    """Raises InputError unless ``trajectory`` is a finite (3, 1) position over [0, >= duration] s.

    Finiteness is checked at every break and segment midpoint (a polynomial with a
    non-finite coefficient is non-finite almost everywhere).
    """
    if not isinstance(trajectory, PiecewisePolynomial):
        raise InputError(source, where, f"expected a PiecewisePolynomial, got {type(trajectory)}")
    if (trajectory.rows(), trajectory.cols()) != (3, 1):
        raise InputError(
            source, where, f"expected a 3x1 position, got {trajectory.rows()}x{trajectory.cols()}"
        )
    if abs(trajectory.start_time()) > _TIME_TOLERANCE:
        raise InputError(source, where, f"starts at {trajectory.start_time():g} s, expected 0")
    breaks = np.asarray(trajectory.get_segment_times())
    probes = np.concatenate([breaks, (breaks[:-1] + breaks[1:]) / 2])
    if not np.all(np.isfinite(trajectory.vector_values(probes))):
        raise InputError(source, where, "trajectory has non-finite values")
    if trajectory.end_time() < duration - _TIME_TOLERANCE:
        raise InputError(
            source,
            where,
            f"trajectory ends at {trajectory.end_time():g} s, shorter than the "
            f"{duration:g} s simulation",
        )


def on_sample_grid(trajectory: PiecewisePolynomial, period: float) -> PiecewisePolynomial:
    """``trajectory`` with every break that lies within a relative 1e-9 of a sample instant
    ``k * period`` (s) moved exactly onto it, the segments' polynomials unchanged.

    Drake's periodic update of period ``period`` (offset 0) fires at ``k * period``, and a
    ``PiecewisePolynomial`` evaluated exactly at a break reads the segment that starts there.
    A break computed as ``j * T`` can land one ulp after its sample (3 * 1.05 =
    3.1500000000000004 against 315 * 0.01 = 3.15), and the flight computer then holds the
    OLD segment's value for a whole period: for a min-snap plan's snap that breaks the
    sampled-data certificate's assumption that snap jumps only at samples (audit:
    analysis/audit_sampled_rate.py). Breaks farther from the grid are left where they are
    (a certificate that needs them on the grid refuses such a plan). The segments'
    polynomials are in local time, so a moved break shifts its segment by at most that
    tolerance. Returns ``trajectory`` itself when nothing moves.
    """
    breaks = np.asarray(trajectory.get_segment_times(), dtype=float)
    grid = np.round(breaks / period) * period
    close = np.abs(breaks - grid) <= _TIME_TOLERANCE * np.maximum(1.0, np.abs(breaks))
    moved = np.where(close, grid, breaks)
    if np.array_equal(moved, breaks):
        return trajectory
    segments = [
        trajectory.getPolynomialMatrix(i) for i in range(trajectory.get_number_of_segments())
    ]
    return PiecewisePolynomial(segments, moved.tolist())


def make_reference_source(trajectory: PiecewisePolynomial) -> TrajectorySource:
    """A ``TrajectorySource`` whose output (12,) is [p, v, a, j] of the position ``trajectory``."""
    return TrajectorySource(trajectory, output_derivative_order=3)


def rest_to_rest_min_jerk(waypoints: np.ndarray, segment_duration: float) -> PiecewisePolynomial:
    """Minimum-jerk position through ``waypoints`` (K+1, 3), at rest at every waypoint.

    Each segment of ``segment_duration`` s is p0 + (p1 - p0)(10 s^3 - 15 s^4 + 6 s^5),
    s = t/T (velocity and acceleration zero at both ends; Mueller's position-only
    closed form, DESIGN notes). Returns a (3, 1) PiecewisePolynomial on [0, K T].
    """
    waypoints = np.asarray(waypoints, dtype=float)
    T = float(segment_duration)
    shape = np.array([0.0, 0.0, 0.0, 10.0, -15.0, 6.0]) / T ** np.arange(6)
    segments = []
    for start, end in zip(waypoints[:-1], waypoints[1:], strict=True):
        rows = [Polynomial(np.concatenate([[start[i]], np.zeros(5)]) + (end[i] - start[i]) * shape)
                for i in range(3)]  # fmt: skip
        segments.append(np.array(rows, dtype=object).reshape(3, 1))
    breaks = list(T * np.arange(len(waypoints)))
    return PiecewisePolynomial(segments, breaks)


def rest_to_rest_min_snap(waypoints: np.ndarray, segment_duration: float) -> PiecewisePolynomial:
    """Minimum-snap position through ``waypoints`` (K+1, 3), at rest at every waypoint.

    Each segment is p0 + (p1 - p0)(35 s^4 - 84 s^5 + 70 s^6 - 20 s^7), s = t/T: velocity,
    acceleration and jerk zero at both ends, so the jerk is continuous at the waypoints
    and the snap bounded (the references a flat-rate certificate needs). Returns a (3, 1)
    PiecewisePolynomial on [0, K T].
    """
    waypoints = np.asarray(waypoints, dtype=float)
    T = float(segment_duration)
    shape = np.array([0.0, 0.0, 0.0, 0.0, 35.0, -84.0, 70.0, -20.0]) / T ** np.arange(8)
    segments = []
    for start, end in zip(waypoints[:-1], waypoints[1:], strict=True):
        rows = [Polynomial(np.concatenate([[start[i]], np.zeros(7)]) + (end[i] - start[i]) * shape)
                for i in range(3)]  # fmt: skip
        segments.append(np.array(rows, dtype=object).reshape(3, 1))
    breaks = list(T * np.arange(len(waypoints)))
    return PiecewisePolynomial(segments, breaks)
