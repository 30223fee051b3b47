"""Closed-loop simulation of a fleet: plan + certificate -> flown trace, tracking errors, counters.

:func:`simulate` builds the fleet Diagrams (one closed loop per UAV, see
:mod:`drake_codesign.systems.diagram`; one Diagram per group of UAVs), flies them from the
mission's start states, and turns the logs into a :class:`~drake_codesign.trace.Trace`
(positions, velocities, accelerations; extra columns ``<drone>.phi``,
``<drone>.theta`` and, for the full model, rotor speeds ``<drone>.w1..w4``).

Logs: the fleet is logged once, at the control period (the largest period that divides
the mission's sample period and is at most the digital loops' periods, :func:`log_period`;
0.01 s by default, where every loop updates): positions, velocities, attitude, rotor speeds,
the held command and the reference (:attr:`SimulationResult.dense_trace`, without the
accelerations). The tracking errors and the flown robustness are measured on it. The
sampled trace (:attr:`SimulationResult.trace`, sim.csv) is its every stride-th sample
(the mission's sample period), the same numbers at the same instants k * period (the
flight computer's sample instants, Drake's event times, not j * sample_period, which
differs by a rounding step at some j), so that at every sample both hold the values from
before the loops' update at that instant; its accelerations are the plant's, computed
after the flight from the logged state, rotor speeds (or command) and wind by the plant's
own formula (:func:`~drake_codesign.systems.diagram.logged_acceleration`: the same floats
as the plant's ``acceleration`` output there). One log instead of a second one published
after every ``AdvanceTo`` to a sample instant lets the simulator run for a second at a
time (one ``AdvanceTo`` per divergence check) and evaluates no Python system for the
trace: 0.60x the CPU time of a 16-UAV flight (measured against the two-log code).

Between two dense samples the position error is bounded in continuous time by
:meth:`SimulationResult.position_error_bound`: the position error's derivative
is the velocity error (for a C^1 reference; the planner's min-jerk splines are
C^2) and the velocity error's derivative is a - a_ref, bounded by the thrust
limit, g, the wind bound and the plan's largest acceleration
(:func:`error_acceleration_bound`). The bound is about the simulated plant's
ODE, as integrated.

Integration: the flight stack is digital (sample-and-hold), so between two
inner-loop samples the plant is a smooth ODE with constant rotor speeds; it is
integrated with fixed-step second-order Runge-Kutta, one step per inner-loop
period (chosen by measurement: flown positions agree with error-controlled RK3
at 10x finer maximum steps to well below a millimetre, see
tests/test_sim_accuracy.py, at about half RK3's cost).

Fleet groups: the fleet flies as groups of :data:`FLEET_GROUP_SIZE` UAVs (1: each UAV on its
own), one Diagram and Simulator each, advanced in lockstep (the UAVs do not interact: the
same flights), in this process or, with ``workers`` > 1, shared out over forked processes
(:mod:`drake_codesign.lockstep`; the same flights, bit for bit).

Speed (issue 14's target: 16 UAVs x 20 s at >= 20x real time, analysis/bench_sim.py).
A fleet's UAV is the design's units and nothing else: reference, flight computer (which
holds Drake's rotor inputs with the rotor speeds, as rows of its one held group, so no system
squares them and one assignment per sample writes them; a C++ ``Demultiplexer`` selects them
for the plant), Drake's plant (with the wind drift and its sum when windy) and the one log; no
state8 selector or accelerometer (the log and
:func:`~drake_codesign.systems.diagram.logged_acceleration` give both). The flight computer
samples its law compiled (``law``: :mod:`drake_codesign.systems.compiled_law`, one numba
kernel call per sample, the same floats as the Python law) or in Python. The compiled law
costs less CPU time per step but numba costs a fixed time per process (its import and the
cached kernels' load; compiling them when the cache is cold), so ``law="auto"`` flies it from
:data:`COMPILED_LAW_MIN_STEPS` UAV-steps on, or once numba is imported, and the Python law
otherwise (``run``'s short flights). What a step costs and where it goes
(analysis/bench_sim.py, analysis/ablate_sim.py) is measured in docs/RESEARCH.md,
"Simulation speed".

Plant: the full model's rigid body is integrated by Drake's C++ ``QuadrotorPlant``
with our wind, g and rotor numbering around it
(:mod:`drake_codesign.systems.rigid_body`; ``rigid_body="python"`` flies the
Python :class:`~drake_codesign.systems.quadrotor.QuadrotorPlant` instead, the
same ODE, equal flights to rounding, tests/test_systems_rigid_body.py): a Python
derivative at every integrator stage of every UAV was about 40 % of a step's
instructions (callgrind, 2 UAVs); Drake's plant cuts a step's instructions by a
quarter (calm) or a fifth (wind), and the FlightComputer's Python update is then
about half of what remains.
"""

