"""The co-design procedure end to end: certificate -> plan -> simulate -> check.

:func:`run_codesign` is what ``drake-codesign run`` does, as a library call: it
takes a mission and a certificate, plans with the margin the certificate
requires, flies every UAV in the Drake Diagram, evaluates the specification on
the flown trajectories and checks every link of the guarantee chain:

    certificate covers the mission's limits and the wind
    and planned robustness (continuous-time lower bound) >= required margin
    => every UAV stays within delta_position of its plan
    => the flown trajectories satisfy the specification.

Each link is checked independently on the simulated flight (tracking error
against the bound in continuous time, from the log at the control period and a
between-samples allowance, inputs against their limits, rotor speeds against
the mixer's limits, robustness of the flown trace at the control period), so a
broken link is reported, not assumed.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from typing import Any

from drake_codesign.control.certificate import (
    Certificate,
    select_certificate,
    shipped_certificates,
)
from drake_codesign.errors import InputError
from drake_codesign.mission import Mission
from drake_codesign.stl import required_margin, robustness

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class RunOptions:
    """Settings of one co-design run.

    Attributes:
        wind: per-axis bound of the random wind acceleration in the simulation, m/s^2.
        seed: seed of the random wind.
        planner_options: a :class:`drake_codesign.planning.PlannerOptions`, or None for defaults.
        model: ``"full"`` (rotor-level plant behind the attitude loop and mixer) or
            ``"ideal"`` (the paper's 8-state model the certificate is a claim about).
        control_period: period of both digital loops, s; None: the flight stack's default
            (:class:`drake_codesign.systems.parameters.ControlTiming`).
    """

    wind: float = 0.0
    seed: int = 0
    planner_options: Any = None
    model: str = "full"
    control_period: float | None = None


@dataclass(frozen=True)
class DroneOutcome:
    """One UAV's flight against its bounds (errors in inf-norm).

    Attributes:
        position_error: max |p - p_ref|_inf over the dense log of the flight (every control
            period, :func:`drake_codesign.sim.log_period`), m.
        position_error_bound: bound on max |p - p_ref|_inf over continuous time (the dense
            maximum plus the between-samples allowance,
            :meth:`drake_codesign.sim.SimulationResult.position_error_bound`), m; the
            chain checks this one against delta_position.
        velocity_error: max |v - v_ref|_inf, m/s.
        attitude_error: max |(phi, theta)|_inf (paper mode) or against the reference attitude
            (improved mode), rad, or of the thrust-direction ratio errors (flat mode, no
            unit): the error coordinates the certificate's delta_attitude bounds.
        saturation_events: tracking-controller samples with an input clipped to its bound.
        mixer_clamps: inner-loop samples with a rotor speed clamped (0 for the ideal model).
    """

    position_error: float
    position_error_bound: float
    velocity_error: float
    attitude_error: float
    saturation_events: int
    mixer_clamps: int


@dataclass(frozen=True)
class CodesignResult:
    """Everything one run produced and measured.

    Attributes:
        mission: the mission flown.
        certificate: the controller certificate used.  certificate_name: its name or path.
        margin: robustness margin the plan needed (from the certificate's deltas), m.
        plan: the :class:`drake_codesign.planning.PlanResult`.
        simulation: the :class:`drake_codesign.sim.SimulationResult`.
        simulated_robustness: exact robustness of the spec on the flown trace at the dense
            log's period (the control period), m.
        simulated_robustness_sampled: the same on the trace at the mission's sample period
            (sim.csv), m.
        drones: per-UAV outcome.
        wind_within_assumption: the flight's wind bound is inside the certificate's.
        times_s: wall time per stage, s.
    """

    mission: Mission
    certificate: Certificate
    certificate_name: str
    margin: float
    plan: Any
    simulation: Any
    simulated_robustness: float
    simulated_robustness_sampled: float
    drones: dict[str, DroneOutcome]
    wind: float
    wind_within_assumption: bool
    times_s: dict[str, float] = field(default_factory=dict)

    @property
    def planned_margin_met(self) -> bool:
        """The certified continuous-time robustness of the plan is at least the margin."""
        return self.plan.robustness_continuous >= self.margin

    @property
    def tracking_within_bound(self) -> bool:
        """Every UAV stayed within delta_position of its plan at all times: the continuous-time
        bound (dense maximum plus between-samples allowance) is within delta_position."""
        bound = self.certificate.delta_position
        return all(d.position_error_bound <= bound for d in self.drones.values())

    @property
    def inputs_within_bounds(self) -> bool:
        """No control input had to be clipped."""
        return all(d.saturation_events == 0 for d in self.drones.values())

    @property
    def rotors_within_limits(self) -> bool:
        """The mixer never clamped a rotor speed, so every command was realized exactly.

        A clamp means the plant received another wrench than the rate loop asked for.
        Like the rate loop's lag, this is below the level the certificate speaks of (its
        model commands roll and pitch rates directly), so it is reported as a diagnostic
        and not a link of :attr:`chain_holds`: what the chain checks on the flight is
        its consequence, the tracking error against delta_position.
        """
        return all(d.mixer_clamps == 0 for d in self.drones.values())

    @property
    def satisfied(self) -> bool:
        """The flown trajectories satisfy the specification (robustness > 0)."""
        return self.simulated_robustness > 0.0

    @property
    def chain_holds(self) -> bool:
        """Every link of the guarantee chain held on this flight.

        The links: the wind stayed inside the certificate's assumption, the plan's
        certified continuous-time robustness reached the margin, every UAV stayed
        within delta_position, no controller input was clipped, and the flown trace
        satisfies the specification.
        """
        return (
            self.wind_within_assumption
            and self.planned_margin_met
            and self.tracking_within_bound
            and self.inputs_within_bounds
            and self.satisfied
        )


def _log_simulation_progress(t: float, duration: float) -> None:
    """Logs the simulated time (s) against the flight's duration (s)."""
    log.info("simulating: %.1f / %.1f s", t, duration)


def mission_certificate(mission: Mission, wind: float = 0.0) -> tuple[str, Certificate]:
    """The certificate a mission flies with by default: its ``controller`` key, else the
    shipped certificate with the smallest position bound covering its limits and the wind
    (or, when none covers the wind, its limits alone: the report then flags the wind)."""
    if mission.controller is not None:
        return mission.controller, Certificate.load(shipped_certificates()[mission.controller])
    try:
        return select_certificate(mission.limits, wind=wind)
    except InputError:
        return select_certificate(mission.limits)


def run_codesign(
    mission: Mission,
    certificate: Certificate,
    certificate_name: str,
    options: RunOptions = RunOptions(),
    synthesis_time_s: float = 0.0,
) -> CodesignResult:
    """Plans with the certificate's margin, simulates every UAV and checks the chain.

    Raises:
        InputError: the certificate does not cover the mission's limits.
    """
    margin, planned, planning_s = plan_for_certificate(
        mission, certificate, certificate_name, options.planner_options
    )
    return fly_and_check(
        mission,
        certificate,
        certificate_name,
        margin,
        planned,
        options,
        times_s={"synthesis": synthesis_time_s, "planning": planning_s},
    )


def plan_for_certificate(
    mission: Mission, certificate: Certificate, certificate_name: str, planner_options=None
) -> tuple[float, Any, float]:
    """Checks the certificate against the mission and plans with the margin it requires.

    Returns:
        (margin in m, the PlanResult, planning wall time in s).
    """
    from drake_codesign.planning import plan

    certificate.check_covers(mission.limits, source=certificate_name)
    margin = required_margin(mission.spec, certificate.delta_position, certificate.delta_velocity)
    log.info(
        "certificate %s: delta_position %.3f m -> required robustness margin %.3f m",
        certificate_name,
        certificate.delta_position,
        margin,
    )
    started = time.perf_counter()
    planned = plan(mission, margin, planner_options)
    planning_s = time.perf_counter() - started
    log.info(
        "planned in %.2f s: robustness %.3f (continuous >= %.3f), margin %.3f",
        planning_s,
        planned.robustness,
        planned.robustness_continuous,
        margin,
    )
    return margin, planned, planning_s


def fly_and_check(
    mission: Mission,
    certificate: Certificate,
    certificate_name: str,
    margin: float,
    planned: Any,
    options: RunOptions = RunOptions(),
    times_s: dict[str, float] | None = None,
) -> CodesignResult:
    """Flies a plan in the Drake Diagram and measures every link of the guarantee chain."""
    from drake_codesign.sim import simulate

    started = time.perf_counter()
    from drake_codesign.systems.parameters import ControlTiming

    timing = None
    if options.control_period is not None:
        timing = ControlTiming(options.control_period, options.control_period)
    flown = simulate(
        mission,
        planned,
        certificate,
        wind=options.wind,
        seed=options.seed,
        model=options.model,
        timing=timing,
        progress=_log_simulation_progress,
    )
    simulation_s = time.perf_counter() - started
    simulated, sampled = (
        robustness(mission.spec, t.states, t.drone_names, mission.regions, t.sample_period)
        for t in (flown.dense_trace, flown.trace)
    )
    log.info("simulated in %.2f s: robustness %.3f", simulation_s, simulated)
    errors, bounds = flown.max_tracking_error(), flown.position_error_bound()
    drones = {
        name: DroneOutcome(
            position_error=errors[name]["position"],
            position_error_bound=bounds[name],
            velocity_error=errors[name]["velocity"],
            attitude_error=errors[name]["attitude"],
            saturation_events=int(flown.saturation_events[name]),
            mixer_clamps=int(flown.mixer_clamps[name]),
        )
        for name in mission.drone_names
    }
    return CodesignResult(
        mission=mission,
        certificate=certificate,
        certificate_name=certificate_name,
        margin=margin,
        plan=planned,
        simulation=flown,
        simulated_robustness=float(simulated),
        simulated_robustness_sampled=float(sampled),
        drones=drones,
        wind=options.wind,
        wind_within_assumption=options.wind <= certificate.assumptions.wind + 1e-12,
        times_s={**(times_s or {}), "simulation": simulation_s},
    )
