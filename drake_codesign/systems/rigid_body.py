"""The full plant for simulation: Drake's C++ ``QuadrotorPlant`` with our wind, gravity and rotors.

:class:`~drake_codesign.systems.quadrotor.QuadrotorPlant` (Python, any scalar type)
is the model; in a simulation its derivative is evaluated at every integrator
stage of every UAV, and a Python callback there costs about twenty times Drake's
own C++ ``QuadrotorPlant`` (pydrake.examples), which integrates the same rigid
body in the same 12-element ZYX state (tests/test_systems_quadrotor.py compares
the two state for state). What that C++ plant lacks is added around it with
Drake blocks, so that the subdiagram :func:`make_rigid_body_plant` has the ports
and the ODE of the Python plant::

    rotor_speeds -> rotor_inputs (w_i^2, Drake's rotor order) -> rigid_body --+
    wind ---------> wind_drift (double integrator of the wind) ------------> state (sum)
    state, rotor inputs, wind -> accelerometer -> acceleration

(the FlightComputer holds the rotor inputs with the rotor speeds, and its plant takes them
directly: ``rotor_inputs=True``).

Wind is an acceleration added to dv/dt and nothing else depends on it, so the
flown state is the sum of the rigid body flown without wind and the wind's
double integral (superposition; a Runge-Kutta step is linear in the derivative,
so the sum is also what the integrator computes for the whole ODE, up to
rounding). Drake's plant hard-codes g = 9.81 m/s^2; the difference to
``parameters.g`` enters the wind drift as a constant acceleration. A calm plant
(``wind=False``, Drake's g) has neither the wind input nor the drift.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.examples import QuadrotorPlant as DrakeQuadrotorPlant
from pydrake.systems.framework import BasicVector, Diagram, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import Adder, AffineSystem, ConstantVectorSource

from drake_codesign.systems.parameters import QuadrotorParameters

_CALM = (0.0, 0.0, 0.0)

DRAKE_ROTOR_ORDER = (1, 2, 3, 0)
"""Drake's rotors 0..3 are our rotors 2, 3, 4, 1 (0-based indices into our rotor_speeds)."""


def drake_rotor_inputs(rotor_speeds) -> list[float]:
    """Drake's QuadrotorPlant input (4,) rad^2/s^2 for our rotor speeds w (4,) rad/s: the squared
    speeds w_i * w_i in Drake's rotor order (:data:`DRAKE_ROTOR_ORDER`, written out: a
    comprehension costs a Python call more, at every step of every UAV)."""
    w1, w2, w3, w4 = rotor_speeds
    return [w2 * w2, w3 * w3, w4 * w4, w1 * w1]


def rotor_inputs_thrust(rotor_inputs, parameters: QuadrotorParameters) -> float:
    """Total thrust f_t, N, of Drake's rotor inputs (4,) (:func:`drake_rotor_inputs`): the
    thrust of :func:`~drake_codesign.systems.quadrotor.rotor_wrench`, the same sum in the same
    order (our rotors 1..4), so the same float."""
    u = rotor_inputs
    return parameters.thrust_coefficient * (u[3] + u[0] + u[1] + u[2])


def linear_acceleration(state, thrust, wind, parameters: QuadrotorParameters) -> list[float]:
    """dv/dt (3,) m/s^2 of :func:`rigid_body_derivatives` alone (floats): (f_t/m) R e_z - g e_z +
    wind, for a QuadrotorState ``state`` (12,), thrust f_t N and ``wind`` (3,) m/s^2."""
    phi, theta, psi = state[3], state[4], state[5]
    c_phi, s_phi = math.cos(phi), math.sin(phi)
    c_psi, s_psi = math.cos(psi), math.sin(psi)
    s_theta = math.sin(theta)
    a = thrust / parameters.mass
    return [
        a * (c_psi * s_theta * c_phi + s_psi * s_phi) + wind[0],
        a * (s_psi * s_theta * c_phi - c_psi * s_phi) + wind[1],
        a * math.cos(theta) * c_phi - parameters.g + wind[2],
    ]


class Accelerometer(LeafSystem):
    """World-frame linear acceleration dv/dt (3,) m/s^2 of the full plant: the Python plant's
    ``acceleration`` output (:func:`linear_acceleration`).

    Input ports: state (12,), rotor_inputs (4,) (Drake's, :func:`drake_rotor_inputs`), wind
    (3,) m/s^2 (unconnected: none).
    Output port: acceleration (3,). Evaluated only where something reads it (a simulation
    computes the trace's accelerations after the flight with the same function:
    :func:`~drake_codesign.systems.diagram.logged_acceleration`).
    """

    def __init__(self, parameters: QuadrotorParameters):
        super().__init__()
        self._parameters = parameters
        self._state_port = self.DeclareVectorInputPort("state", 12)
        self._rotor_port = self.DeclareVectorInputPort("rotor_inputs", 4)
        self._wind_port = self.DeclareVectorInputPort("wind", 3)
        self.DeclareVectorOutputPort("acceleration", 3, self._calc)

    def _calc(self, context, output: BasicVector) -> None:
        thrust = rotor_inputs_thrust(self._rotor_port.Eval(context).tolist(), self._parameters)
        state = self._state_port.Eval(context).tolist()
        wind = _CALM
        if self._wind_port.HasValue(context):
            wind = self._wind_port.Eval(context).tolist()
        output.SetFromVector(linear_acceleration(state, thrust, wind, self._parameters))