from __future__ import annotations

import logging
import math
import sys
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace

import numpy as np
from pydrake.systems.analysis import ResetIntegratorFromFlags, Simulator
from pydrake.systems.framework import Diagram
from pydrake.trajectories import PiecewisePolynomial

from drake_codesign.control.certificate import Certificate
from drake_codesign.control.coordinates import controller_variables
from drake_codesign.control.flat_rate import body_rates, flat_rate_error
from drake_codesign.control.modes import MODES
from drake_codesign.control.sample_set import sample_levels, sample_time_ratio
from drake_codesign.errors import InputError
from drake_codesign.lockstep import FlownGroup, fly
from drake_codesign.systems.diagram import (
    Fleet,
    FlightStack,
    logged_acceleration,
    make_fleet_diagram,
)
from drake_codesign.systems.parameters import (
    AttitudeLoopGains,
    ControlTiming,
    QuadrotorParameters,
)
from drake_codesign.systems.quadrotor import IdealState, QuadrotorState
from drake_codesign.systems.reference import check_position_trajectory
from drake_codesign.systems.rigid_body import set_rigid_body_state
from drake_codesign.trace import Trace
from drake_codesign.wind_extremes import KNOT_PERIOD, WindExtremes, wind_extremes

log = logging.getLogger(__name__)

MAX_TILT = 1.5
"""|roll| or |pitch| above this (rad) counts as a lost UAV (the ZYX angles are singular at pi/2)."""

_PARAMETER_TOLERANCE = 1e-9
_STRIDE_TOLERANCE = 1e-6
_TIME_TOLERANCE = 1e-9
"""s: a logged sample time at most this after a divergence check's instant is at it."""

LAWS = ("auto", "compiled", "python")
"""How :func:`simulate`'s flight computers sample their law (its ``law``)."""

COMPILED_LAW_MIN_STEPS = 50_000
"""UAV-steps (UAVs x inner samples) from which ``law="auto"`` flies the compiled law."""


def uav_steps(n_uavs: int, duration: float, timing: ControlTiming) -> float:
    """The flight computers' inner samples of a flight: UAVs x duration (s) / inner period."""
    return n_uavs * duration / timing.attitude_period


def compiled_law_pays(n_uavs: int, duration: float, timing: ControlTiming) -> bool:
    """Whether ``law="auto"`` flies the compiled law: the flight is long enough
    (:data:`COMPILED_LAW_MIN_STEPS` :func:`uav_steps`) to win back numba's fixed cost per
    process, or this process has paid it already (numba imported, by an earlier compiled
    flight or anyone).
    """
    steps = uav_steps(n_uavs, duration, timing)
    return steps >= COMPILED_LAW_MIN_STEPS or "numba" in sys.modules


FLEET_GROUP_SIZE = 1
"""UAVs per Diagram: a fleet flies as groups of this many closed loops (by default every UAV
on its own), one Diagram and Simulator each, advanced in lockstep. The UAVs do not
interact, so each flies exactly as in one fleet Diagram (fixed-step RK2 at the same step
times; tests/test_sim_golden.py). Measured on a shared machine (load 5-7 on 2 cores), 16
UAVs x 10 s in wind 0.3, CPU time over one Diagram of 16, medians of 3: groups of 8: 0.86,
4: 0.73, 2: 0.66, 1: 0.57; 4 UAVs: groups of 2: 0.85, 1: 0.86; one Diagram of 8 and one of
16 both execute about 278k instructions per UAV and step (callgrind), so a larger
Diagram's per-step work costs more by outgrowing the caches, not by doing more."""


class SimulationDiverged(InputError):
    """A UAV's state became non-finite or it flipped: the certificate cannot fly this plan.

    Attributes:
        drone: the UAV's name.  time: the first logged sample time that was bad, s.
    """

    def __init__(self, drone: str, time_s: float, what: str):
        self.drone = drone
        self.time = time_s
        super().__init__("simulation", f"{drone} at t={time_s:.3f} s", what)


