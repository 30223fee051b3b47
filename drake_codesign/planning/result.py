"""The planner's result: waypoints, Drake trajectories, robustness figures, provenance."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from pydrake.trajectories import PiecewisePolynomial

from drake_codesign.planning.continuous import ContinuousBound
from drake_codesign.trace import Trace


@dataclass(frozen=True)
class StartOutcome:
    """How one starting point fared.

    Attributes:
        name: ``tour 0``, ``random 1``, ``hover``, ... (see :mod:`.initial_guess`).
        robustness: best exact sampled robustness reached from it, m.
        evaluations: robustness-gradient evaluations its stages used.
        status: the solver's result of its last stage.
    """

    name: str
    robustness: float
    evaluations: int
    status: str


@dataclass(frozen=True)
class PlanResult:
    """A plan for every UAV.

    Attributes:
        drone_names: UAV names, in array order.
        waypoints: (n_drones, K + 1, 3) ``p_0 .. p_K``, m.
        start_velocities: (n_drones, 3) ``v_0``, m/s.
        segment_duration: T, s.  sample_period: dt, s.
        sample_times: (n,) sample instants, s.
        states: (n_drones, n, 9) sampled ``[p, v, a]``, m, m/s, m/s^2.
        trajectories: drone -> 3x1 position ``PiecewisePolynomial`` on ``[0, K T]``;
            ``.derivative(1..4)`` gives velocity, acceleration, jerk, snap.
        robustness: exact robustness at the samples, m.
        robustness_continuous: certified lower bound of the continuous-time
            robustness, m (:mod:`.continuous`).
        continuous_bound: how that bound was obtained.
        smooth_robustness: the smooth robustness at the final smoothing, m.
        epsilon: ``epsilon_over`` of the final smoothing (smooth - exact <= epsilon), m.
        smoothing: the final C, 1/m.
        margin: the robustness margin asked for, m.
        solver: the solver of the winning stage (``snopt`` or ``ipopt``).
        iterations: robustness-gradient evaluations over all starts and stages
            (Drake's SNOPT/IPOPT interfaces do not report iteration counts).
        solve_time_s: wall time of the whole call, s.
        start: name of the winning start.
        starts: outcome of every start tried.
        selection: how the plan was chosen (``PlannerOptions.selection``).
        spline: the spline family, ``"min-jerk"`` (degree 5) or ``"min-snap"`` (degree 7).
        screening: where the starts were screened: ``"serial"`` (this process) or
            ``"dask, N workers"`` (:mod:`.parallel`).
    """

    drone_names: tuple[str, ...]
    waypoints: np.ndarray
    start_velocities: np.ndarray
    segment_duration: float
    sample_period: float
    sample_times: np.ndarray
    states: np.ndarray
    trajectories: dict[str, PiecewisePolynomial]
    robustness: float
    robustness_continuous: float
    continuous_bound: ContinuousBound
    smooth_robustness: float
    epsilon: float
    smoothing: float
    margin: float
    solver: str
    iterations: int
    solve_time_s: float
    start: str
    starts: tuple[StartOutcome, ...]
    selection: str = "certified"
    spline: str = "min-jerk"
    screening: str = "serial"

    @property
    def margin_met(self) -> bool:
        """The exact sampled robustness exceeds the margin (DESIGN.md: rho > delta)."""
        return self.robustness > self.margin

    def to_trace(self) -> Trace:
        """The sampled plan as a :class:`~drake_codesign.trace.Trace` (for plan.csv)."""
        return Trace(
            t=self.sample_times.copy(),
            drone_names=self.drone_names,
            states=self.states.copy(),
            extra={},
        )

    def report_fields(self) -> dict[str, Any]:
        """The planning part of report.json (DESIGN.md keys first, then extensions)."""
        bound = self.continuous_bound
        return {
            "epsilon": self.epsilon,
            "planned_robustness": self.robustness,
            "planned_robustness_continuous": self.robustness_continuous,
            "solver": self.solver,
            "margin": self.margin,
            "margin_met": self.margin_met,
            "smooth_robustness": self.smooth_robustness,
            "smoothing": self.smoothing,
            "iterations": self.iterations,
            "solve_time_s": self.solve_time_s,
            "start": self.start,
            "selection": self.selection,
            "spline": self.spline,
            "screening": self.screening,
            "starts": [
                {
                    "name": s.name,
                    "robustness": s.robustness,
                    "evaluations": s.evaluations,
                    "status": s.status,
                }
                for s in self.starts
            ],
            "continuous_bound": {
                "dense_robustness": bound.dense_robustness,
                "grid_spacing_s": bound.grid_spacing,
                "lipschitz": bound.lipschitz,
            },
            "segments": int(self.waypoints.shape[1] - 1),
            "segment_duration_s": self.segment_duration,
            "sample_period_s": self.sample_period,
            "waypoints": {
                name: self.waypoints[d].tolist() for d, name in enumerate(self.drone_names)
            },
        }
