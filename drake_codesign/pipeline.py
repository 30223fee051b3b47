"""The co-design procedure end to end: certificate -> plan -> simulate -> check.

:func:`run_codesign` is what ``drake-codesign run`` does, as a library call: it
takes a mission and a certificate, plans with the margin the certificate
requires, flies every UAV in the Drake Diagram, evaluates the specification on
the flown trajectories and checks every link of the guarantee chain:

    certificate covers the mission's limits and the wind
    and planned robustness (continuous-time lower bound) >= required margin
    => every UAV stays in the certified set {V <= eta}, so within the delta box
    => the flown trajectories satisfy the specification.

Each link is checked independently on the simulated flight, so a broken link is
reported, not assumed (:attr:`CodesignResult.chain_links`: the one list of links that
``run``'s chain line, report.json ``chain``, a campaign's ``failed_links`` and the case-study
table read). The tracking link holds only when the flight stayed in the
certified set: V(z) <= eta (``max_V_ratio`` <= 1) and every error group (position,
velocity, attitude, in the certificate's coordinates) within its delta; for a sampled-data
certificate also in its sample-time set at every sample instant (``max_sample_V_ratio``
<= 1, the hypothesis of its proof's induction). The position
error is bounded in continuous time (dense log at the control period plus a
between-samples allowance); velocity, attitude and V are checked at the dense log's
samples only (:data:`SAMPLED_ONLY`), and the report says so. Inputs are checked
against their limits and the spec on the flown trace at the control period. The
rotors link (no mixer clamp) is checked for a rotor-level certificate (:func:`rotor_level`:
its model keeps every commanded rotor speed inside the limits on its set, so a clamp means
the flight left the model); for the 8-state certificates, whose model commands the rates
directly, clamps are reported and the link is "not checked".
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from drake_codesign.control.certificate import (
    Certificate,
    PlanFacts,
    current_name,
    select_certificate,
    shipped_certificates,
)
from drake_codesign.control.modes import MODES
from drake_codesign.control.proof_scope import ProofScope, proof_scope
from drake_codesign.control.sample_set import sample_levels
from drake_codesign.errors import InputError
from drake_codesign.mission import Mission
from drake_codesign.stl import required_margin, robustness
from drake_codesign.wind_extremes import WindExtremes

log = logging.getLogger(__name__)

SAMPLED_ONLY = ("velocity", "attitude", "V")
"""What the tracking link checks at the dense log's samples only (no between-samples
allowance is claimed for them); the position error is bounded in continuous time.
Flat-rate certificates add ``yaw_rate``, sampled-data ones ``sample_V`` (:func:`sampled_only`)."""


def sampled_only(certificate: Certificate) -> tuple[str, ...]:
    """The groups the tracking link checks at the dense samples only for ``certificate``:
    :data:`SAMPLED_ONLY`, plus ``yaw_rate`` (|w_z| <= Omega) for a flat-rate one and
    ``sample_V`` (the sample-time set, :func:`is_sampled_data`) for a sampled-data one."""
    return (
        SAMPLED_ONLY
        + (("yaw_rate",) if MODES[certificate.mode].rigid_body else ())
        + (("sample_V",) if is_sampled_data(certificate) else ())
    )


def is_sampled_data(certificate: Certificate) -> bool:
    """Whether ``certificate`` is a sampled-data one (``notes.sampled``): its proof's
    induction needs the errors the law samples in the sample-time set {V_k <= 1 / c_k} at
    every sample instant (:mod:`drake_codesign.control.sample_set`), the start included."""
    return isinstance(certificate.notes, dict) and "sampled" in certificate.notes


_RATIO_TOLERANCE = 1e-9
_SEGMENT_GRID_TOLERANCE = 1e-9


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
        attitude_gains: the rotor-level stack's rate loop
            (:class:`drake_codesign.systems.parameters.AttitudeLoopGains`); None: defaults.
        law: how the flight computer samples its law (:data:`drake_codesign.sim.LAWS`): the
            same flight either way, only its speed differs.
    """

    wind: float = 0.0
    seed: int = 0
    planner_options: Any = None
    model: str = "full"
    control_period: float | None = None
    attitude_gains: Any = None
    law: str = "auto"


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
        max_V_ratio: max over the dense log of V(z) / eta, the certificate's Lyapunov
            function at the controller's variables (no unit; <= 1: inside the certified set
            at every dense sample); NaN when not recorded.
        max_yaw_rate: max over the dense log of the body yaw rate |w_z|, rad/s (checked
            against a flat-rate certificate's Omega); NaN when not recorded.
        max_sample_V_ratio: max over the flight computer's sample instants (the dense log)
            of max_k c_k V_k, a sampled-data certificate's sample-time set ratio (no unit;
            <= 1: in the set the proof's induction assumes at every sample, the start
            included); NaN when not recorded.
    """

    position_error: float
    position_error_bound: float
    velocity_error: float
    attitude_error: float
    saturation_events: int
    mixer_clamps: int
    max_V_ratio: float = math.nan
    max_yaw_rate: float = math.nan
    max_sample_V_ratio: float = math.nan

    def within(self, certificate: Certificate) -> dict[str, bool]:
        """group -> within its bound: ``position`` (the continuous-time bound against
        delta_position), ``velocity``, ``attitude`` (dense maxima against their deltas),
        ``V`` (max_V_ratio <= 1; False when not recorded) and, for a flat-rate certificate,
        ``yaw_rate`` (max |w_z| <= Omega, :func:`yaw_rate_limit`; False when not recorded)
        and, for a sampled-data certificate, ``sample_V`` (max_sample_V_ratio <= 1; False
        when not recorded)."""
        checks = {
            "position": self.position_error_bound <= certificate.delta_position,
            "velocity": self.velocity_error <= certificate.delta_velocity,
            "attitude": self.attitude_error <= certificate.delta_attitude,
            "V": self.max_V_ratio <= 1.0 + _RATIO_TOLERANCE,
        }
        omega = yaw_rate_limit(certificate)
        if omega is not None:
            checks["yaw_rate"] = self.max_yaw_rate <= omega * (1.0 + _RATIO_TOLERANCE)
        if is_sampled_data(certificate):
            checks["sample_V"] = self.max_sample_V_ratio <= 1.0 + _RATIO_TOLERANCE
        return checks


def rotor_level(certificate: Certificate) -> bool:
    """Whether ``certificate``'s model includes the rotors: a flat-rate certificate's rotor
    budget (``notes.rotor_budget``) proves every commanded squared rotor speed inside [0,
    w_max^2] on its set (the sample-time set for a sampled-data one, where the law is read),
    so a mixer clamp on its flight means the flight left the certificate's model. The
    8-state modes (paper, improved, flat) command the roll and pitch rates directly: their
    model has no rotors."""
    return MODES[certificate.mode].rigid_body


@dataclass(frozen=True)
class ChainLink:
    """One link of the guarantee chain on one flight.

    Attributes:
        label: ``wind``, ``margin``, ``tracking``, ``inputs``, ``rotors`` or ``spec`` (run's
            chain line, report.json ``chain.links``, results.csv ``failed_links``).
        checked: whether the link is checked on this flight (False: ``rotors`` for a
            certificate whose model has no rotors, or a flight on the 8-state model).
        holds: the link held (meaningful only when ``checked``).
        detail: what failed, or why the link is not checked; empty when it holds.
    """

    label: str
    checked: bool
    holds: bool
    detail: str = ""

    @property
    def status(self) -> str:
        """``"ok"``, ``"FAIL"`` or ``"not checked"``."""
        if not self.checked:
            return "not checked"
        return "ok" if self.holds else "FAIL"


def yaw_rate_limit(certificate: Certificate) -> float | None:
    """Omega, rad/s: the body yaw rate bound |w_z| <= Omega a flat-rate certificate's set
    assumes (``notes.rate_law.yaw_rate_limit``); None for the other modes.

    Raises:
        InputError: a flat-rate certificate without a valid ``notes.rate_law``.
    """
    if not MODES[certificate.mode].rigid_body:
        return None
    from drake_codesign.control.flat_rate import law_from_certificate

    return float(law_from_certificate(certificate, "certificate").yaw_rate_limit)


def check_flyable(
    mission: Mission, certificate: Certificate, certificate_name: str, control_period: float
) -> None:
    """The cheap checks before any work: the segment grid (:func:`check_segment_grid`), a
    sampled-data certificate's levels, and that the certificate is for the UAV flown.

    Raises:
        InputError: naming the mission or the certificate file and the key.
    """
    from drake_codesign.sim import check_parameters
    from drake_codesign.systems.parameters import QuadrotorParameters

    check_segment_grid(mission, certificate, control_period)
    sample_levels(certificate, certificate_name)  # malformed notes.sampled: before any work
    check_parameters(certificate, QuadrotorParameters(), certificate_name)  # the UAV flown


def check_segment_grid(mission: Mission, certificate: Certificate, control_period: float) -> None:
    """Refuses a flat-rate flight whose segment breaks are off the control sample grid.

    A min-snap plan's snap jumps at every segment break (every ``segment_duration`` s from
    t = 0); the flight computer holds the law's snap feed-forward from the last sample, so
    the flown law is the certified one between samples only when every break is a sample
    time: ``segment_duration`` an integer multiple of ``control_period`` (relative
    tolerance 1e-9). Other modes: no check.

    A certificate that proves the sample-and-hold (``assumptions.hold_period``) is also
    checked against this flight's ``control_period`` (:meth:`Certificate.check_covers`).

    Raises:
        InputError: (mission file, ``planner.segment_duration``) off the grid; (certificate,
            ``assumptions.hold_period`` or ``.crackle``) a hold it does not cover.
    """
    if not MODES[certificate.mode].needs_snap:
        return
    if certificate.assumptions.hold_period is not None:
        certificate.check_covers(
            mission.limits, PlanFacts.of(mission.planner, control_period), source="certificate"
        )
    duration = float(mission.planner.segment_duration)
    ratio = duration / control_period
    if abs(ratio - round(ratio)) > _SEGMENT_GRID_TOLERANCE * ratio:
        raise InputError(
            mission.source,
            "planner.segment_duration",
            f"{duration:g} s is not a whole number of control periods ({control_period:g} s): "
            "a flat-rate certificate needs every segment break (where the planned snap "
            "jumps) on the control sample grid",
        )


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
        wind: the flight's declared wind bound (``--wind``), m/s^2.
        wind_within_assumption: the flight's wind is inside the certificate's assumption
            (:func:`wind_within`: the declared bound and the flown winds' exact max, and
            with ``assumptions.wind_rate`` their exact max rate).
        wind_extremes: the flown winds' exact max |w| (m/s^2) and max |dw/dt| (m/s^3).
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
    wind_extremes: WindExtremes = field(default_factory=lambda: WindExtremes(0.0, 0.0))

    @property
    def planned_margin_met(self) -> bool:
        """The certified continuous-time robustness of the plan is at least the margin."""
        return self.plan.robustness_continuous >= self.margin

    @property
    def tracking_checks(self) -> dict[str, dict[str, bool]]:
        """drone -> group -> within its bound (:meth:`DroneOutcome.within`)."""
        return {name: d.within(self.certificate) for name, d in self.drones.items()}

    @property
    def tracking_within_bound(self) -> bool:
        """Every UAV stayed in the certified set: V <= eta and every error group within its
        delta (position in continuous time, the others at the dense samples, see
        :func:`sampled_only`)."""
        return all(all(checks.values()) for checks in self.tracking_checks.values())

    @property
    def inputs_within_bounds(self) -> bool:
        """No control input had to be clipped."""
        return all(d.saturation_events == 0 for d in self.drones.values())

    @property
    def rotors_within_limits(self) -> bool:
        """The mixer never clamped a rotor speed, so every command was realized exactly.

        A clamp means the plant received another wrench than the law or the rate loop
        asked for. It is the ``rotors`` link of the chain for a rotor-level certificate
        (:func:`rotor_level`, flown on the rotor-level plant); for an 8-state one it is
        below the certificate's model and only reported (:attr:`rotors_checked`).
        """
        return all(d.mixer_clamps == 0 for d in self.drones.values())

    @property
    def rotors_checked(self) -> bool:
        """The ``rotors`` link applies: a rotor-level certificate flown on the rotor-level
        plant (the 8-state model flown with ``model="ideal"`` has no rotors)."""
        return rotor_level(self.certificate) and self.simulation.model == "full"

    @property
    def satisfied(self) -> bool:
        """The flown trajectories satisfy the specification (robustness > 0)."""
        return self.simulated_robustness > 0.0

    @property
    def chain_links(self) -> tuple[ChainLink, ...]:
        """The links of the guarantee chain on this flight, in this order.

        The wind stayed inside the certificate's assumption, the plan's certified
        continuous-time robustness reached the margin, every UAV stayed in the certified
        set (:attr:`tracking_within_bound`), no controller input was clipped, no rotor
        speed was clamped (checked for a rotor-level certificate only,
        :attr:`rotors_checked`), and the flown trace satisfies the specification.
        """
        c = self.certificate
        outside = [f"{name} {group}" for name, checks in self.tracking_checks.items()
                   for group, ok in checks.items() if not ok]  # fmt: skip
        clamped = [f"{n} {d.mixer_clamps}" for n, d in self.drones.items() if d.mixer_clamps]
        if self.rotors_checked:
            rotors = "rotor speeds clamped (" + ", ".join(clamped) + " mixer samples): the "
            rotors += "flight left the certificate's rotor-level model"
        elif rotor_level(c):
            rotors = "the 8-state model flown has no rotors"
        else:
            rotors = f"the {c.mode}-mode certificate's model commands the rates directly"
        links = (
            ("wind", True, self.wind_within_assumption,
             "; ".join(wind_failures(c.assumptions, self.wind, self.wind_extremes))),
            ("margin", True, self.planned_margin_met, "planned robustness below the margin"),
            ("tracking", True, self.tracking_within_bound,
             "outside the certified set: " + ", ".join(outside)),
            ("inputs", True, self.inputs_within_bounds, "inputs clipped"),
            ("rotors", self.rotors_checked, self.rotors_within_limits, rotors),
            ("spec", True, self.satisfied, "flown trajectories violate the spec"),
        )  # fmt: skip
        return tuple(
            ChainLink(label, checked, holds, "" if checked and holds else detail)
            for label, checked, holds, detail in links
        )

    @property
    def proof_scope(self) -> ProofScope:
        """What the certificate's proof covers of this flight (report.json
        ``certificate.claim`` and ``proof_covers_flight``, run's summary line): the flown
        stack and control period, and the wind link (:func:`~drake_codesign.control.
        proof_scope.proof_scope`)."""
        return proof_scope(
            self.certificate,
            self.simulation.dense_trace.sample_period,
            self.simulation.model,
            wind_within=self.wind_within_assumption,
        )

    @property
    def chain_holds(self) -> bool:
        """Every checked link of the guarantee chain held on this flight
        (:attr:`chain_links`)."""
        return all(link.holds for link in self.chain_links if link.checked)


def load_certificate(name_or_path: str) -> Certificate:
    """A certificate by file path, or by the name of a shipped one (``paper``,
    ``improved-map0-calm``, ...; ``drake-codesign certificates`` lists them).

    Raises:
        InputError: neither an existing file nor a shipped name, or not a valid certificate.
    """
    from pathlib import Path

    if Path(name_or_path).is_file():
        return Certificate.load(name_or_path)
    shipped = shipped_certificates()
    name = current_name(name_or_path)
    if name in shipped:
        return Certificate.load(shipped[name])
    raise InputError(
        str(name_or_path),
        "",
        f"neither a certificate file nor a shipped certificate ({', '.join(shipped)}; see "
        "drake-codesign certificates)",
    )


def mission_certificate(mission: Mission, wind: float = 0.0) -> tuple[str, Certificate]:
    """The certificate a mission flies with by default: its ``controller`` key, else the
    shipped certificate with the smallest position bound covering its limits and the wind,
    a flat-rate one (the rotor-level model) first.

    Raises:
        InputError: no shipped certificate covers the mission's limits and the wind (the
            message says which and suggests ``--synthesize``); a mission's ``controller``
            key is not checked against the wind here (the chain's wind link reports it).
    """
    if mission.controller is not None:
        return mission.controller, Certificate.load(shipped_certificates()[mission.controller])
    plan = PlanFacts.of(mission.planner)
    # A flat-rate certificate is a claim about the rotor-level stack that flies (roll and
    # pitch rates as states, torques the rotors can give); the others about the 8-state model.
    for mode in tuple(name for name, m in MODES.items() if m.rigid_body) + (None,):
        try:
            return select_certificate(mission.limits, plan, wind=wind, mode=mode)
        except InputError:
            pass
    limits = mission.limits
    asked = f"|v| <= {limits.velocity:g}, |a| <= {limits.acceleration:g}, |j| <= {limits.jerk:g}"
    shipped = [Certificate.load(path) for path in shipped_certificates().values()]
    covering = [c.assumptions.wind for c in shipped if c.covers(limits, plan)]
    if covering:
        what = (
            f"no shipped certificate covers wind {wind:g} m/s^2 at the mission's limits "
            f"({asked}); the shipped ones assume wind <= {max(covering):g}: add --synthesize "
            "to synthesize one, or --controller CERT to fly another"
        )
    else:
        what = (
            f"no shipped certificate covers the mission's limits ({asked}): synthesize one "
            "(drake-codesign synthesize --config FILE --out CERT.json) and pass it with "
            "--controller CERT.json"
        )
    raise InputError(mission.source, "limits", what)


def run_codesign(
    mission: Mission,
    certificate: Certificate,
    certificate_name: str,
    options: RunOptions = RunOptions(),
    synthesis_time_s: float = 0.0,
    progress: Callable[[float, float], None] | None = None,
) -> CodesignResult:
    """Plans with the certificate's margin, simulates every UAV and checks the chain.

    ``progress(t, duration)`` (s) is called as the simulation advances (None: silent).

    Raises:
        InputError: the certificate does not cover the mission's limits.
    """
    check_flyable(mission, certificate, certificate_name, control_period(options))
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
        progress=progress,
    )


def control_period(options: RunOptions) -> float:
    """The flight computer's period, s, under ``options`` (the flat-rate law runs at one
    period: the attitude loop's)."""
    from drake_codesign.systems.parameters import ControlTiming

    if options.control_period is not None:
        return float(options.control_period)
    return float(ControlTiming().attitude_period)


def plan_for_certificate(
    mission: Mission, certificate: Certificate, certificate_name: str, planner_options=None
) -> tuple[float, Any, float]:
    """Checks the certificate against the mission and plans with the margin it requires.

    Returns:
        (margin in m, the PlanResult, planning wall time in s).
    """
    from drake_codesign.planning import plan

    certificate.check_covers(mission.limits, PlanFacts.of(mission.planner), source=certificate_name)
    margin = required_margin(mission.spec, certificate.delta_position, certificate.delta_velocity)
    log.info(
        "certificate %s: delta_position %.3f m -> required robustness margin %.3f m",
        certificate_name,
        certificate.delta_position,
        margin,
    )
    started = time.perf_counter()
    # The planner's per-start lines (solver statuses) are details: debug level.
    planned = plan(mission, margin, planner_options, progress=log.debug)
    planning_s = time.perf_counter() - started
    log.info(
        "planned in %.2f s (best of %d initial guesses): robustness %.3f m at the samples, "
        ">= %.3f m in continuous time, margin %.3f m",
        planning_s,
        len(planned.starts),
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
    progress: Callable[[float, float], None] | None = None,
) -> CodesignResult:
    """Flies a plan in the Drake Diagram and measures every link of the guarantee chain.

    ``progress(t, duration)`` (s) is called as the simulation advances (None: silent).
    """
    from drake_codesign.sim import simulate

    check_segment_grid(mission, certificate, control_period(options))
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
        gains=options.attitude_gains,
        progress=progress,
        certificate_source=certificate_name,
        law=options.law,
    )
    simulation_s = time.perf_counter() - started
    simulated, sampled = (
        robustness(mission.spec, t.states, t.drone_names, mission.regions, t.sample_period)
        for t in (flown.dense_trace, flown.trace)
    )
    log.info("simulated in %.2f s: flown robustness %.3f m", simulation_s, simulated)
    errors, bounds = flown.max_tracking_error(), flown.position_error_bound()
    ratios = flown.max_lyapunov_ratio(certificate.eta)
    yaw_rates = flown.max_yaw_rate()
    sample_ratios = flown.max_sample_ratio()
    drones = {
        name: DroneOutcome(
            position_error=errors[name]["position"],
            position_error_bound=bounds[name],
            velocity_error=errors[name]["velocity"],
            attitude_error=errors[name]["attitude"],
            saturation_events=int(flown.saturation_events[name]),
            mixer_clamps=int(flown.mixer_clamps[name]),
            max_V_ratio=ratios.get(name, math.nan),
            max_yaw_rate=yaw_rates.get(name, math.nan),
            max_sample_V_ratio=sample_ratios.get(name, math.nan),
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
        wind_within_assumption=wind_within(
            certificate.assumptions, options.wind, flown.wind_extremes
        ),
        times_s={**(times_s or {}), "simulation": simulation_s},
        wind_extremes=flown.wind_extremes,
    )


def wind_within(assumptions, declared: float, flown: WindExtremes) -> bool:
    """The chain's wind link: no :func:`wind_failures`."""
    return not wind_failures(assumptions, declared, flown)


def wind_failures(assumptions, declared: float, flown: WindExtremes) -> list[str]:
    """What breaks the wind link, one line each (empty: it holds): the declared bound
    ``declared`` (m/s^2) or the flown winds' exact max |w| beyond ``assumptions.wind`` (the
    line names which of the two, with both numbers and the certificate's), and,
    for a certificate that assumes a wind rate (``assumptions.wind_rate``, m/s^3), the flown
    winds' exact max |dw/dt| beyond it (relative tolerance 1e-9). A certificate without it
    assumes a bound only."""
    failures = []
    rate = assumptions.wind_rate
    if rate is not None and flown.max_rate > rate * (1.0 + 1e-9):
        failures.append(f"wind rate {flown.max_rate:.3g} m/s^3 beyond the certificate's {rate:g}")
    bound = assumptions.wind
    declared_over, flown_over = declared > bound + 1e-12, flown.max > bound + 1e-12
    if declared_over:
        also = ", also beyond" if flown_over else ""
        failures.append(
            f"declared wind {declared:g} m/s^2 beyond the certificate's {bound:g} (flown max "
            f"{flown.max:.6g}{also})"
        )
    elif flown_over:
        failures.append(
            f"flown wind max {flown.max:.6g} m/s^2 beyond the certificate's {bound:g} "
            f"(declared {declared:g})"
        )
    return failures