@dataclass(frozen=True)
class WindSettings:
    """Bounded random wind, per UAV and axis: |w_l(t)| <= bound at all times.

    Values are drawn uniformly in [-bound, bound] every ``knot_period`` seconds and
    joined by a shape-preserving cubic (monotone between knots, so it never leaves
    the range of its knots).

    Attributes:
        bound: per-axis bound, m/s^2 (0: no wind).
        seed: seed of ``np.random.default_rng``.
        knot_period: s between random values.
    """

    bound: float = 0.0
    seed: int = 0
    knot_period: float = KNOT_PERIOD


def random_winds(
    names: tuple[str, ...], settings: WindSettings, duration: float
) -> dict[str, PiecewisePolynomial]:
    """One smooth random wind acceleration (3x1, m/s^2) per UAV over [0, duration] s."""
    rng = np.random.default_rng(settings.seed)
    n_knots = max(int(math.ceil(duration / settings.knot_period)) + 1, 3)
    breaks = settings.knot_period * np.arange(n_knots)
    winds = {}
    for name in names:
        values = rng.uniform(-settings.bound, settings.bound, size=(3, n_knots))
        winds[name] = PiecewisePolynomial.CubicShapePreserving(breaks, values, True)
    return winds


@dataclass(frozen=True)
class SimulationResult:
    """A flown fleet.

    Attributes:
        trace: flown states at the mission's sample times (see the module docstring for
            columns; sim.csv): ``dense_trace`` subsampled.
        tracking_error: drone -> (n, 8) tracking error e at trace.t, in the certificate's
            error coordinates (the ones its deltas bound): [p - p_ref, v - v_ref, phi, theta]
            in paper mode; the attitude relative to the reference attitude in improved mode
            (:mod:`drake_codesign.control.coordinates`).
        commands: drone -> (n, 3) clipped [f_t, u_x, u_y] held at trace.t.
        saturation_events: drone -> controller samples with an input clipped.
        mixer_clamps: drone -> inner-loop samples with a rotor speed clamped (0: ideal model).
        wall_time_s: wall time of the integration, s.
        model: ``"full"`` or ``"ideal"``.
        dense_trace: the same flight at the log period (:func:`log_period`), the same columns
            but the accelerations (NaN: absent; logging them costs a Python evaluation of the
            plant's dynamics per sample, and no spec the chain can certify reads them, see
            :func:`drake_codesign.stl.required_margin`).
        dense_tracking_error: drone -> (m, 8) tracking error at dense_trace.t.
        error_acceleration_bound: (3,) per-axis bound on |a - a_ref| over the whole flight,
            m/s^2 (:func:`error_acceleration_bound`).
        wind: the wind settings flown.
        dense_lyapunov: drone -> (m,) the certificate's V at the controller's variables at
            dense_trace.t (no unit; the certified set is V <= certificate.eta). Empty when
            not recorded (a result built by hand).
        cpu_time_s: this process's CPU time during the integration, s (NaN: not measured); on
            a shared machine less disturbed by other processes than ``wall_time_s``.
        dense_yaw_rate: drone -> (m,) |w_z|, the body yaw rate at dense_trace.t, rad/s (the
            flat-rate certificates assume |w_z| <= Omega); empty when the log has no full
            plant state.
        dense_sample_ratio: drone -> (m,) max_k c_k V_k at dense_trace.t, the per-block ratio
            of a sampled-data certificate's sample-time set (:mod:`drake_codesign.control.
            sample_set`; <= 1: inside it); the dense log's instants are the flight
            computer's samples and its states the ones the law sampled. Empty for a
            certificate without ``notes.sampled``.
        wind_extremes: the flown winds' exact max |w| and max |dw/dt| over the UAVs and
            axes (:func:`drake_codesign.wind_extremes.wind_extremes`; zeros in calm air).
    """

    trace: Trace
    tracking_error: dict[str, np.ndarray]
    commands: dict[str, np.ndarray]
    saturation_events: dict[str, int]
    mixer_clamps: dict[str, int]
    wall_time_s: float
    model: str
    dense_trace: Trace
    dense_tracking_error: dict[str, np.ndarray]
    error_acceleration_bound: np.ndarray
    wind: WindSettings = field(default_factory=WindSettings)
    dense_lyapunov: dict[str, np.ndarray] = field(default_factory=dict)
    cpu_time_s: float = math.nan
    dense_yaw_rate: dict[str, np.ndarray] = field(default_factory=dict)
    dense_sample_ratio: dict[str, np.ndarray] = field(default_factory=dict)
    wind_extremes: WindExtremes = field(default_factory=lambda: WindExtremes(0.0, 0.0))

    def max_tracking_error(self) -> dict[str, dict[str, float]]:
        """drone -> max inf-norm of the position, velocity and attitude errors (m, m/s, rad).

        Over the dense log (``dense_trace.t``); :meth:`position_error_bound` covers the
        position error between its samples as well.
        """
        groups = {"position": slice(0, 3), "velocity": slice(3, 6), "attitude": slice(6, 8)}
        return {
            name: {group: float(np.max(np.abs(error[:, s]))) for group, s in groups.items()}
            for name, error in self.dense_tracking_error.items()
        }

    def position_error_bound(self) -> dict[str, float]:
        """drone -> bound on max |p - p_ref|_inf over continuous time [0, duration], m.

        Per axis, on each interval [t_k, t_k + h] of the dense log (h its period), with
        e = p - p_ref, e' = v - v_ref (the plant's p' = v, the reference's p_ref' = v_ref)
        and |e''| = |a - a_ref| <= A (``error_acceleration_bound``), Taylor's theorem from
        the nearer end of the interval gives, for every t in it,
        ``|e(t)| <= max(|e(t_k)|, |e(t_k+h)|) + max(|e'(t_k)|, |e'(t_k+h)|) h/2 + A h^2/8``;
        the bound is the largest such value over intervals and axes.
        """
        h = self.dense_trace.sample_period
        curvature = np.asarray(self.error_acceleration_bound) * h**2 / 8.0
        bounds = {}
        for name, error in self.dense_tracking_error.items():
            position, velocity = np.abs(error[:, 0:3]), np.abs(error[:, 3:6])
            ends = np.maximum(position[:-1], position[1:])
            slopes = np.maximum(velocity[:-1], velocity[1:])
            bounds[name] = float(np.max(ends + slopes * h / 2.0 + curvature))
        return bounds

    def max_lyapunov_ratio(self, eta: float) -> dict[str, float]:
        """drone -> max over the dense log of V(z(t_k)) / eta (no unit; <= 1: inside the
        certified set at every dense sample). Checked at the samples only: no between-samples
        allowance is claimed for V."""
        return {name: float(np.max(values) / eta) for name, values in self.dense_lyapunov.items()}

    def max_sample_ratio(self) -> dict[str, float]:
        """drone -> max over the dense log's samples (the flight computer's sample instants)
        of max_k c_k V_k (no unit; <= 1: the sample-time set of a sampled-data certificate
        held at every sample, the start included); empty without ``notes.sampled``."""
        return {name: float(np.max(v)) for name, v in self.dense_sample_ratio.items()}

    def max_yaw_rate(self) -> dict[str, float]:
        """drone -> max over the dense log of the body yaw rate |w_z|, rad/s (at the samples
        only); drones without a logged plant state are left out."""
        return {name: float(np.max(values)) for name, values in self.dense_yaw_rate.items()}


