"""The planner's spline primitive and the linear map from waypoints to samples.

Fly-by-Logic joins the waypoints ``p_0 .. p_K`` of a UAV by min-jerk segments of
a fixed duration ``T`` (Mueller, Hehn, D'Andrea, T-RO 2015): per axis, segment
``j`` (``t`` in ``[jT, (j+1)T]``, ``s = (t - jT)/T`` in ``[0, 1]``) starts at
``p_j`` with velocity ``v_j`` and zero acceleration, ends at ``p_{j+1}`` with zero
acceleration and a free velocity::

    dp_j    = p_{j+1} - p_j - T v_j
    p(t)    = p_j + v_j (t - jT) + dp_j h(s),  h(s) = 2.5 s^3 - 1.875 s^4 + 0.375 s^5
    v_{j+1} = v_j + (15/8) dp_j / T

``h`` is the quintic with ``h(0) = h'(0) = h''(0) = 0``, ``h(1) = 1``, ``h''(1) = 0``
and the natural condition of a free end velocity, ``h''''(1) = 0``. So every
position, velocity and acceleration of the spline is a fixed linear function of
``z = [p_0, p_1, ..., p_K, v_0]`` (one axis), the same for every axis and every
UAV: :class:`TrajectoryMap` holds these linear maps, built once, and applies them
to all UAVs and axes with one matrix product.

The maps are dense: ``v_j`` depends on every earlier waypoint, so a sample row has
up to ``K + 2`` non-zeros out of ``K + 2`` columns. A map holds ``n_samples x (K + 2)``
floats, which grows with the square of the horizon (a 200 s plan at 1 s segments and
0.05 s samples: 6.5 MB a matrix; its 10x denser continuous-time check: 65 MB): the maps
are built in row blocks of at most :data:`BUILD_BLOCK_BYTES` (the same floats as one
expression over all rows, which would hold five more such matrices as temporaries), and
:func:`sample_states_at` holds one matrix at a time. The planner refuses a mission whose
maps would not fit (:mod:`.memory`).

The same construction with another shape ``h`` gives the min-snap family (degree
7, ``a = j = 0`` at the waypoints, :mod:`.shapes`): every function here takes a
``shape`` (default :data:`~.shapes.MIN_JERK`, whose results are unchanged).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.polynomial import Polynomial
from pydrake.trajectories import PiecewisePolynomial

from drake_codesign.planning.shapes import MIN_JERK, SegmentShape

#: Coefficients of the min-jerk h(s) in ascending powers s^0 .. s^5.
SHAPE_COEFFICIENTS = MIN_JERK.coefficients

#: v_{j+1} - v_j = END_VELOCITY_GAIN * dp_j / T, i.e. h'(1) (min-jerk).
END_VELOCITY_GAIN = MIN_JERK.end_velocity_gain

#: Relative tolerance on ``t / sample_period`` when counting samples (DESIGN.md).
SAMPLE_TOLERANCE = 1e-9

#: Most bytes of one row block's temporaries while a sample map is built (each is an
#: elementwise expression per row, so the blocks give the floats of one expression).
BUILD_BLOCK_BYTES = 4 * 2**20


def shape_derivatives(s: np.ndarray, shape: SegmentShape = MIN_JERK) -> np.ndarray:
    """The shape function h and its first three derivatives at the phases ``s``.

    Args:
        s: segment phases (any shape), normally in [0, 1].
        shape: the spline family.

    Returns:
        array of shape ``(4,) + s.shape``: ``h, h', h'', h'''`` (per unit phase).
    """
    return shape.derivatives(s, 4)


def sample_count(duration: float, sample_period: float) -> int:
    """How many instants ``0, dt, 2 dt, ...`` lie in ``[0, duration]`` (s).

    ``duration / sample_period`` within 1e-9 of an integer counts as that
    integer, so a 6 s horizon at 0.05 s has 121 samples.
    """
    if not (sample_period > 0.0 and np.isfinite(sample_period)):
        raise ValueError(f"sample_period must be positive and finite, got {sample_period}")
    return int(np.floor(duration / sample_period + SAMPLE_TOLERANCE)) + 1


def sample_times(duration: float, sample_period: float) -> np.ndarray:
    """The :func:`sample_count` sample instants ``0, dt, 2 dt, ...`` up to ``duration``
    inclusive, s."""
    return sample_period * np.arange(sample_count(duration, sample_period))


@dataclass(frozen=True)
class TrajectoryMap:
    """Linear maps from one axis's ``z = [p_0, ..., p_K, v_0]`` (K + 2,) to the spline.

    Every matrix has ``K + 2`` columns in that order.

    Attributes:
        segment_duration: T, s.
        sample_times: (n,) sample instants, s, in ``[0, K T]``.
        position: (n, K + 2) sampled positions, m.
        velocity: (n, K + 2) sampled velocities, m/s.
        acceleration: (n, K + 2) sampled accelerations, m/s^2.
        waypoint_velocity: (K + 1, K + 2) velocities ``v_0 .. v_K`` at the waypoints, m/s.
        displacement: (K, K + 2) ``dp_j = p_{j+1} - p_j - T v_j``, m; the jerk on
            segment ``j`` is ``dp_j h'''(s) / T^3`` and its acceleration ``dp_j h''(s) / T^2``.
        shape: the spline family (:data:`~.shapes.MIN_JERK` or :data:`~.shapes.MIN_SNAP`).
    """

    segment_duration: float
    sample_times: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    waypoint_velocity: np.ndarray
    displacement: np.ndarray
    shape: SegmentShape = MIN_JERK

    @property
    def n_segments(self) -> int:
        """K, the number of segments (waypoints ``p_1 .. p_K`` are free)."""
        return self.displacement.shape[0]

    @property
    def n_samples(self) -> int:
        """n, the number of samples."""
        return self.sample_times.shape[0]

    def sample_states(self, waypoints: np.ndarray, start_velocity: np.ndarray) -> np.ndarray:
        """Sampled ``[p, v, a]`` of every UAV.

        Args:
            waypoints: (n_drones, K + 1, 3) waypoints ``p_0 .. p_K``, m.
            start_velocity: (n_drones, 3) ``v_0``, m/s.

        Returns:
            (n_drones, n, 9) positions, velocities, accelerations per sample.
        """
        return self._sampled(
            waypoints, start_velocity, (self.position, self.velocity, self.acceleration)
        )

    def sample_positions(self, waypoints: np.ndarray, start_velocity: np.ndarray) -> np.ndarray:
        """The positions (n_drones, n, 3) of :meth:`sample_states` alone (the same floats), m:
        a transposed view of one product, not C-contiguous."""
        return self._sampled(waypoints, start_velocity, (self.position,))

    def _sampled(self, waypoints, start_velocity, matrices) -> np.ndarray:
        z = self._stack_columns(waypoints, start_velocity)
        return _per_drone([m @ z for m in matrices], waypoints.shape[0])

    def waypoint_gradient(self, state_gradient: np.ndarray) -> np.ndarray:
        """Chain rule: the gradient with respect to the free waypoints ``p_1 .. p_K``.

        Args:
            state_gradient: (n_drones, n, 9) gradient of a scalar with respect to
                the sampled ``[p, v, a]`` returned by :meth:`sample_states`, or
                (n_drones, n, 3) with respect to the positions alone (a scalar that
                depends on no velocity or acceleration).

        Returns:
            (n_drones, K, 3) gradient of the same scalar with respect to ``p_1 .. p_K``.
        """
        n_drones = state_gradient.shape[0]
        grad_z = np.zeros((self.n_segments + 2, n_drones * 3))
        matrices = (self.position, self.velocity, self.acceleration)
        for k, matrix in enumerate(matrices[: state_gradient.shape[2] // 3]):
            g = state_gradient[:, :, 3 * k : 3 * k + 3].transpose(1, 0, 2)
            grad_z += matrix.T @ g.reshape(self.n_samples, n_drones * 3)
        free = grad_z[1 : self.n_segments + 1]  # rows of p_1 .. p_K
        return free.reshape(self.n_segments, n_drones, 3).transpose(1, 0, 2)

    def _stack_columns(self, waypoints: np.ndarray, start_velocity: np.ndarray) -> np.ndarray:
        """(K + 2, n_drones * 3) matrix whose columns are ``z`` per (drone, axis)."""
        return _stack_columns(waypoints, start_velocity, self.n_segments)


def _stack_columns(
    waypoints: np.ndarray, start_velocity: np.ndarray, n_segments: int
) -> np.ndarray:
    """(K + 2, n_drones * 3) matrix whose columns are ``z`` per (drone, axis)."""
    n_drones = waypoints.shape[0]
    expected = (n_drones, n_segments + 1, 3)
    if waypoints.shape != expected:
        raise ValueError(f"waypoints must have shape {expected}, got {waypoints.shape}")
    z = np.concatenate([waypoints, start_velocity.reshape(n_drones, 1, 3)], axis=1)
    return z.transpose(1, 0, 2).reshape(n_segments + 2, n_drones * 3)


def _per_drone(blocks: list[np.ndarray], n_drones: int) -> np.ndarray:
    """Products ``(n, n_drones * 3)`` (positions, then velocities, accelerations) as one
    (n_drones, n, 3 * len(blocks)) array; one block: its transposed view, not a copy
    (callers copy or only read it)."""
    per_drone = [b.reshape(b.shape[0], n_drones, 3).transpose(1, 0, 2) for b in blocks]
    return per_drone[0] if len(per_drone) == 1 else np.concatenate(per_drone, axis=2)


def build_trajectory_map(
    n_segments: int,
    segment_duration: float,
    times: np.ndarray,
    shape: SegmentShape = MIN_JERK,
) -> TrajectoryMap:
    """Builds the linear maps of :class:`TrajectoryMap` for the given sample times.

    Args:
        n_segments: K >= 1.
        segment_duration: T > 0, s.
        times: (n,) sample instants in ``[0, K T]``, s (e.g. from :func:`sample_times`).
        shape: the spline family.
    """
    T = float(segment_duration)
    times = _checked_times(n_segments, T, times)
    waypoint_velocity, displacement = waypoint_maps(n_segments, T, shape)
    position, velocity, acceleration = (
        sample_matrix(kind, waypoint_velocity, displacement, T, times, shape)
        for kind in SAMPLED_KINDS
    )
    return TrajectoryMap(
        segment_duration=T,
        sample_times=times,
        position=position,
        velocity=velocity,
        acceleration=acceleration,
        waypoint_velocity=waypoint_velocity,
        displacement=displacement,
        shape=shape,
    )


#: The sampled quantities, in the order of :meth:`TrajectoryMap.sample_states`.
SAMPLED_KINDS = ("position", "velocity", "acceleration")


def _checked_times(n_segments: int, T: float, times: np.ndarray) -> np.ndarray:
    if n_segments < 1:
        raise ValueError(f"n_segments must be at least 1, got {n_segments}")
    times = np.asarray(times, dtype=float)
    if times.size and (times.min() < 0.0 or times.max() > n_segments * T * (1 + 1e-12)):
        raise ValueError("sample times must lie within [0, n_segments * segment_duration]")
    return times


def waypoint_maps(
    n_segments: int, segment_duration: float, shape: SegmentShape = MIN_JERK
) -> tuple[np.ndarray, np.ndarray]:
    """The maps ``waypoint_velocity`` (K + 1, K + 2) and ``displacement`` (K, K + 2)
    of :class:`TrajectoryMap` (m/s and m per unit of ``z``)."""
    T = float(segment_duration)
    n_cols = n_segments + 2
    unit = np.eye(n_cols)
    waypoint_velocity = np.zeros((n_segments + 1, n_cols))
    displacement = np.zeros((n_segments, n_cols))
    waypoint_velocity[0] = unit[n_segments + 1]
    for j in range(n_segments):
        displacement[j] = unit[j + 1] - unit[j] - T * waypoint_velocity[j]
        waypoint_velocity[j + 1] = (
            waypoint_velocity[j] + shape.end_velocity_gain * displacement[j] / T
        )
    return waypoint_velocity, displacement


def sample_matrix(
    kind: str,
    waypoint_velocity: np.ndarray,
    displacement: np.ndarray,
    segment_duration: float,
    times: np.ndarray,
    shape: SegmentShape = MIN_JERK,
) -> np.ndarray:
    """One sample map (n, K + 2) of :class:`TrajectoryMap`, built in row blocks.

    Args:
        kind: ``"position"`` (m), ``"velocity"`` (m/s) or ``"acceleration"`` (m/s^2).
        waypoint_velocity, displacement: from :func:`waypoint_maps`.
        segment_duration: T, s.  times: (n,) checked sample instants, s.
        shape: the spline family.
    """
    T = float(segment_duration)
    n_segments, n_cols = displacement.shape
    segment = np.minimum(np.floor(times / T).astype(int), n_segments - 1)
    local_time = times - segment * T
    h, dh, ddh = shape.derivatives(local_time / T, 3)
    out = np.empty((times.shape[0], n_cols))
    block = max(1, BUILD_BLOCK_BYTES // (8 * n_cols))
    for start in range(0, times.shape[0], block):
        rows = slice(start, start + block)
        v_start = waypoint_velocity[segment[rows]]
        dp = displacement[segment[rows]]
        if kind == "position":
            unit = np.zeros_like(dp)
            unit[np.arange(dp.shape[0]), segment[rows]] = 1.0
            out[rows] = unit + local_time[rows, None] * v_start + h[rows, None] * dp
        elif kind == "velocity":
            out[rows] = v_start + (dh[rows] / T)[:, None] * dp
        elif kind == "acceleration":
            out[rows] = (ddh[rows] / T**2)[:, None] * dp
        else:
            raise ValueError(f"kind must be one of {SAMPLED_KINDS}, got {kind!r}")
    return out


def sample_states_at(
    trajectory_map: TrajectoryMap,
    times: np.ndarray,
    waypoints: np.ndarray,
    start_velocity: np.ndarray,
) -> np.ndarray:
    """The sampled ``[p, v, a]`` at other ``times`` on the splines of ``trajectory_map``.

    The same floats as ``build_trajectory_map(K, T, times, shape).sample_states(...)``
    (the same matrices and products), holding one (n, K + 2) matrix at a time instead of
    three.

    Args:
        trajectory_map: the plan's maps (its segments, duration, family, waypoint maps).
        times: (n,) instants in ``[0, K T]``, s.
        waypoints: (n_drones, K + 1, 3), m.  start_velocity: (n_drones, 3), m/s.

    Returns:
        (n_drones, n, 9) positions, velocities, accelerations.
    """
    tm = trajectory_map
    times = _checked_times(tm.n_segments, tm.segment_duration, times)
    z = _stack_columns(waypoints, start_velocity, tm.n_segments)
    blocks = []
    for kind in SAMPLED_KINDS:
        matrix = sample_matrix(
            kind, tm.waypoint_velocity, tm.displacement, tm.segment_duration, times, tm.shape
        )
        blocks.append(matrix @ z)
        del matrix
    return _per_drone(blocks, waypoints.shape[0])


def waypoint_velocities(
    waypoints: np.ndarray,
    start_velocity: np.ndarray,
    segment_duration: float,
    shape: SegmentShape = MIN_JERK,
) -> np.ndarray:
    """Velocities ``v_0 .. v_K`` at the waypoints of one UAV.

    Args:
        waypoints: (K + 1, 3) ``p_0 .. p_K``, m.
        start_velocity: (3,) ``v_0``, m/s.
        segment_duration: T, s.
        shape: the spline family.

    Returns:
        (K + 1, 3) velocities, m/s.
    """
    T = float(segment_duration)
    velocities = np.zeros_like(waypoints, dtype=float)
    velocities[0] = start_velocity
    for j in range(waypoints.shape[0] - 1):
        dp = waypoints[j + 1] - waypoints[j] - T * velocities[j]
        velocities[j + 1] = velocities[j] + shape.end_velocity_gain * dp / T
    return velocities


def min_jerk_trajectory(
    waypoints: np.ndarray, start_velocity: np.ndarray, segment_duration: float
) -> PiecewisePolynomial:
    """The min-jerk spline of one UAV as a Drake ``PiecewisePolynomial``.

    Args:
        waypoints: (K + 1, 3) ``p_0 .. p_K``, m.
        start_velocity: (3,) ``v_0``, m/s.
        segment_duration: T, s.

    Returns:
        3x1 position trajectory on ``[0, K T]`` (quintic segments, breaks at the
        waypoints); ``.derivative(1)``, ``(2)``, ``(3)`` give velocity,
        acceleration and jerk.
    """
    return spline_trajectory(waypoints, start_velocity, segment_duration, MIN_JERK)


def spline_trajectory(
    waypoints: np.ndarray,
    start_velocity: np.ndarray,
    segment_duration: float,
    shape: SegmentShape,
) -> PiecewisePolynomial:
    """The spline of one UAV in the family ``shape`` as a Drake ``PiecewisePolynomial``.

    Args:
        waypoints: (K + 1, 3) ``p_0 .. p_K``, m.
        start_velocity: (3,) ``v_0``, m/s.
        segment_duration: T, s.
        shape: the spline family.

    Returns:
        3x1 position trajectory on ``[0, K T]`` (segments of degree
        ``shape.degree``, breaks at the waypoints); ``.derivative(k)`` gives
        velocity, acceleration, jerk and snap for k = 1 .. 4.
    """
    T = float(segment_duration)
    waypoints = np.asarray(waypoints, dtype=float)
    velocities = waypoint_velocities(waypoints, np.asarray(start_velocity, float), T, shape)
    # h(tau / T) coefficients in powers of tau
    time_powers = T ** -np.arange(float(shape.coefficients.shape[0]))
    segments = []
    for j in range(waypoints.shape[0] - 1):
        dp = waypoints[j + 1] - waypoints[j] - T * velocities[j]
        rows = []
        for axis in range(3):
            coefficients = dp[axis] * shape.coefficients * time_powers

            coefficients[0] += waypoints[j, axis]
            coefficients[1] += velocities[j, axis]
            rows.append([Polynomial(coefficients)])
        segments.append(np.array(rows, dtype=object))
    breaks = list(T * np.arange(waypoints.shape[0], dtype=float))
    return PiecewisePolynomial(segments, breaks)
