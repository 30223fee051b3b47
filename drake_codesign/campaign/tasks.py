"""The three kinds of campaign task, as plain functions a Dask worker runs.

- :func:`synthesize_task`: one certificate per synthesis settings.
- :func:`plan_task`: one plan per (mission, limits, certificate).
- :func:`flight_task`: one flight per (plan, wind, seed): a :class:`FlightRow`.

No task raises: a failure is returned as an outcome carrying its error (a plan's
or a certificate's error becomes the error of every flight that needed it), so
one bad task never stops the campaign. Arguments and results cross process
boundaries by pickle; Drake's ``PiecewisePolynomial`` does not pickle, so a plan
travels without its trajectories and the worker rebuilds them from the
waypoints with the planner's own function (:func:`pack_plan`, :func:`unpack_plan`:
the same arithmetic, so the same trajectories bit for bit).
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from typing import Any

from drake_codesign.campaign.results import NAN, FlightRow, one_line
from drake_codesign.control.certificate import Certificate
from drake_codesign.mission import Mission


@dataclass(frozen=True)
class CertificateOutcome:
    """A certificate to fly with, or why there is none.

    Attributes:
        name: its name in results.csv.  certificate: None when ``error``.
        error: one line; empty on success.  wall_s: time to get it (synthesis), s.
    """

    name: str
    certificate: Certificate | None
    error: str = ""
    wall_s: float = 0.0


@dataclass(frozen=True)
class PlanOutcome:
    """A plan for one (mission, limits, certificate), or why there is none.

    Attributes:
        mission: the mission with the limits planned for.
        certificate: the certificate outcome it planned with.
        margin: the required robustness margin, m (NaN when unknown).
        plan: the PlanResult without its trajectories (:func:`pack_plan`), or None.
        error: one line; empty on success.  wall_s: planning wall time, s.
    """

    mission: Mission
    certificate: CertificateOutcome
    margin: float = NAN
    plan: Any = None
    error: str = ""
    wall_s: float = 0.0


def warm_up() -> None:
    """Imports what the tasks need (Drake, the planner, the simulation), so that a worker
    pays for it once before its first task and ``wall_s`` measures flights only."""
    import drake_codesign.pipeline  # noqa: F401
    import drake_codesign.planning  # noqa: F401
    import drake_codesign.sim  # noqa: F401


def describe_error(error: BaseException) -> str:
    """An exception as one line: ``TypeName: message``."""
    return one_line(f"{type(error).__name__}: {error}")


def synthesize_task(name: str, settings) -> CertificateOutcome:
    """Synthesizes a certificate with ``settings`` (a SynthesisSettings)."""
    from drake_codesign.control.synthesis.assemble import synthesize_certificate

    started = time.perf_counter()
    try:
        certificate, _ = synthesize_certificate(settings)
    except Exception as error:  # any failure is a result of the campaign, not its end
        return CertificateOutcome(
            name, None, f"synthesis: {describe_error(error)}", time.perf_counter() - started
        )
    return CertificateOutcome(name, certificate, "", time.perf_counter() - started)


def pack_plan(plan):
    """The PlanResult without its (unpicklable) trajectories."""
    return dataclasses.replace(plan, trajectories={})


def unpack_plan(packed):
    """The PlanResult with its trajectories rebuilt from the waypoints."""
    from drake_codesign.planning.minjerk import spline_trajectory
    from drake_codesign.planning.shapes import segment_shape

    shape = segment_shape(packed.spline)
    trajectories = {
        name: spline_trajectory(
            packed.waypoints[d], packed.start_velocities[d], packed.segment_duration, shape
        )
        for d, name in enumerate(packed.drone_names)
    }

    return dataclasses.replace(packed, trajectories=trajectories)


def plan_task(mission: Mission, certificate: CertificateOutcome) -> PlanOutcome:
    """Plans ``mission`` with the margin ``certificate`` requires."""
    from drake_codesign.pipeline import plan_for_certificate

    if certificate.error:
        return PlanOutcome(mission, certificate, error=certificate.error)
    started = time.perf_counter()
    try:
        margin, planned, _ = plan_for_certificate(
            mission, certificate.certificate, certificate.name
        )
    except Exception as error:
        return PlanOutcome(
            mission,
            certificate,
            error=f"planning: {describe_error(error)}",
            wall_s=time.perf_counter() - started,
        )
    return PlanOutcome(
        mission, certificate, margin, pack_plan(planned), wall_s=time.perf_counter() - started
    )


def empty_row(mission: Mission, certificate: str, wind: float, seed: int, error: str) -> FlightRow:
    """The row of a flight that failed before anything was measured."""
    limits = mission.limits
    return FlightRow(
        mission=mission.name,
        velocity=float(limits.velocity),
        acceleration=float(limits.acceleration),
        jerk=float(limits.jerk),
        certificate=certificate,
        wind=float(wind),
        seed=int(seed),
        error=one_line(error),
    )


def _planned_fields(planned: PlanOutcome) -> dict[str, float]:
    """The row's planning and certificate columns, as far as they are known."""
    values: dict[str, float] = {}
    certificate = planned.certificate.certificate
    if certificate is not None:
        values.update(
            delta_position=float(certificate.delta_position),
            delta_velocity=float(certificate.delta_velocity),
            delta_attitude=float(certificate.delta_attitude),
        )
    if planned.plan is not None:
        continuous = float(planned.plan.robustness_continuous)
        values.update(
            planned_robustness=float(planned.plan.robustness),
            planned_robustness_continuous=continuous,
            required_margin=float(planned.margin),
            certified_slack=continuous - float(planned.margin),
        )
    return values


