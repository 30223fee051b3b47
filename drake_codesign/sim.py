"""Closed-loop simulation of a fleet: plan + certificate -> flown trace, tracking errors, counters.

:func:`simulate` builds the fleet Diagram (one closed loop per UAV, see
:mod:`drake_codesign.systems.diagram`), flies it from the mission's start
states, and turns the logs into a :class:`~drake_codesign.trace.Trace`
(positions, velocities, accelerations; extra columns ``<drone>.phi``,
``<drone>.theta`` and, for the full model, rotor speeds ``<drone>.w1..w4``).

Integration: the flight stack is digital (sample-and-hold), so between two
inner-loop samples the plant is a smooth ODE with constant rotor speeds; it is
integrated with fixed-step second-order Runge-Kutta, one step per inner-loop
period (chosen by measurement: flown positions agree with error-controlled RK3
at 10x finer maximum steps to well below a millimetre, see
tests/test_sim_accuracy.py, at about half RK3's cost).
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np
from pydrake.systems.analysis import ResetIntegratorFromFlags, Simulator
from pydrake.trajectories import PiecewisePolynomial

from drake_codesign.control.certificate import Certificate
from drake_codesign.control.error_coordinates import controller_variables
from drake_codesign.errors import InputError
from drake_codesign.systems.diagram import Fleet, FlightStack, make_fleet_diagram
from drake_codesign.systems.parameters import (
    AttitudeLoopGains,
    ControlTiming,
    QuadrotorParameters,
)
from drake_codesign.systems.quadrotor import IdealState, QuadrotorState
from drake_codesign.systems.reference import check_position_trajectory
from drake_codesign.trace import Trace

log = logging.getLogger(__name__)

MAX_TILT = 1.5
"""|roll| or |pitch| above this (rad) counts as a lost UAV (the ZYX angles are singular at pi/2)."""

_PARAMETER_TOLERANCE = 1e-9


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
    knot_period: float = 1.0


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
        trace: flown states at the sample times (see the module docstring for columns).
        tracking_error: drone -> (n, 8) tracking error e at trace.t, in the certificate's
            error coordinates (the ones its deltas bound): [p - p_ref, v - v_ref, phi, theta]
            in paper mode; the attitude relative to the reference attitude in improved mode
            (:mod:`drake_codesign.control.error_coordinates`).
        commands: drone -> (n, 3) clipped [f_t, u_x, u_y] held at trace.t.
        saturation_events: drone -> controller samples with an input clipped.
        mixer_clamps: drone -> inner-loop samples with a rotor speed clamped (0: ideal model).
        wall_time_s: wall time of the integration, s.
        model: ``"full"`` or ``"ideal"``.
        wind: the wind settings flown.
    """

    trace: Trace
    tracking_error: dict[str, np.ndarray]
    commands: dict[str, np.ndarray]
    saturation_events: dict[str, int]
    mixer_clamps: dict[str, int]
    wall_time_s: float
    model: str
    wind: WindSettings = field(default_factory=WindSettings)

    def max_tracking_error(self) -> dict[str, dict[str, float]]:
        """drone -> max inf-norm of the position, velocity and attitude errors (m, m/s, rad).

        Over the logged samples (``trace.t``), not between them.
        """
        groups = {"position": slice(0, 3), "velocity": slice(3, 6), "attitude": slice(6, 8)}
        return {
            name: {group: float(np.max(np.abs(error[:, s]))) for group, s in groups.items()}
            for name, error in self.tracking_error.items()
        }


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
    layout: str = "fused",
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
        layout: full model: ``"fused"`` (one FlightComputer system) or ``"separate"``
            (controller, attitude loop and mixer as three systems); the same flight
            (:mod:`drake_codesign.systems.diagram`).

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
    stack = FlightStack(
        certificate, model, parameters, gains or AttitudeLoopGains(), timing, layout=layout
    )
    fleet = make_fleet_diagram({n: trajectories[n] for n in names}, stack, sample_period, winds)
    simulator = Simulator(fleet.diagram)
    ResetIntegratorFromFlags(simulator, integrator, max_step or timing.attitude_period)
    _set_initial_states(fleet, mission, simulator.get_mutable_context())
    started = time.perf_counter()
    simulator.Initialize()
    n_samples = int(round(duration / sample_period)) + 1
    chunk = max(1, int(round(1.0 / sample_period)))  # check for divergence every ~1 s
    for k in range(chunk, n_samples - 1 + chunk, chunk):
        t = min(k, n_samples - 1) * sample_period
        simulator.AdvanceTo(t)
        _check_divergence(fleet, simulator.get_context())
        if progress is not None:
            progress(t, duration)
    wall_time = time.perf_counter() - started
    log.info("simulated %d UAVs for %.1f s in %.2f s", len(names), duration, wall_time)
    return _result(fleet, simulator.get_context(), certificate, n_samples, sample_period, model,
                   wall_time, wind_settings)  # fmt: skip


