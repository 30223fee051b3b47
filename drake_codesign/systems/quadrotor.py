"""The quadrotor plants: the full rigid body driven by rotor speeds, and the paper's 8-state model.

World frame z-up, body frame x forward, z up through the rotor axes; attitude
as ZYX Euler angles (roll phi about x, pitch theta about y, yaw psi about z:
R = Rz(psi) Ry(theta) Rx(phi)), the convention of Drake's own
``QuadrotorPlant``, whose 12-element state layout :data:`QuadrotorState`
repeats, so both can be compared state for state.

The paper (Sec. III-B) writes the 8-state model z-down; here it is the same
physics z-up (DESIGN.md): dv = (f_t/m) [c_phi s_theta, -s_phi, c_phi c_theta]
- [0, 0, g] + wind.

Both systems are ``TemplateSystem`` s, so Drake can convert them to AutoDiffXd
(linearization, LQR) and symbolic Expression (symbolic derivatives).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from pydrake.common.containers import namedview
from pydrake.math import cos as pydrake_cos
from pydrake.math import sin as pydrake_sin
from pydrake.systems.framework import LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from drake_codesign.systems.parameters import QuadrotorParameters

QuadrotorState = namedview(
    "QuadrotorState",
    ["x", "y", "z", "phi", "theta", "psi", "vx", "vy", "vz", "phi_dot", "theta_dot", "psi_dot"],
)
"""Full plant state (12,): position m, Euler angles rad, velocity m/s, Euler-angle rates rad/s."""

IdealState = namedview("IdealState", ["x", "y", "z", "vx", "vy", "vz", "phi", "theta"])
"""Paper 8-state (8,): position m, velocity m/s, roll and pitch rad (yaw held at zero)."""

FULL_TO_IDEAL = (0, 1, 2, 6, 7, 8, 3, 4)
"""Indices of the 8-state [p, v, phi, theta] inside :data:`QuadrotorState`."""


class Trigonometry(NamedTuple):
    """Sine and cosine of one attitude, computed once (any scalar type).

    Attributes: c_phi, s_phi, c_theta, s_theta, c_psi, s_psi.
    """

    c_phi: object
    s_phi: object
    c_theta: object
    s_theta: object
    c_psi: object
    s_psi: object

    @staticmethod
    def of(phi, theta, psi=0.0, sin=pydrake_sin, cos=pydrake_cos) -> Trigonometry:
        """Pass ``math.sin``/``math.cos`` for floats (fast), pydrake's for any scalar type."""
        return Trigonometry(cos(phi), sin(phi), cos(theta), sin(theta), cos(psi), sin(psi))


def rotor_wrench(rotor_speeds, parameters: QuadrotorParameters):
    """Total thrust f_t (N) and body torques T_x, T_y, T_z (N m) of rotor speeds w (4,) rad/s.

    The paper's rotor equations (Sec. III-E): f_t = b sum w_i^2,
    T_x = b l (w3^2 - w1^2), T_y = b l (w4^2 - w2^2), T_z = d (w4^2 + w2^2 - w3^2 - w1^2).
    """
    b, l, d = parameters.thrust_coefficient, parameters.arm_length, parameters.drag_coefficient
    w1, w2, w3, w4 = rotor_speeds
    w1, w2, w3, w4 = w1 * w1, w2 * w2, w3 * w3, w4 * w4
    return (
        b * (w1 + w2 + w3 + w4),
        b * l * (w3 - w1),
        b * l * (w4 - w2),
        d * (w4 + w2 - w3 - w1),
    )


def body_rates(trig: Trigonometry, phi_dot, theta_dot, psi_dot):
    """Body angular velocity (3,) rad/s from ZYX Euler-angle rates: w_B = E(phi, theta) rpy_dot."""
    return (
        phi_dot - trig.s_theta * psi_dot,
        trig.c_phi * theta_dot + trig.s_phi * trig.c_theta * psi_dot,
        -trig.s_phi * theta_dot + trig.c_phi * trig.c_theta * psi_dot,
    )


def euler_rate_bias(trig: Trigonometry, phi_dot, theta_dot, psi_dot):
    """The velocity-product part of dw_B/dt: dw_B/dt = E rpy_ddot + bias, shape (3,)."""
    c_phi, s_phi, c_theta, s_theta = trig.c_phi, trig.s_phi, trig.c_theta, trig.s_theta
    return (
        -psi_dot * theta_dot * c_theta,
        -theta_dot * phi_dot * s_phi
        + psi_dot * (phi_dot * c_phi * c_theta - theta_dot * s_phi * s_theta),
        -theta_dot * phi_dot * c_phi
        - psi_dot * (phi_dot * s_phi * c_theta + theta_dot * c_phi * s_theta),
    )