def result_row(result, wind: float, seed: int, wall_s: float, planned: PlanOutcome) -> FlightRow:
    """The row of a flown :class:`~drake_codesign.pipeline.CodesignResult`."""
    drones = result.drones.values()
    failed = [link.label for link in result.chain_links if link.status == "FAIL"]
    row = empty_row(result.mission, result.certificate_name, wind, seed, "")
    return dataclasses.replace(
        row,
        **_planned_fields(planned),
        simulated_robustness=float(result.simulated_robustness),
        position_error=max(float(d.position_error) for d in drones),
        position_error_continuous=max(float(d.position_error_bound) for d in drones),
        velocity_error=max(float(d.velocity_error) for d in drones),
        attitude_error=max(float(d.attitude_error) for d in drones),
        mixer_clamps=sum(int(d.mixer_clamps) for d in drones),
        saturation_events=sum(int(d.saturation_events) for d in drones),
        chain_holds=bool(result.chain_holds),
        failed_links=";".join(failed),
        wall_s=wall_s,
    )


def _known_fields(planned: PlanOutcome) -> dict[str, float]:
    """:func:`_planned_fields`, or nothing when the outcome itself is broken."""
    try:
        return _planned_fields(planned)
    except Exception:
        return {}


def flight_task(
    planned: PlanOutcome, wind: float, seed: int, model: str = "full", law: str = "auto"
) -> FlightRow:
    """Flies the plan in wind ``wind`` (m/s^2) with ``seed`` and checks the chain; ``law``:
    how the flight computer samples its law (``sim.LAWS``; the flight does not depend on it).
    """
    from drake_codesign.pipeline import RunOptions, fly_and_check

    name = planned.certificate.name
    started = time.perf_counter()
    if planned.error:
        row = empty_row(planned.mission, name, wind, seed, planned.error)
        return dataclasses.replace(row, **_known_fields(planned))
    try:
        result = fly_and_check(
            planned.mission,
            planned.certificate.certificate,
            name,
            planned.margin,
            unpack_plan(planned.plan),
            RunOptions(wind=float(wind), seed=int(seed), model=model, law=law),
        )
        return result_row(result, wind, seed, time.perf_counter() - started, planned)
    except Exception as error:
        row = empty_row(planned.mission, name, wind, seed, f"flight: {describe_error(error)}")
        return dataclasses.replace(
            row, **_known_fields(planned), wall_s=time.perf_counter() - started
        )