def log_period(sample_period: float, timing: ControlTiming) -> float:
    """The dense log period, s: sample_period / m for the smallest integer m >= 1 that makes
    it at most both loops' periods (0.05 s / 5 = 0.01 s at the defaults)."""
    control = min(timing.tracking_period, timing.attitude_period)
    stride = max(1, math.ceil(sample_period / control - _STRIDE_TOLERANCE))
    period = sample_period / stride
    # The control period itself when it is the same period, so that the dense log's Drake
    # event times k * period are the flight computer's sample instants, the same numbers.
    return control if abs(period - control) <= _STRIDE_TOLERANCE * control else period


def max_abs_acceleration(trajectory: PiecewisePolynomial, duration: float) -> np.ndarray:
    """(3,) per-axis max of |d^2 p / dt^2| of a position ``trajectory`` over [0, duration], m/s^2.

    Exact up to rounding: each segment's second derivative is a polynomial, whose
    extremes lie at the segment's ends or at real roots of its derivative.
    """
    acceleration = trajectory.derivative(2)
    breaks = np.asarray(acceleration.get_segment_times())
    peak = np.zeros(3)
    for segment in range(acceleration.get_number_of_segments()):
        start = breaks[segment]
        if start >= duration:
            break
        length = min(breaks[segment + 1], duration) - start
        for axis in range(3):
            coefficients = acceleration.getPolynomial(segment, axis, 0).GetCoefficients()
            coefficients = np.atleast_1d(coefficients)[::-1]  # highest power first
            roots = np.roots(np.polyder(coefficients)) if coefficients.size > 2 else []
            probes = [0.0, length] + [
                r.real for r in roots if abs(r.imag) < 1e-12 and 0.0 < r.real < length
            ]
            peak[axis] = max(peak[axis], np.max(np.abs(np.polyval(coefficients, probes))))
    return peak