def cross(a, b):
    """a x b for 3-sequences of any scalar type."""
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def rigid_body_derivatives(
    state, thrust, torques, wind, parameters: QuadrotorParameters, sin=pydrake_sin, cos=pydrake_cos
):
    """Time derivative (12,) of :data:`QuadrotorState` under body thrust and torques.

    Newton for the translation (z-up, gravity -g e_z, wind as an acceleration) and
    Euler's equations I dw/dt = T - w x (I w) in the body frame, mapped to ZYX
    Euler-angle accelerations: with w_B = E rpy_dot (:func:`body_rates`) and
    dw_B/dt = E rpy_ddot + bias (:func:`euler_rate_bias`), rpy_ddot =
    E^-1 (dw_B/dt - bias). Written out in one function because it runs at every
    integrator stage.

    Args:
        state: (12,) QuadrotorState values, any scalar type.
        thrust: f_t, N.  torques: (T_x, T_y, T_z), N m.  wind: (3,) m/s^2.
        sin, cos: the functions for the scalar type (``math``'s are fastest for floats).
    """
    _, _, _, phi, theta, psi, vx, vy, vz, phi_dot, theta_dot, psi_dot = state
    c_phi, s_phi = cos(phi), sin(phi)
    c_theta, s_theta = cos(theta), sin(theta)
    c_psi, s_psi = cos(psi), sin(psi)
    a = thrust / parameters.mass
    ax = a * (c_psi * s_theta * c_phi + s_psi * s_phi) + wind[0]
    ay = a * (s_psi * s_theta * c_phi - c_psi * s_phi) + wind[1]
    az = a * c_theta * c_phi - parameters.g + wind[2]
    Ix, Iy, Iz = parameters.Ix, parameters.Iy, parameters.Iz
    # Body rates w = E rpy_dot.
    wx = phi_dot - s_theta * psi_dot
    wy = c_phi * theta_dot + s_phi * c_theta * psi_dot
    wz = -s_phi * theta_dot + c_phi * c_theta * psi_dot
    # dw/dt - bias, with dw/dt = I^-1 (T - w x I w) and dw/dt = E rpy_ddot + bias.
    ux = (torques[0] - (Iz - Iy) * wy * wz) / Ix + psi_dot * theta_dot * c_theta
    uy = (torques[1] - (Ix - Iz) * wz * wx) / Iy + (
        theta_dot * phi_dot * s_phi
        - psi_dot * (phi_dot * c_phi * c_theta - theta_dot * s_phi * s_theta)
    )
    uz = (torques[2] - (Iy - Ix) * wx * wy) / Iz + (
        theta_dot * phi_dot * c_phi
        + psi_dot * (phi_dot * s_phi * c_theta + theta_dot * c_phi * s_theta)
    )
    # rpy_ddot = E^-1 u.
    psi_ddot = (uy * s_phi + uz * c_phi) / c_theta
    phi_ddot = ux + psi_ddot * s_theta
    theta_ddot = uy * c_phi - uz * s_phi
    return [vx, vy, vz, phi_dot, theta_dot, psi_dot, ax, ay, az, phi_ddot, theta_ddot, psi_ddot]


def ideal_derivatives(
    state, inputs, wind, parameters: QuadrotorParameters, sin=pydrake_sin, cos=pydrake_cos
):
    """Time derivative (8,) of the paper's model (z-up): inputs [f_t N, u_x, u_y], wind m/s^2.

    Uses mass, Ix, Iy and g of ``parameters``.
    """
    _, _, _, vx, vy, vz, phi, theta = state
    thrust, u_x, u_y = inputs
    specific_thrust = thrust / parameters.mass
    c_phi = cos(phi)
    return [
        vx, vy, vz,
        specific_thrust * c_phi * sin(theta) + wind[0],
        -specific_thrust * sin(phi) + wind[1],
        specific_thrust * c_phi * cos(theta) - parameters.g + wind[2],
        u_x / parameters.Ix, u_y / parameters.Iy,
    ]  # fmt: skip


