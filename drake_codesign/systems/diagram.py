"""Diagram builders: one closed-loop UAV as a named subdiagram, and a fleet of them with loggers.

One UAV (``model="full"``)::

    reference -> flight_computer -> rotor_inputs (Demultiplexer of its held rows) -> plant
                       ^                                                              |
                       +--------------------------------------------------------------+
                                                     (state8 selector: exported output only)

The :class:`~drake_codesign.systems.flight_computer.FlightComputer` samples the tracking
controller, the attitude loop and the mixer in one update per sample. Wired as three
systems instead (``controller -> attitude_loop -> mixer``, tests/separate_layout.py, built
from this module's parts) the flight is the same bit for bit, with three Python callbacks
per sample instead of one; that wiring is kept as the test's reference only.

``model="ideal"`` closes the certificate's controller directly around the
paper's 8-state model (the model the certificate is a proof for), so the two
can be compared flight for flight.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import (
    Demultiplexer,
    MatrixGain,
    Multiplexer,
    TrajectorySource,
    VectorLogSink,
)
from pydrake.trajectories import PiecewisePolynomial

from drake_codesign.control.certificate import Certificate
from drake_codesign.control.modes import MODES
from drake_codesign.systems.flight_computer import HELD_ROWS, HELD_SIZE, FlightComputer
from drake_codesign.systems.parameters import (
    AttitudeLoopGains,
    ControlTiming,
    QuadrotorParameters,
)
from drake_codesign.systems.quadrotor import (
    FULL_TO_IDEAL,
    IdealQuadrotor8,
    QuadrotorPlant,
    ideal_derivatives,
    rigid_body_derivatives,
    rotor_wrench,
)
from drake_codesign.systems.reference import make_reference_source, on_sample_grid
from drake_codesign.systems.rigid_body import linear_acceleration, make_rigid_body_plant
from drake_codesign.systems.tracking_controller import TrackingController

MODELS = ("full", "ideal")
_CALM = (0.0, 0.0, 0.0)
RIGID_BODIES = ("drake", "python")
"""Full model's plant: Drake's C++ QuadrotorPlant with our wind and rotors
(:func:`~drake_codesign.systems.rigid_body.make_rigid_body_plant`, the default) or the
Python :class:`~drake_codesign.systems.quadrotor.QuadrotorPlant` (same ODE, slower)."""
LOGGED_PORTS = ("state", "state8", "reference", "command", "rotor_speeds")
"""Output ports of a UAV subdiagram that :func:`make_fleet_diagram` logs every log period (those
the UAV has): what the traces and the tracking errors need. A full-state UAV's ``state8`` is
read out of the state's rows (:class:`FleetLog`), not logged twice (nor selected by a system:
:func:`make_uav_closed_loop` with ``monitors=False``). Not the acceleration: the plant
computes it in Python from its dynamics, and logging it every 0.01 s made a 4-UAV flight
20 % slower (measured); the trace's accelerations are computed afterwards from the logged
state, rotor speeds (or command) and wind by the plant's own formula
(:func:`logged_acceleration`)."""


@dataclass(frozen=True)
class FlightStack:
    """Everything but the trajectory that defines a closed-loop UAV.

    Attributes:
        certificate: the tracking controller (and its input bounds).
        model: ``"full"`` (rigid body + attitude loop + mixer) or ``"ideal"`` (8-state model).
        parameters: vehicle constants of the plant.
        gains: attitude-loop gains (full model only).
        timing: sample periods of the controller and the attitude loop.
        rigid_body: full model only: the plant's implementation, one of :data:`RIGID_BODIES`.
        compiled_law: full model only: the flight computer samples the law with the compiled
            kernels (:mod:`~drake_codesign.systems.compiled_law`; the same floats as the Python
            law, faster per sample, after a fixed cost per process); False: the Python law.
    """

    certificate: Certificate
    model: str = "full"
    parameters: QuadrotorParameters = QuadrotorParameters()
    gains: AttitudeLoopGains = AttitudeLoopGains()
    timing: ControlTiming = ControlTiming()
    rigid_body: str = "drake"
    compiled_law: bool = True


def _selection_matrix() -> np.ndarray:
    """(8, 12) matrix picking [p, v, phi, theta] out of the full plant state."""
    selection = np.zeros((8, 12))
    selection[np.arange(8), FULL_TO_IDEAL] = 1.0
    return selection


def make_uav_closed_loop(
    name: str,
    trajectory: PiecewisePolynomial,
    stack: FlightStack,
    wind: bool = True,
    monitors: bool = True,
) -> Diagram:
    """The closed loop of one UAV tracking the position ``trajectory`` (3x1), named ``name``.

    Subsystems: ``reference``, ``plant``, and ``controller`` (ideal model) or
    ``state8`` + ``flight_computer`` (full).
    Exported input: ``wind`` (3,) m/s^2, optional; except for the full model's default
    ``rigid_body="drake"`` plant, whose wind must be connected, and which has no wind input
    when ``wind`` is False (a calm flight: the plant then integrates no wind drift, see
    :func:`~drake_codesign.systems.rigid_body.make_rigid_body_plant`).
    Exported outputs: ``state8`` (8,), ``acceleration`` (3,), ``reference`` (12,), ``command``
    (3,), ``saturation_events`` (1,), and for the full model ``state`` (12,), ``rotor_speeds``
    (4,), ``clamp_events`` (1,) and ``held``
    (:data:`~drake_codesign.systems.flight_computer.HELD_SIZE`,), the flight computer's command,
    rotor speeds, rotor inputs and counters stacked
    (:data:`~drake_codesign.systems.flight_computer.HELD_ROWS`; on Drake's plant a
    ``rotor_inputs`` Demultiplexer of its rows drives the plant),
    which the fleet's log reads.

    ``monitors=False`` (a simulation's fleet, :func:`make_fleet_diagram`): the full model
    without the systems that only feed outputs nothing in the loop reads, the ``state8``
    selector and Drake's plant's accelerometer, hence without the ``state8`` and
    ``acceleration`` outputs; the log reads state8 out of the state's rows and the trace's
    accelerations are computed from the log (:func:`logged_acceleration`).
    Each leaf system costs Drake's simulator bookkeeping at every step even when nothing
    evaluates it: the two cost about a tenth of a step (measured, 4 UAVs calm).
    """
    if stack.model not in MODELS:
        raise ValueError(f"model must be one of {MODELS}, got {stack.model!r}")
    if MODES[stack.certificate.mode].rigid_body and stack.model != "full":
        raise ValueError("a flat-rate certificate flies the full model")
    builder, trajectory, reference = start_closed_loop(trajectory, stack)
    if stack.model == "ideal":
        plant = builder.AddNamedSystem("plant", IdealQuadrotor8(stack.parameters))
        controller = add_tracking_controller(builder, stack, reference)
        builder.Connect(plant.GetOutputPort("state"), controller.GetInputPort("state8"))
        builder.Connect(controller.GetOutputPort("command"), plant.GetInputPort("u"))
        builder.ExportOutput(plant.GetOutputPort("state"), "state8")
        return finish_closed_loop(builder, name, plant, reference, controller)
    # The flight computer holds Drake's rotor inputs (its plant squares nothing).
    rotor_inputs = stack.rigid_body == "drake"
    plant = add_full_plant(builder, stack, wind, rotor_inputs, monitors)
    if monitors:
        add_state8_selector(builder, plant)
    controller = builder.AddNamedSystem(
        "flight_computer",
        FlightComputer(
            stack.certificate, stack.parameters, stack.gains, stack.timing, stack.compiled_law
        ),
    )
    builder.Connect(reference.get_output_port(), controller.GetInputPort("reference"))
    builder.Connect(plant.GetOutputPort("state"), controller.GetInputPort("plant_state"))
    if MODES[stack.certificate.mode].needs_snap:  # its law needs the planned snap
        snap = builder.AddNamedSystem("snap", TrajectorySource(trajectory.derivative(4)))
        builder.Connect(snap.get_output_port(), controller.GetInputPort("snap"))
    if rotor_inputs:  # Drake's input: the held values' rotor-input rows, selected in C++
        inputs = builder.AddNamedSystem("rotor_inputs", _held_rows_demultiplexer())
        builder.Connect(controller.GetOutputPort("held"), inputs.get_input_port())
        connect_rotors(
            builder, controller, plant, "rotor_inputs", inputs.get_output_port(_ROTOR_INPUTS)
        )
    else:
        connect_rotors(builder, controller, plant, "rotor_speeds")
    builder.ExportOutput(controller.GetOutputPort("held"), "held")
    return finish_closed_loop(builder, name, plant, reference, controller)


def start_closed_loop(
    trajectory: PiecewisePolynomial, stack: FlightStack
) -> tuple[DiagramBuilder, PiecewisePolynomial, TrajectorySource]:
    """A builder with the ``reference`` source of ``trajectory`` (3x1) put on the flight
    computer's sample grid, and that trajectory: the first part of every UAV closed loop."""
    # Breaks on the flight computer's sample instants exactly: a sample at a break reads the
    # new segment (the sampled-data certificates assume snap jumps only at samples).
    trajectory = on_sample_grid(trajectory, stack.timing.attitude_period)
    builder = DiagramBuilder()
    reference = builder.AddNamedSystem("reference", make_reference_source(trajectory))
    return builder, trajectory, reference


def add_full_plant(
    builder: DiagramBuilder, stack: FlightStack, wind: bool, rotor_inputs: bool, monitors: bool
):
    """The full model's ``plant`` (:data:`RIGID_BODIES`), its ``state`` output exported.

    Args:
        wind: the plant has a wind input (Drake's plant; the Python one always has one).
        rotor_inputs: Drake's plant takes the squared rotor speeds (``rotor_inputs``) instead
            of the speeds.
        monitors: Drake's plant has its accelerometer (the ``acceleration`` output).
    """
    plant = builder.AddNamedSystem(
        "plant",
        make_rigid_body_plant(
            stack.parameters, wind, rotor_inputs=rotor_inputs, accelerometer=monitors
        )
        if stack.rigid_body == "drake"
        else QuadrotorPlant(stack.parameters),
    )
    builder.ExportOutput(plant.GetOutputPort("state"), "state")
    return plant


def add_state8_selector(builder: DiagramBuilder, plant) -> MatrixGain:
    """The ``state8`` selector of the full plant's state, its output exported as ``state8``."""
    selector = builder.AddNamedSystem("state8", MatrixGain(_selection_matrix()))
    builder.Connect(plant.GetOutputPort("state"), selector.get_input_port())
    builder.ExportOutput(selector.get_output_port(), "state8")
    return selector


def connect_rotors(builder: DiagramBuilder, rotors, plant, drive: str, source=None) -> None:
    """``rotors``' ``drive`` output (rotor speeds or their squares), or the output port
    ``source`` when given, into the plant's ``drive`` input; ``rotors``' ``rotor_speeds`` and
    ``clamp_events`` exported."""
    builder.Connect(source or rotors.GetOutputPort(drive), plant.GetInputPort(drive))
    builder.ExportOutput(rotors.GetOutputPort("rotor_speeds"), "rotor_speeds")
    builder.ExportOutput(rotors.GetOutputPort("clamp_events"), "clamp_events")


_ROTOR_INPUTS = 1
"""Output of :func:`_held_rows_demultiplexer` that holds the rotor inputs."""


def _held_rows_demultiplexer() -> Demultiplexer:
    """Splits the flight computer's ``held`` (:data:`~drake_codesign.systems.flight_computer.
    HELD_SIZE`,) into the rows before the rotor inputs, the rotor inputs (4,) (output
    :data:`_ROTOR_INPUTS`) and the rows after them: a C++ selection of Drake's plant input,
    evaluated once per held value (a Python output port would be a callback per step)."""
    rows = HELD_ROWS["rotor_inputs"]
    return Demultiplexer([rows.start, rows.stop - rows.start, HELD_SIZE - rows.stop])


def add_tracking_controller(
    builder: DiagramBuilder, stack: FlightStack, reference
) -> TrackingController:
    """Adds the ``controller`` (TrackingController) fed by ``reference``; state8 left open."""
    controller = builder.AddNamedSystem(
        "controller", TrackingController(stack.certificate, stack.timing.tracking_period)
    )
    builder.Connect(reference.get_output_port(), controller.GetInputPort("reference"))
    return controller


def finish_closed_loop(builder: DiagramBuilder, name: str, plant, reference, controller) -> Diagram:
    """Exports the outputs every UAV closed loop has (wind input where the plant has one,
    ``acceleration`` where it has it, ``reference``, the controller's ``command`` and
    ``saturation_events``) and builds the Diagram named ``name``."""
    if plant.HasInputPort("wind"):
        builder.ExportInput(plant.GetInputPort("wind"), "wind")
    if plant.HasOutputPort("acceleration"):
        builder.ExportOutput(plant.GetOutputPort("acceleration"), "acceleration")
    builder.ExportOutput(reference.get_output_port(), "reference")
    builder.ExportOutput(controller.GetOutputPort("command"), "command")
    builder.ExportOutput(controller.GetOutputPort("saturation_events"), "saturation_events")
    diagram = builder.Build()
    diagram.set_name(name)
    return diagram


@dataclass(frozen=True)
class FleetLog:
    """One VectorLogSink for the whole fleet: every UAV's logged ports, stacked by a
    Multiplexer (each leaf system costs the simulator a little at every step, so one
    logger is cheaper than one per UAV and port).

    Attributes:
        logger: the VectorLogSink.
        rows: UAV name -> logged port name -> the logger's rows holding that port (a slice,
            or for ``state8`` of a full-state UAV the state's rows it selects).
    """

    logger: VectorLogSink
    rows: dict[str, dict[str, slice | np.ndarray]]

    def read(self, context) -> tuple[np.ndarray, dict[str, dict[str, np.ndarray]]]:
        """The samples logged so far in the root ``context``.

        Returns:
            sample times (n,) s, and UAV name -> port name -> values (port size, n).
        """
        record = self.logger.FindLog(context)
        data = record.data()
        values = {
            name: {port: data[rows] for port, rows in ports.items()}
            for name, ports in self.rows.items()
        }
        return record.sample_times(), values


@dataclass(frozen=True)
class Fleet:
    """A built fleet diagram and the handles a simulation needs.

    Attributes:
        diagram: the whole Diagram; its subsystems are named after the UAVs.
        uavs: UAV name -> its closed-loop subdiagram.
        log: the log of :data:`LOGGED_PORTS` every log period.
    """

    diagram: Diagram
    uavs: dict[str, Diagram]
    log: FleetLog

    def logs(self, context) -> tuple[np.ndarray, dict[str, dict[str, np.ndarray]]]:
        """The log so far (:meth:`FleetLog.read`)."""
        return self.log.read(context)


def _add_log(builder: DiagramBuilder, uavs: Mapping[str, Diagram], period: float) -> FleetLog:
    """A :class:`FleetLog` named ``log`` of the :data:`LOGGED_PORTS` each UAV has, every
    ``period`` s."""
    rows, logged = {}, []
    for uav_name, uav in uavs.items():
        rows[uav_name] = {}
        if uav.HasOutputPort("held"):  # command and rotor speeds: rows of the held values
            start = sum(output.size() for output in logged)
            logged.append(uav.GetOutputPort("held"))
            for port in ("command", "rotor_speeds"):
                held = HELD_ROWS[port]
                rows[uav_name][port] = slice(start + held.start, start + held.stop)
        for port in LOGGED_PORTS:
            if port in rows[uav_name]:
                continue
            if port == "state8" and "state" in rows[uav_name]:
                rows[uav_name][port] = rows[uav_name]["state"].start + np.array(FULL_TO_IDEAL)
                continue
            if not uav.HasOutputPort(port):
                continue
            start = sum(output.size() for output in logged)
            logged.append(uav.GetOutputPort(port))
            rows[uav_name][port] = slice(start, start + logged[-1].size())
    stack_ports = builder.AddNamedSystem("log_stack", Multiplexer([p.size() for p in logged]))
    for i, output in enumerate(logged):
        builder.Connect(output, stack_ports.get_input_port(i))
    logger = builder.AddNamedSystem(
        "log", VectorLogSink(stack_ports.get_output_port().size(), period)
    )
    builder.Connect(stack_ports.get_output_port(), logger.get_input_port())
    return FleetLog(logger=logger, rows=rows)


def make_fleet_diagram(
    trajectories: Mapping[str, PiecewisePolynomial],
    stack: FlightStack,
    period: float,
    winds: Mapping[str, PiecewisePolynomial] | None = None,
) -> Fleet:
    """One closed loop per UAV (without monitors, :func:`make_uav_closed_loop`), their
    :data:`LOGGED_PORTS` logged every ``period`` s.

    Args:
        trajectories: UAV name -> planned position (3x1 PiecewisePolynomial), in order.
        stack: the flight stack every UAV uses.
        period: period of the log, s (:func:`drake_codesign.sim.log_period`: the control
            period, so that the errors are checked wherever the digital loops update; the
            trace is every stride-th sample of it, on the same instants exactly: Drake's
            periodic times k * period of two periods, e.g. 3 * 0.05 and 15 * 0.01, can
            differ by a rounding step).
        winds: UAV name -> wind acceleration (3x1, m/s^2) over time; missing: no wind.
    """
    builder = DiagramBuilder()
    uavs = {}
    for name, trajectory in trajectories.items():
        windy = winds is not None and name in winds
        uav = builder.AddNamedSystem(
            name, make_uav_closed_loop(name, trajectory, stack, windy, monitors=False)
        )
        uavs[name] = uav
        if windy:
            wind = builder.AddNamedSystem(f"{name}_wind", TrajectorySource(winds[name]))
            builder.Connect(wind.get_output_port(), uav.GetInputPort("wind"))
    log = _add_log(builder, uavs, period)
    diagram = builder.Build()
    diagram.set_name("fleet")
    return Fleet(diagram=diagram, uavs=uavs, log=log)


def logged_acceleration(
    stack: FlightStack, logged: Mapping[str, np.ndarray], wind: np.ndarray | None
) -> np.ndarray:
    """(3, n) world-frame dv/dt, m/s^2, at n logged samples of one UAV: the plant's own
    ``acceleration`` output at those states, computed by the same function on the same floats.

    Args:
        stack: the UAV's flight stack (which plant flew).
        logged: port name -> values (port size, n) of the UAV's log (:meth:`FleetLog.read`):
            ``state`` and ``rotor_speeds`` (full model) or ``state8`` and ``command`` (ideal).
        wind: (3, n) the wind input at the samples, m/s^2; None: calm.
    """
    parameters = stack.parameters
    if stack.model == "ideal":
        states, inputs = logged["state8"].T.tolist(), logged["command"].T.tolist()
    else:
        states, inputs = logged["state"].T.tolist(), logged["rotor_speeds"].T.tolist()
    winds = [_CALM] * len(states) if wind is None else wind.T.tolist()
    acceleration = []
    for state, drive, w in zip(states, inputs, winds, strict=True):
        if stack.model == "ideal":
            derivatives = ideal_derivatives(state, drive, w, parameters, math.sin, math.cos)
            acceleration.append(derivatives[3:6])
        elif stack.rigid_body == "drake":
            thrust = rotor_wrench(drive, parameters)[0]
            acceleration.append(linear_acceleration(state, thrust, w, parameters))
        else:
            thrust, *torques = rotor_wrench(drive, parameters)
            derivatives = rigid_body_derivatives(
                state, thrust, torques, w, parameters, math.sin, math.cos
            )
            acceleration.append(derivatives[6:9])
    return np.array(acceleration, dtype=float).reshape(-1, 3).T