def error_acceleration_bound(
    trajectories: Mapping[str, PiecewisePolynomial], duration: float, model: str,
    parameters: QuadrotorParameters, certificate: Certificate, wind: float,
) -> np.ndarray:  # fmt: skip
    """(3,) per-axis bound on |a - a_ref| over [0, duration] for every UAV, m/s^2.

    Plant: a = (f_t / m) R e_z - g e_z + w with |R e_z| components <= 1 at any attitude,
    so |a_x|, |a_y| <= f_max / m + w and |a_z| <= f_max / m + g + w, where f_max is the
    rotors' total thrust 4 b w_max^2 (full model) or the certificate's thrust bound (ideal
    model, whose controller clips to it), and w the wind bound. Reference: the largest
    |a_ref| per axis over all UAVs (:func:`max_abs_acceleration`).
    """
    if model == "full":
        f_max = 4.0 * parameters.thrust_coefficient * parameters.max_rotor_speed**2
    else:
        bounds = certificate.assumptions
        f_max = max(abs(bounds.input_lower[0]), abs(bounds.input_upper[0]))
    plant = f_max / parameters.mass + np.array([0.0, 0.0, parameters.g]) + wind
    reference = np.max([max_abs_acceleration(p, duration) for p in trajectories.values()], axis=0)
    return plant + reference


def check_parameters(certificate: Certificate, parameters: QuadrotorParameters, source: str):
    """Raises InputError unless the certificate was made for this UAV's mass, inertia and g."""
    assumed = certificate.assumptions
    for key, unit in (("mass", "kg"), ("Ix", "kg m^2"), ("Iy", "kg m^2"), ("g", "m/s^2")):
        theirs, ours = getattr(assumed, key), getattr(parameters, key)
        if abs(theirs - ours) > _PARAMETER_TOLERANCE * max(1.0, abs(ours)):
            raise InputError(
                source,
                f"assumptions.{key}",
                f"certificate is for {key} = {theirs:g} {unit}, the simulated UAV has {ours:g}",
            )


def plan_trajectories(plan) -> Mapping[str, PiecewisePolynomial]:
    """Drone -> position trajectory (3x1) of a PlanResult (``.trajectories``) or a plain mapping."""
    return plan.trajectories if hasattr(plan, "trajectories") else plan


