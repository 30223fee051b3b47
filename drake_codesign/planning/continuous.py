"""A certified lower bound on the continuous-time robustness of a planned spline.

The planner optimizes the robustness at the sample instants; between samples a
UAV may cut a corner. This module bounds the robustness of the *continuous*
trajectory, with the continuous-time semantics (min/max over the real windows
``[t + a, t + b]``, evaluated at t = 0), from a dense resampling.

Claim. Let ``h`` be a grid spacing such that every interval end ``a``, ``b`` of
the formula is a multiple of ``h``, let ``rho_h`` be the exact discrete
robustness (DESIGN.md semantics) on the samples ``x(kh)``, and let every atom
signal ``t -> mu(x(t))`` be ``L``-Lipschitz in time. Then the continuous-time
robustness satisfies ``|rho_c - rho_h| <= L h / 2``, so ``rho_h - L h / 2`` is a
lower bound.

Proof. Let ``x~(t) = x(h round(t / h))`` hold the nearest sample on the cells
``[kh - h/2, kh + h/2)``. Every atom differs by at most ``L h / 2`` between ``x``
and ``x~``, and the continuous-time robustness is 1-Lipschitz in the sup norm of
the atom signals (negation, min, max, inf, sup are), so
``|rho_c(x) - rho_c(x~)| <= L h / 2``. On ``x~`` every atom signal is constant
on the cells; since ``a`` and ``b`` are multiples of ``h``, for t in cell ``k`` the
window ``[t + a, t + b]`` meets exactly the cells ``k + a/h .. k + b/h``, so by
induction over the formula every robustness signal of ``x~`` is constant on the
cells and equals the discrete one there (for ``until``, ``[t, t']`` meets the
cells ``k .. i`` inclusive, as in the discrete semantics). At t = 0:
``rho_c(x~) = rho_h(x)``. The windows never look past the spec's horizon, which
the plan covers.

Lipschitz constants come from the plan itself, exactly: per axis, ``|v|`` peaks
at a waypoint (monotone on each segment), ``|a|`` and ``|j|`` at ``5/sqrt(3)`` and
``15`` times ``|dp_j| / T^2``, ``/ T^3`` (see :mod:`.constraints`) for min-jerk,
at the min-snap family's own factors (:mod:`.shapes`) for min-snap. A box or
position atom moves at most as fast as ``max |v|`` (inf-norm); ``dist`` at
``2 max |v|``; velocity atoms at ``max |a|``; acceleration atoms at ``max |j|``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from drake_codesign.planning.minjerk import TrajectoryMap, sample_states_at, sample_times
from drake_codesign.stl import robustness
from drake_codesign.stl.exact import BoxLike
from drake_codesign.stl.formula import (
    Always,
    Compare,
    Distance,
    Eventually,
    Formula,
    In,
    Until,
    atoms,
)

#: Tolerance (in grid spacings) for an interval end to count as on the grid.
GRID_TOLERANCE = 1e-9

#: Largest refinement tried when looking for a grid that holds every interval end.
MAX_REFINEMENT = 10_000


@dataclass(frozen=True)
class SignalRates:
    """Exact per-axis sup over the whole spline, maxed over UAVs and axes.

    Attributes:
        velocity: max |v|, m/s.  acceleration: max |a|, m/s^2.  jerk: max |j|, m/s^3.
        snap: max |snap| inside the segments, m/s^4 (for min-jerk the jerk also jumps
            at the waypoints; the min-snap family has no jump).
    """

    velocity: float
    acceleration: float
    jerk: float
    snap: float


@dataclass(frozen=True)
class ContinuousBound:
    """The certified bound and how it was obtained.

    Attributes:
        lower_bound: certified lower bound of the continuous-time robustness, m.
        dense_robustness: exact discrete robustness on the dense grid, m.
        grid_spacing: h, s.
        lipschitz: L, the largest time-Lipschitz constant of an atom signal, m/s.
    """

    lower_bound: float
    dense_robustness: float
    grid_spacing: float
    lipschitz: float


def signal_rates(
    trajectory_map: TrajectoryMap, waypoints: np.ndarray, start_velocity: np.ndarray
) -> SignalRates:
    """Exact sup of |v|, |a|, |j|, |snap| per axis over the splines of all UAVs.

    Args:
        trajectory_map: maps of the spline (its waypoint matrices and its family's
            peak factors are used).
        waypoints: (n_drones, K + 1, 3), m.  start_velocity: (n_drones, 3), m/s.
    """
    T = trajectory_map.segment_duration
    shape = trajectory_map.shape
    z = np.concatenate([waypoints, start_velocity[:, None, :]], axis=1)  # (n_drones, K + 2, 3)
    velocities = np.einsum("kc,dca->dka", trajectory_map.waypoint_velocity, z)
    displacements = np.einsum("jc,dca->dja", trajectory_map.displacement, z)
    largest_dp = float(np.max(np.abs(displacements)))
    return SignalRates(
        velocity=float(np.max(np.abs(velocities))),
        acceleration=shape.peak_acceleration * largest_dp / T**2,
        jerk=shape.peak_jerk * largest_dp / T**3,
        snap=shape.peak_snap * largest_dp / T**4,
    )


def atom_lipschitz(phi: Formula, rates: SignalRates) -> float:
    """Largest time-Lipschitz constant of the atom signals of ``phi`` (m/s, m/s^2 or m/s^3)."""
    constants = [0.0]
    for atom in atoms(phi):
        if isinstance(atom, In):
            constants.append(rates.velocity)
        elif isinstance(atom, Distance):
            constants.append(2.0 * rates.velocity)
        elif isinstance(atom, Compare):
            if atom.signal in ("x", "y", "z"):
                constants.append(rates.velocity)
            elif atom.signal.startswith("v"):
                constants.append(rates.acceleration)
            else:
                constants.append(rates.jerk)
    return max(constants)


def interval_ends(phi: Formula) -> list[float]:
    """Every interval end ``a``, ``b`` of the temporal operators of ``phi``, s."""
    ends: list[float] = []
    if isinstance(phi, Always | Eventually | Until):
        ends += [phi.a, phi.b]
    for child in phi.children():
        ends += interval_ends(child)
    return ends


def aligned_grid_spacing(phi: Formula, sample_period: float, density: int) -> float:
    """The largest spacing ``sample_period / m``, ``m >= density``, holding every interval end.

    Raises:
        ValueError: no ``m`` up to :data:`MAX_REFINEMENT` puts every end on the grid.
    """
    ends = np.array(interval_ends(phi), dtype=float)
    for m in range(max(1, density), MAX_REFINEMENT + 1):
        h = sample_period / m
        steps = ends / h
        if np.all(np.abs(steps - np.round(steps)) <= GRID_TOLERANCE * np.maximum(1.0, steps)):
            return h
    raise ValueError(
        f"interval ends {sorted(set(ends.tolist()))} are not multiples of any "
        f"sample_period / m with m <= {MAX_REFINEMENT}"
    )


def continuous_lower_bound(
    phi: Formula,
    drone_names: Sequence[str],
    regions: Mapping[str, BoxLike],
    trajectory_map: TrajectoryMap,
    waypoints: np.ndarray,
    start_velocity: np.ndarray,
    sample_period: float,
    density: int = 10,
) -> ContinuousBound:
    """Certified lower bound of the continuous-time robustness of the planned splines.

    Args:
        phi: the specification.
        drone_names: UAV names in ``waypoints`` order.
        regions: the boxes of ``phi``'s ``in`` atoms.
        trajectory_map: the plan's maps (segments and their duration).
        waypoints: (n_drones, K + 1, 3), m.  start_velocity: (n_drones, 3), m/s.
        sample_period: the plan's sample period, s.
        density: at least this many dense samples per sample period.

    Returns:
        the bound, with the dense robustness, spacing and Lipschitz constant used.
    """
    h = aligned_grid_spacing(phi, sample_period, density)
    duration = trajectory_map.n_segments * trajectory_map.segment_duration
    # one dense (n, K + 2) matrix at a time: the largest arrays of a plan (10x the samples)
    dense_states = sample_states_at(
        trajectory_map, sample_times(duration, h), waypoints, start_velocity
    )
    dense = robustness(phi, dense_states, drone_names, regions, h)
    lipschitz = atom_lipschitz(phi, signal_rates(trajectory_map, waypoints, start_velocity))
    bound = dense - lipschitz * h / 2.0
    if not math.isfinite(bound):
        raise ValueError(f"continuous robustness bound is not finite: {bound}")
    return ContinuousBound(
        lower_bound=bound, dense_robustness=dense, grid_spacing=h, lipschitz=lipschitz
    )