def _scalar_math(T):
    """(sin, cos, to_scalars) for scalar type T: Python floats and ``math`` for float."""
    if T is float:
        return math.sin, math.cos, np.ndarray.tolist
    return pydrake_sin, pydrake_cos, lambda vector: vector


_NO_WIND = (0.0, 0.0, 0.0)


def _wind_or_zero(port, context, to_scalars):
    """The wind port's value (3,) as ``to_scalars`` gives it, or zeros when not connected."""
    return to_scalars(port.Eval(context)) if port.HasValue(context) else _NO_WIND


@TemplateSystem.define("QuadrotorPlant_")
def QuadrotorPlant_(T):
    class Impl(LeafSystem_[T]):
        """Full quadrotor rigid body driven by four rotor speeds (paper Sec. III-B/E, z-up).

        Input ports:
            rotor_speeds: (4,) w_1..w_4, rad/s. The signs of the paper's torque
                equations place rotor 1 on the body -y axis, 2 on +x, 3 on +y and
                4 on -x (a "+" frame); 1 and 3 spin opposite to 2 and 4.
            wind: (3,) wind acceleration in world coordinates, m/s^2; optional.
        Output ports:
            state: (12,) :data:`QuadrotorState`.
            acceleration: (3,) world-frame linear acceleration dv/dt, m/s^2.
        """

        def _construct(self, parameters: QuadrotorParameters | None = None, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self.parameters = parameters or QuadrotorParameters()
            self._sin, self._cos, self._scalars = _scalar_math(T)
            self._rotor_port = self.DeclareVectorInputPort("rotor_speeds", 4)
            self._wind_port = self.DeclareVectorInputPort("wind", 3)
            self.DeclareStateOutputPort("state", self.DeclareContinuousState(6, 6, 0))
            self.DeclareVectorOutputPort("acceleration", 3, self._calc_acceleration)

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other.parameters, converter=converter)

        def _derivatives(self, context):
            state = self._scalars(context.get_continuous_state_vector().CopyToVector())
            rotor_speeds = self._scalars(self._rotor_port.Eval(context))
            thrust, *torques = rotor_wrench(rotor_speeds, self.parameters)
            wind = _wind_or_zero(self._wind_port, context, self._scalars)
            return rigid_body_derivatives(
                state, thrust, torques, wind, self.parameters, sin=self._sin, cos=self._cos
            )

        def DoCalcTimeDerivatives(self, context, derivatives):
            derivatives.SetFromVector(self._derivatives(context))

        def _calc_acceleration(self, context, output):
            output.SetFromVector(self._derivatives(context)[6:9])

    return Impl


QuadrotorPlant = QuadrotorPlant_[None]
"""QuadrotorPlant_ for float."""


@TemplateSystem.define("IdealQuadrotor8_")
def IdealQuadrotor8_(T):
    class Impl(LeafSystem_[T]):
        """The paper's 8-state model with rate inputs, z-up (the model certificates are for).

        Input ports:
            u: (3,) [f_t (N), u_x, u_y]; dphi/dt = u_x/Ix, dtheta/dt = u_y/Iy.
            wind: (3,) wind acceleration, m/s^2; optional.
        Output ports:
            state: (8,) :data:`IdealState`.
            acceleration: (3,) dv/dt, m/s^2.
        """

        def _construct(self, parameters: QuadrotorParameters | None = None, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self.parameters = parameters or QuadrotorParameters()
            self._sin, self._cos, self._scalars = _scalar_math(T)
            self._u_port = self.DeclareVectorInputPort("u", 3)
            self._wind_port = self.DeclareVectorInputPort("wind", 3)
            self.DeclareStateOutputPort("state", self.DeclareContinuousState(4, 4, 0))
            self.DeclareVectorOutputPort("acceleration", 3, self._calc_acceleration)

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other.parameters, converter=converter)

        def _derivatives(self, context):
            return ideal_derivatives(
                self._scalars(context.get_continuous_state_vector().CopyToVector()),
                self._scalars(self._u_port.Eval(context)),
                _wind_or_zero(self._wind_port, context, self._scalars),
                self.parameters,
                sin=self._sin,
                cos=self._cos,
            )

        def DoCalcTimeDerivatives(self, context, derivatives):
            derivatives.SetFromVector(self._derivatives(context))

        def _calc_acceleration(self, context, output):
            output.SetFromVector(self._derivatives(context)[3:6])

    return Impl


IdealQuadrotor8 = IdealQuadrotor8_[None]
"""IdealQuadrotor8_ for float."""