def simulate(
    mission,
    plan,
    certificate: Certificate,
    wind: float = 0.0,
    seed: int = 0,
    *,
    model: str = "full",
    duration: float | None = None,
    parameters: QuadrotorParameters | None = None,
    gains: AttitudeLoopGains | None = None,
    timing: ControlTiming | None = None,
    progress: Callable[[float, float], None] | None = None,
    certificate_source: str = "certificate",
    integrator: str = "runge_kutta2",
    max_step: float | None = None,
    rigid_body: str = "drake",
    group_size: int = FLEET_GROUP_SIZE,
    workers: int = 1,
    law: str = "auto",
) -> SimulationResult:
    """Flies every UAV of ``mission`` along its planned trajectory with the certificate controller.

    Args:
        mission: a :class:`drake_codesign.mission.Mission` (drone order, starts, horizon,
            sample period).
        plan: a PlanResult, or a mapping drone name -> position PiecewisePolynomial (3x1).
        certificate: the tracking controller; its assumed mass/inertia/g must match
            ``parameters``.
        wind: per-axis bound of the random wind acceleration, m/s^2 (0: none).
        seed: seed of the random wind.
        model: ``"full"`` (rigid body, attitude loop, mixer) or ``"ideal"`` (8-state model).
        duration: simulated time, s (default: the mission's horizon).
        parameters, gains, timing: the simulated UAV and flight stack (None: the defaults
            of :mod:`drake_codesign.systems.parameters`).
        progress: called as progress(t, duration) after every logged sample chunk.
        certificate_source: the certificate's name in error messages.
        integrator: Drake integrator scheme (``ResetIntegratorFromFlags`` name).
        max_step: its (maximum) step, s (default: the inner-loop period).
        rigid_body: full model: ``"drake"`` (Drake's C++ QuadrotorPlant with our wind and
            rotors) or ``"python"`` (our QuadrotorPlant); the same ODE
            (:mod:`drake_codesign.systems.rigid_body`).
        group_size: UAVs per Diagram (:data:`FLEET_GROUP_SIZE`); the flight does not depend
            on it, only its speed (a size >= the fleet's: one Diagram, as before groups).
        workers: processes flying the groups (:func:`drake_codesign.lockstep.fly`): 1, this
            one, or more, this one and forked children (POSIX), each a share of the groups;
            the flight does not depend on it, only its wall time (on idle cores). Keep 1
            where the cores are busy already (a campaign's workers).
        law: full model: how the flight computer samples its law (:data:`LAWS`): ``"python"``,
            ``"compiled"`` (:mod:`drake_codesign.systems.compiled_law`) or ``"auto"``
            (:func:`compiled_law_pays`); the flight does not depend on it (the same floats),
            only its speed.

    Raises:
        InputError: a certificate for other UAV parameters, a missing, non-finite or
            too short trajectory, a negative wind bound or seed. SimulationDiverged (an
            InputError, so the CLI prints one line): a UAV's state blew up.
    """
    parameters = parameters or QuadrotorParameters()
    timing = timing or ControlTiming()
    names = mission.drone_names
    trajectories = plan_trajectories(plan)
    duration = float(mission.horizon if duration is None else duration)
    sample_period = float(mission.planner.sample_period)
    check_parameters(certificate, parameters, certificate_source)
    sample_levels(certificate, certificate_source)  # a malformed notes.sampled: one line
    if not (math.isfinite(wind) and wind >= 0):
        raise InputError("--wind", "", f"must be a finite number >= 0, got {wind!r}")
    if not duration >= sample_period:
        raise InputError(
            mission.source,
            "horizon",
            f"the flight lasts {duration:g} s, less than one sample period "
            f"({sample_period:g} s); give the mission a positive horizon",
        )
    if seed < 0:
        raise InputError("--seed", "", f"must be an integer >= 0, got {seed!r}")
    for name in names:
        if name not in trajectories:
            raise InputError("plan", f"trajectories.{name}", "no trajectory for this UAV")
        check_position_trajectory(trajectories[name], duration, "plan", f"trajectories.{name}")
    wind_settings = WindSettings(bound=float(wind), seed=seed)
    winds = random_winds(names, wind_settings, duration) if wind > 0 else None
    if law not in LAWS:
        raise ValueError(f"law must be one of {', '.join(LAWS)}, got {law!r}")
    compiled = law == "compiled" or (
        law == "auto" and compiled_law_pays(len(names), duration, timing)
    )
    stack = FlightStack(
        certificate, model, parameters, gains or AttitudeLoopGains(), timing, rigid_body, compiled
    )
    period = log_period(sample_period, timing)
    stride = int(round(sample_period / period))
    groups = []  # (fleet, simulator) per group_size UAVs, in mission order
    if not (isinstance(group_size, int) and group_size >= 1):
        raise ValueError(f"group_size must be an integer >= 1, got {group_size!r}")
    for first in range(0, len(names), group_size):
        group = names[first : first + group_size]
        fleet = make_fleet_diagram(
            {n: trajectories[n] for n in group}, stack, period,
            None if winds is None else {n: winds[n] for n in group},
        )  # fmt: skip
        simulator = Simulator(fleet.diagram)
        ResetIntegratorFromFlags(simulator, integrator, max_step or timing.attitude_period)
        _set_initial_states(fleet, mission, simulator.get_mutable_context())
        groups.append((fleet, simulator))
    last = int(round(duration / sample_period))  # the trace's samples are j = 0..last
    chunk = max(1, int(round(1.0 / sample_period)))  # check for divergence every ~1 s
    # Up to sample j at the log's instant j * stride, the same number as Drake's event time of
    # the log and the flight computer (not j * sample_period, which differs by a rounding step
    # at some j): no extra step, and the log, published at the end of the step to each
    # instant, holds the values from before the loops' update there.
    instants = [(min(j, last) * stride) * period for j in range(chunk, last + chunk, chunk)]
    started, cpu_started = time.perf_counter(), time.process_time()
    flown, stopped_at, children_cpu = fly(
        groups, instants, MAX_TILT, workers,
        None if progress is None else lambda t: progress(t, duration),
    )  # fmt: skip
    until = None if math.isnan(stopped_at) else stopped_at
    for group in flown:  # the first UAV in mission order with a bad sample, as in one Diagram
        _check_divergence(group, until)
    if until is not None:  # stopped, yet no logged sample shows it: flipped within a step
        raise SimulationDiverged(
            _most_tilted(flown), until, "pitch reached 90 degrees (the UAV flipped)"
        )
    wall_time = time.perf_counter() - started
    cpu_time = time.process_time() - cpu_started + children_cpu
    log.debug("simulated %d UAVs for %.1f s in %.2f s", len(names), duration, wall_time)
    result = _result(
        flown, stack, winds, last + 1, period, stride, wall_time, wind_settings,
        error_acceleration_bound(trajectories, duration, model, parameters, certificate, wind),
    )  # fmt: skip
    return replace(result, cpu_time_s=cpu_time)


