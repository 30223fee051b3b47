"""The planner's memory estimate, and its refusal of a mission too long to plan.

The planner's largest arrays are dense linear maps whose rows are samples and whose
columns are the waypoints of one axis (:mod:`.minjerk`): ``v_j`` depends on every
earlier waypoint, so a map of ``n`` samples over ``K`` segments holds ``n (K + 2)``
floats, and both grow with the horizon: memory grows with its square. Held at once
(floats of 8 bytes, ``c = K + 2``):

* the three sample maps of the plan (positions, velocities, accelerations): ``3 n c``;
* one dense map of the continuous-time check (:mod:`.continuous`), ``n_dense = n m``
  samples for ``m >= density`` dense samples per sample period: ``n_dense c``;
* the kinematic rows (``2 K`` of them, :mod:`.constraints`) once per UAV and axis in
  the solver's program: ``6 K c`` per UAV.

Besides these, the signals of every sample (states, robustness, gradients) grow with
the horizon linearly: :data:`SIGNAL_FLOATS` per UAV and per plan or dense sample; and
the solver's own memory (outside Python) grows with the square of its ``N = 3 K
n_drones`` variables: :data:`SOLVER_FLOATS` ``N^2``. The estimate
(:func:`estimate_plan_memory`) is of the planning process's peak resident memory:
:data:`BASE_BYTES` + :data:`OVERHEAD` x the maps + the signals + the solver, each
constant measured (docs/DESIGN.md, "Extension: long horizons"); :func:`check_plan_memory`
refuses, before anything is allocated, a mission whose estimate exceeds
:data:`MAX_PLAN_BYTES`.
"""

from __future__ import annotations

from dataclasses import dataclass

from drake_codesign.errors import InputError
from drake_codesign.mission import Mission
from drake_codesign.planning.continuous import aligned_grid_spacing
from drake_codesign.planning.minjerk import sample_count
from drake_codesign.planning.problem import segment_count

#: Bytes of one float64.
FLOAT_BYTES = 8

#: Peak resident memory of a process that plans a short mission (Python, Drake, the
#: solvers): 134 MB measured; with room to spare, bytes.
BASE_BYTES = 250 * 10**6

#: Peak-RSS growth over the bytes of the dense maps: 1.07 measured (200 s and 400 s).
OVERHEAD = 1.25

#: Floats per UAV per plan or dense sample (states, robustness signals): 45 to 51 measured.
SIGNAL_FLOATS = 64

#: Solver floats per squared variable (SNOPT's peak RSS growth from N = 1200 to 2400
#: variables, 8 and 16 UAVs: 4.6 measured).
SOLVER_FLOATS = 6

#: Largest estimate the planner accepts, bytes (docs/DESIGN.md, "Extension: long horizons").
MAX_PLAN_BYTES = 4 * 10**9


@dataclass(frozen=True)
class MemoryEstimate:
    """The sizes that set a plan's memory.

    Attributes:
        n_segments: K.  samples: n, plan samples.  dense_samples: samples of the
        continuous-time check.  n_drones: UAVs.  bytes: estimated peak resident memory
        of the planning process, bytes.
    """

    n_segments: int
    samples: int
    dense_samples: int
    n_drones: int
    bytes: int


def estimate_plan_memory(mission: Mission, density: int) -> MemoryEstimate:
    """The peak memory of planning ``mission`` (bytes), from its sizes alone.

    Args:
        mission: the mission (its horizon, planner settings, UAVs and spec).
        density: dense samples per sample period of the continuous-time check
            (``PlannerOptions.continuous_density``).
    """
    dt = float(mission.planner.sample_period)
    n_segments = segment_count(mission)
    duration = n_segments * float(mission.planner.segment_duration)
    samples = sample_count(duration, dt)
    try:
        h = aligned_grid_spacing(mission.spec, dt, density)
    except ValueError:  # the planner reports it itself; estimate at the least density
        h = dt / max(1, density)
    dense_samples = sample_count(duration, h)
    n_drones = len(mission.drones)
    columns = n_segments + 2
    map_floats = columns * (3 * samples + dense_samples + 6 * n_segments * n_drones)
    signal_floats = SIGNAL_FLOATS * n_drones * (samples + dense_samples)
    solver_floats = SOLVER_FLOATS * (3 * n_segments * n_drones) ** 2
    return MemoryEstimate(
        n_segments=n_segments,
        samples=samples,
        dense_samples=dense_samples,
        n_drones=n_drones,
        bytes=int(
            BASE_BYTES + FLOAT_BYTES * (OVERHEAD * map_floats + signal_floats + solver_floats)
        ),
    )


def check_plan_memory(
    mission: Mission, density: int, limit: int = MAX_PLAN_BYTES
) -> MemoryEstimate:
    """The estimate of :func:`estimate_plan_memory`, if it is at most ``limit`` bytes.

    Raises:
        InputError: (one line, naming the mission's horizon) the estimate exceeds ``limit``.
    """
    estimate = estimate_plan_memory(mission, density)
    if estimate.bytes > limit:
        uavs = f"{estimate.n_drones} UAV" + ("s" if estimate.n_drones > 1 else "")
        raise InputError(
            mission.source,
            "horizon",
            f"planning {mission.horizon:g} s ({estimate.n_segments} segments of "
            f"{mission.planner.segment_duration:g} s, {estimate.samples} samples, "
            f"{uavs}) needs an estimated {estimate.bytes / 1e9:.1f} GB, "
            f"more than the planner's limit of {limit / 1e9:.1f} GB: shorten the horizon "
            "or lengthen planner.segment_duration or planner.sample_period",
        )
    return estimate