def _set_initial_states(fleet: Fleet, mission, context) -> None:
    """Each plant starts at its drone's start position and velocity, level, at rest in rotation."""
    for drone in mission.drones:
        plant = fleet.uavs[drone.name].GetSubsystemByName("plant")
        layout = QuadrotorState if plant.num_continuous_states() == 12 else IdealState
        state = layout.Zero()
        state.x, state.y, state.z = drone.start
        state.vx, state.vy, state.vz = drone.velocity
        plant.GetMyMutableContextFromRoot(context).SetContinuousState(state[:])


def _check_divergence(fleet: Fleet, context) -> None:
    """Raises SimulationDiverged at the first logged sample with a non-finite or flipped state."""
    times, logs = fleet.logs(context)
    for name, logged in logs.items():
        states = logged["state8"]
        finite = np.all(np.isfinite(states), axis=0)
        upright = np.all(np.abs(np.nan_to_num(states[6:8], nan=np.inf)) < MAX_TILT, axis=0)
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
    fleet: Fleet, context, certificate: Certificate, n_samples: int, sample_period: float,
    model: str, wall_time: float, wind: WindSettings,
) -> SimulationResult:  # fmt: skip
    """Turns the logs into a SimulationResult (first ``n_samples`` logged samples)."""
    names = tuple(fleet.uavs)
    t = sample_period * np.arange(n_samples)
    times, logged = fleet.logs(context)
    if times.shape[0] < n_samples or not np.allclose(times[:n_samples], t, atol=1e-9):
        raise RuntimeError(f"logger sampled at {times[:5]}..., expected {t[:5]}...")
    states = np.zeros((len(names), n_samples, 9))
    extra, errors, commands, saturations, clamps = {}, {}, {}, {}, {}
    for i, name in enumerate(names):
        logs = {port: values[:, :n_samples].T for port, values in logged[name].items()}
        state8, reference = logs["state8"], logs["reference"]
        states[i, :, 0:6] = state8[:, 0:6]
        states[i, :, 6:9] = logs["acceleration"]
        extra[f"{name}.phi"], extra[f"{name}.theta"] = state8[:, 6], state8[:, 7]
        if "rotor_speeds" in logs:
            for r in range(4):
                extra[f"{name}.w{r + 1}"] = logs["rotor_speeds"][:, r]
        error = controller_variables(
            certificate, state8, reference[:, 0:3], reference[:, 3:6], reference[:, 6:9],
            reference[:, 9:12],
        )[:, 0:8]  # fmt: skip
        errors[name], commands[name] = error, logs["command"]
        uav_context = fleet.uavs[name].GetMyContextFromRoot(context)
        saturations[name] = int(
            fleet.uavs[name].GetOutputPort("saturation_events").Eval(uav_context)[0]
        )
        clamps[name] = (
            int(fleet.uavs[name].GetOutputPort("clamp_events").Eval(uav_context)[0])
            if fleet.uavs[name].HasOutputPort("clamp_events")
            else 0
        )
    return SimulationResult(
        trace=Trace(t=t, drone_names=names, states=states, extra=extra),
        tracking_error=errors,
        commands=commands,
        saturation_events=saturations,
        mixer_clamps=clamps,
        wall_time_s=wall_time,
        model=model,
        wind=wind,
    )