def _set_initial_states(fleet: Fleet, mission, context) -> None:
    """Each plant starts at its drone's start position and velocity, level, at rest in rotation
    (the drones of ``mission`` that ``fleet`` flies)."""
    for drone in (d for d in mission.drones if d.name in fleet.uavs):
        plant = fleet.uavs[drone.name].GetSubsystemByName("plant")
        layout = IdealState if plant.num_continuous_states() == 8 else QuadrotorState
        state = layout.Zero()
        state.x, state.y, state.z = drone.start
        state.vx, state.vy, state.vz = drone.velocity
        if isinstance(plant, Diagram):  # make_rigid_body_plant
            set_rigid_body_state(plant, context, state[:])
        else:
            plant.GetMyMutableContextFromRoot(context).SetContinuousState(state[:])


def _most_tilted(flown: list[FlownGroup]) -> str:
    """The UAV whose last logged roll or pitch is the largest (rad)."""
    tilts = {
        name: float(np.nan_to_num(np.abs(logged["state8"][6:8, -1]), nan=np.inf).max())
        for group in flown
        for name, logged in group.logs.items()
        if logged["state8"].shape[1]
    }
    return max(tilts, key=tilts.get) if tilts else "a UAV"


def _check_divergence(group: FlownGroup, until: float | None) -> None:
    """Raises SimulationDiverged at the group's first logged sample (up to ``until`` s; None:
    all) with a non-finite or flipped state."""
    keep = slice(None) if until is None else group.times <= until + _TIME_TOLERANCE
    times = group.times[keep]
    for name, logged in group.logs.items():
        states = (logged["state"] if "state" in logged else logged["state8"])[:, keep]
        finite = np.all(np.isfinite(states), axis=0)
        tilt = logged["state8"][6:8, keep]
        upright = np.all(np.abs(np.nan_to_num(tilt, nan=np.inf)) < MAX_TILT, axis=0)
        bad = np.flatnonzero(~(finite & upright))
        if bad.size:
            k = bad[0]
            what = (
                "state is not finite (the flight diverged)"
                if not finite[k]
                else f"roll or pitch beyond {MAX_TILT} rad (the UAV flipped)"
            )
            raise SimulationDiverged(name, float(times[k]), what)


def _result(
    flown: list[FlownGroup], stack: FlightStack,
    winds: Mapping[str, PiecewisePolynomial] | None, n_samples: int, period: float,
    stride: int, wall_time: float, wind: WindSettings, acceleration_bound: np.ndarray,
) -> SimulationResult:  # fmt: skip
    """Turns the ``flown`` groups into a SimulationResult: the logs' samples (every ``period``
    s) up to the trace's ``n_samples``-th as the dense trace, every ``stride``-th of them as
    the trace, with the plant's accelerations there
    (:func:`~drake_codesign.systems.diagram.logged_acceleration`, in the ``winds`` flown);
    UAVs in the groups' order. Both on one grid: the trace's t is the dense trace's every
    ``stride``-th, the same numbers k * period."""
    certificate = stack.certificate
    dense_t = period * np.arange((n_samples - 1) * stride + 1)
    times, logged = _merged_logs(flown)
    dense, dense_errors, commands, dense_lyapunov, dense_yaw_rate, dense_ratio = _log_trace(
        (times, logged), certificate, dense_t
    )
    states = dense.states[:, ::stride].copy()
    sample_times = times[: dense_t.shape[0] : stride]
    for i, name in enumerate(dense.drone_names):
        at_samples = {port: values[:, : dense_t.shape[0] : stride]
                      for port, values in logged[name].items()}  # fmt: skip
        wind_values = None if winds is None else winds[name].vector_values(sample_times)
        states[i, :, 6:9] = logged_acceleration(stack, at_samples, wind_values).T
    sampled = Trace(
        t=dense_t[::stride], drone_names=dense.drone_names, states=states,
        extra={column: values[::stride] for column, values in dense.extra.items()},
    )  # fmt: skip
    return SimulationResult(
        trace=sampled,
        tracking_error={name: error[::stride] for name, error in dense_errors.items()},
        commands={name: command[::stride] for name, command in commands.items()},
        saturation_events={n: c for group in flown for n, c in group.saturation_events.items()},
        mixer_clamps={n: c for group in flown for n, c in group.mixer_clamps.items()},
        wall_time_s=wall_time,
        model=stack.model,
        dense_trace=dense,
        dense_tracking_error=dense_errors,
        error_acceleration_bound=acceleration_bound,
        wind=wind,
        dense_lyapunov=dense_lyapunov,
        dense_yaw_rate=dense_yaw_rate,
        dense_sample_ratio=dense_ratio,
        wind_extremes=WindExtremes.combined(wind_extremes(w) for w in (winds or {}).values()),
    )