class RotorInputs(LeafSystem):
    """Rotor speeds (4,) rad/s -> Drake's QuadrotorPlant input (:func:`drake_rotor_inputs`).

    The output depends on the input alone (declared so: it is computed once per held rotor
    command, not at every integrator stage).
    """

    def __init__(self):
        super().__init__()
        rotor_port = self.DeclareVectorInputPort("rotor_speeds", 4)
        self._rotor_port = rotor_port
        self.DeclareVectorOutputPort(
            "squared_speeds", 4, self._calc,
            prerequisites_of_calc={self.input_port_ticket(rotor_port.get_index())},
        )  # fmt: skip

    def _calc(self, context, output: BasicVector) -> None:
        output.SetFromVector(drake_rotor_inputs(self._rotor_port.Eval(context).tolist()))


def _wind_drift(parameters: QuadrotorParameters, drake_g: float) -> AffineSystem:
    """State [p_w, v_w] (6,): p_w' = v_w, v_w' = wind + (drake_g - g) e_z; output (12,): the
    drift as a QuadrotorState offset (position and velocity rows, zero attitude)."""
    A = np.zeros((6, 6))
    A[0:3, 3:6] = np.eye(3)
    B = np.zeros((6, 3))
    B[3:6, :] = np.eye(3)
    f0 = np.array([0.0, 0.0, 0.0, 0.0, 0.0, drake_g - parameters.g])
    C = np.zeros((12, 6))
    C[0:3, 0:3] = np.eye(3)
    C[6:9, 3:6] = np.eye(3)
    return AffineSystem(A=A, B=B, f0=f0, C=C, D=np.zeros((12, 3)), y0=np.zeros(12))


def make_rigid_body_plant(
    parameters: QuadrotorParameters,
    wind: bool = True,
    rotor_inputs: bool = False,
    accelerometer: bool = True,
) -> Diagram:
    """The full plant as a Diagram on Drake's C++ QuadrotorPlant, with the Python plant's ports.

    Input ports: rotor_speeds (4,) rad/s (our rotor numbering), or with ``rotor_inputs``
    Drake's input itself, rotor_inputs (4,) (:func:`drake_rotor_inputs`: a flight computer
    that holds them saves the squaring system and its Python callback per step); with
    ``wind``, wind (3,) m/s^2, which must then be connected (zeros for none). Output ports:
    state (12,) QuadrotorState, and with ``accelerometer`` acceleration (3,). Continuous
    state: the rigid body's (12,) first (:func:`set_rigid_body_state`), then, with ``wind``
    or a g other than Drake's, the wind drift's (6,), zero at the start (without them the
    plant has no drift: every state integrated costs the integrator a little).
    """
    builder = DiagramBuilder()
    inertia = np.diag([parameters.Ix, parameters.Iy, parameters.Iz])
    rigid_body = builder.AddNamedSystem(
        "rigid_body",
        DrakeQuadrotorPlant(
            parameters.mass, parameters.arm_length, inertia, parameters.thrust_coefficient,
            parameters.drag_coefficient,
        ),
    )  # fmt: skip
    if rotor_inputs:
        builder.ExportInput(rigid_body.get_input_port(), "rotor_inputs")
    else:
        rotors = builder.AddNamedSystem("rotor_inputs", RotorInputs())
        builder.Connect(rotors.get_output_port(), rigid_body.get_input_port())
        builder.ExportInput(rotors.get_input_port(), "rotor_speeds")
    state = rigid_body.get_output_port()
    if wind or parameters.g != rigid_body.g():
        drift = builder.AddNamedSystem("wind_drift", _wind_drift(parameters, rigid_body.g()))
        total = builder.AddNamedSystem("state", Adder(2, 12))
        builder.Connect(state, total.get_input_port(0))
        builder.Connect(drift.get_output_port(), total.get_input_port(1))
        state = total.get_output_port()
        if wind:
            builder.ExportInput(drift.get_input_port(), "wind")
        else:
            calm = builder.AddNamedSystem("calm", ConstantVectorSource(np.zeros(3)))
            builder.Connect(calm.get_output_port(), drift.get_input_port())
    builder.ExportOutput(state, "state")
    if accelerometer:
        sensor = builder.AddNamedSystem("accelerometer", Accelerometer(parameters))
        builder.Connect(state, sensor.GetInputPort("state"))
        if rotor_inputs:
            builder.ConnectInput("rotor_inputs", sensor.GetInputPort("rotor_inputs"))
        else:
            builder.Connect(rotors.get_output_port(), sensor.GetInputPort("rotor_inputs"))
        if wind:
            builder.ConnectInput("wind", sensor.GetInputPort("wind"))
        builder.ExportOutput(sensor.GetOutputPort("acceleration"), "acceleration")
    diagram = builder.Build()
    diagram.set_name("plant")
    return diagram


def set_rigid_body_state(plant: Diagram, root_context, state) -> None:
    """Sets the plant of :func:`make_rigid_body_plant` to ``state`` (12,) with no wind drift."""
    rigid_body = plant.GetSubsystemByName("rigid_body").GetMyMutableContextFromRoot(root_context)
    rigid_body.SetContinuousState(np.asarray(state, dtype=float))
    if plant.HasSubsystemNamed("wind_drift"):
        drift = plant.GetSubsystemByName("wind_drift").GetMyMutableContextFromRoot(root_context)
        drift.SetContinuousState(np.zeros(6))