def _merged_logs(flown: list[FlownGroup]) -> tuple[np.ndarray, dict]:
    """The groups' logs merged in order: sample times (n,) s and UAV name -> port -> values
    (port size, n). Raises RuntimeError unless every group logged at the same times (the
    groups of one flight do)."""
    times, merged = None, {}
    for group in flown:
        if times is not None and not np.array_equal(group.times, times):
            raise RuntimeError("the fleet's logs sampled at different times")
        times = group.times
        merged.update(group.logs)
    return times, merged


def _log_trace(
    read: tuple[np.ndarray, dict], certificate: Certificate, t: np.ndarray
) -> tuple[Trace, dict[str, np.ndarray], dict[str, np.ndarray], dict[str, np.ndarray],
           dict[str, np.ndarray], dict[str, np.ndarray]]:  # fmt: skip
    """The first n samples, at the times ``t`` (n,) s, of the log ``read`` (:func:`_merged_logs`)
    as a Trace (accelerations NaN: absent), tracking errors (n, 8), commands (n, 3), the
    certificate's V at the controller's variables (n,) and, for a flat-rate certificate (whose
    errors need the whole plant state), the body yaw rate |w_z| (n,), rad/s, and, for a
    sampled-data certificate, max_k c_k V_k (n,) (:func:`sample_time_ratio`)."""
    n = t.shape[0]
    times, logged = read
    if times.shape[0] < n or not np.allclose(times[:n], t, rtol=0.0, atol=1e-12):
        raise RuntimeError(f"logger sampled at {times[:5]}..., expected {t[:5]}...")
    names = tuple(logged)
    states = np.full((len(names), n, 9), np.nan)
    extra, errors, commands, lyapunov, yaw_rate, ratio = {}, {}, {}, {}, {}, {}
    rigid_body = MODES[certificate.mode].rigid_body
    for i, name in enumerate(names):
        logs = {port: values[:, :n].T for port, values in logged[name].items()}
        state8, reference = logs["state8"], logs["reference"]
        states[i, :, 0:6] = state8[:, 0:6]
        extra[f"{name}.phi"], extra[f"{name}.theta"] = state8[:, 6], state8[:, 7]
        if "rotor_speeds" in logs:
            for r in range(4):
                extra[f"{name}.w{r + 1}"] = logs["rotor_speeds"][:, r]
        if rigid_body:  # e1..e10 of the whole plant state
            variables = flat_rate_error(
                logs["state"], reference[:, 0:3], reference[:, 3:6], reference[:, 6:9],
                reference[:, 9:12], certificate.assumptions.g,
            )  # fmt: skip
            yaw_rate[name] = np.abs(body_rates(logs["state"])[:, 2])
        else:
            variables = controller_variables(
                certificate, state8, reference[:, 0:3], reference[:, 3:6], reference[:, 6:9],
                reference[:, 9:12],
            )  # fmt: skip
        errors[name] = variables[:, 0:8]
        lyapunov[name] = np.asarray(certificate.V(variables), dtype=float).reshape(n)
        at_samples = sample_time_ratio(certificate, variables)
        if at_samples is not None:
            ratio[name] = at_samples.reshape(n)
        commands[name] = logs["command"]
    trace = Trace(t=t, drone_names=names, states=states, extra=extra)
    return trace, errors, commands, lyapunov, yaw_rate, ratio
