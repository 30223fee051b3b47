"""The attitude loop: realizes the tracking controller's roll/pitch-rate commands with torques.

The paper's 8-state model has dphi/dt = u_x/Ix and dtheta/dt = u_y/Iy: the
tracking controller commands roll and pitch RATES. On the full rigid body
(:class:`~drake_codesign.systems.quadrotor.QuadrotorPlant`) rates are states
driven by torques, so this loop computes the torques that make the Euler-angle
rates converge to the commands with time constant 1/rate_gain (computed
torque: the asked Euler-angle accelerations are mapped through the ZYX
kinematics and Euler's equations, so the gyroscopic and kinematic couplings
cancel exactly), and holds yaw at zero with a PD law.

The paper's yaw torque T_z = (Iy - Ix) dphi dtheta (Sec. III-E) is Euler's
third equation with body rates taken equal to Euler-angle rates: it keeps the
BODY yaw rate constant. On the rigid body the Euler yaw rate then still drifts
whenever roll and pitch rates are both nonzero (the body z rate is
-sin(phi) dtheta + ..., not dpsi), so this loop keeps the paper's gyroscopic
term and adds the kinematic terms and a yaw PD, which holds the yaw ANGLE.

The loop is a direct function of its inputs; it runs at the rate at which the
:class:`~drake_codesign.systems.mixer.Mixer` samples it.
"""

from __future__ import annotations

import math
from dataclasses import fields

from pydrake.systems.framework import BasicVector, LeafSystem

from drake_codesign.systems.parameters import AttitudeLoopGains, QuadrotorParameters
from drake_codesign.vehicle import QuadrotorConstants


def attitude_wrench(
    state, command, parameters: QuadrotorParameters, gains: AttitudeLoopGains
) -> list[float]:
    """The wrench [f_t (N), T_x, T_y, T_z (N m)] for plant ``state`` (12,) and ``command`` (3,).

    ``state`` is a :data:`~drake_codesign.systems.quadrotor.QuadrotorState` (floats);
    ``command`` = [f_t, u_x, u_y] of the tracking controller; f_t passes through.
    """
    _, _, _, phi, theta, psi, _, _, _, phi_dot, theta_dot, psi_dot = state
    thrust, u_x, u_y = command
    phi_ddot = gains.rate_gain * (u_x / parameters.Ix - phi_dot)
    theta_ddot = gains.rate_gain * (u_y / parameters.Iy - theta_dot)
    psi_ddot = -gains.yaw_gain * psi - gains.yaw_rate_gain * psi_dot
    # body_rates, euler_rate_bias and cross of .quadrotor written out with the same
    # expressions (the same floats; the calls and tuples were a fifth of this function).
    c_phi, s_phi, c_theta, s_theta = math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta)
    bias_0 = -psi_dot * theta_dot * c_theta
    bias_1 = -theta_dot * phi_dot * s_phi + psi_dot * (
        phi_dot * c_phi * c_theta - theta_dot * s_phi * s_theta
    )
    bias_2 = -theta_dot * phi_dot * c_phi - psi_dot * (
        phi_dot * s_phi * c_theta + theta_dot * c_phi * s_theta
    )
    # E(phi, theta) rpy_ddot + bias
    w_dot_0 = phi_ddot - s_theta * psi_ddot + bias_0
    w_dot_1 = c_phi * theta_ddot + s_phi * c_theta * psi_ddot + bias_1
    w_dot_2 = -s_phi * theta_ddot + c_phi * c_theta * psi_ddot + bias_2
    Ix, Iy, Iz = parameters.Ix, parameters.Iy, parameters.Iz
    w_0 = phi_dot - s_theta * psi_dot  # w_B = E(phi, theta) rpy_dot
    w_1 = c_phi * theta_dot + s_phi * c_theta * psi_dot
    w_2 = -s_phi * theta_dot + c_phi * c_theta * psi_dot
    h_0, h_1, h_2 = Ix * w_0, Iy * w_1, Iz * w_2  # I w_B; gyroscopic = w_B x (I w_B)
    return [
        thrust,
        Ix * w_dot_0 + (w_1 * h_2 - w_2 * h_1),
        Iy * w_dot_1 + (w_2 * h_0 - w_0 * h_2),
        Iz * w_dot_2 + (w_0 * h_1 - w_1 * h_0),
    ]


class AttitudeLoop(LeafSystem):
    """Roll/pitch-rate and yaw-hold loop: :func:`attitude_wrench` as a Drake system.

    Input ports:
        plant_state: (12,) :data:`~drake_codesign.systems.quadrotor.QuadrotorState`.
        command: (3,) [f_t (N), u_x, u_y] from the tracking controller.
    Output ports:
        wrench: (4,) [f_t (N), T_x, T_y, T_z (N m)].
    """

    def __init__(self, parameters: QuadrotorParameters, gains: AttitudeLoopGains):
        super().__init__()
        self._parameters = parameters
        self._gains = gains
        self._state_port = self.DeclareVectorInputPort("plant_state", 12)
        self._command_port = self.DeclareVectorInputPort("command", 3)
        self.DeclareVectorOutputPort("wrench", 4, self._calc_wrench)

    def _calc_wrench(self, context, output: BasicVector) -> None:
        wrench = attitude_wrench(
            self._state_port.Eval(context).tolist(),
            self._command_port.Eval(context).tolist(),
            self._parameters,
            self._gains,
        )
        output.SetFromVector(wrench)


class RateLaw:
    """The law a flat-rate certificate certifies, on one plant state (no rate loop of its own).

    The certificate's controller gives the feedback [k_t (N), v_x, v_y (1/s^2)] at the
    errors e1..e10 (:func:`~drake_codesign.control.flat_rate.flat_rate_error`), clipped to
    its certified bounds (a clip means the flight left the certified set); the wrench is
    :func:`~drake_codesign.control.flat_rate.flat_rate_wrench` with the certificate's
    ``notes.rate_law`` constants: the same functions the certificate's re-check uses.

    Args:
        certificate: a ``flat-rate`` certificate.
        parameters: the simulated UAV; its constants must be the certificate's (the rotor
            budget, hence the no-clamp claim, is about those rotors).

    Raises:
        InputError: the certificate's rate law does not describe ``parameters``.
    """

    def __init__(self, certificate, parameters: QuadrotorParameters):
        from drake_codesign.control.certificate import CONTROLLER_OUTPUTS
        from drake_codesign.control.flat_rate import law_from_certificate
        from drake_codesign.errors import InputError
        from drake_codesign.systems.tracking_controller import CompiledPolynomials, clip3

        law = law_from_certificate(certificate, "certificate")
        for name in (f.name for f in fields(QuadrotorConstants)):  # the vehicle's constants
            if not math.isclose(getattr(law, name), getattr(parameters, name), rel_tol=1e-12):
                raise InputError(
                    "certificate",
                    f"notes.rate_law.{name}",
                    f"{getattr(law, name):g} differs from the simulated UAV's "
                    f"{getattr(parameters, name):g}: its rotor budget is about another UAV",
                )
        self._law = law
        self._polynomials = CompiledPolynomials(
            [certificate.controller[name] for name in CONTROLLER_OUTPUTS]
        )
        assumed = certificate.assumptions
        self._bounds = tuple(zip(assumed.input_lower, assumed.input_upper, strict=True))
        self._clip = clip3

    def __call__(self, state, reference, snap) -> tuple[list[float], bool, list[float]]:
        """(clipped feedback (3,), whether clipped, wrench [f_t, T_x, T_y, T_z] (4,)).

        For the plant ``state`` (12,), the reference [p, v, a, j] (12,) and its snap (3,),
        sequences of floats. The formulas of
        :func:`~drake_codesign.control.flat_rate.flat_rate_error` and
        :func:`~drake_codesign.control.flat_rate.flat_rate_wrench` written out on floats
        (numpy's overhead on 2- and 3-vectors is most of a sample; the tests compare them).
        """
        law = self._law
        phi, theta, psi = state[3], state[4], state[5]
        phi_dot, theta_dot, psi_dot = state[9], state[10], state[11]
        cf, sf, ct, st = math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta)
        cp, sp = math.cos(psi), math.sin(psi)
        b1x, b1y, b1z = cp * ct, sp * ct, -st
        b2x, b2y, b2z = cp * st * sf - sp * cf, sp * st * sf + cp * cf, ct * sf
        b3x, b3y, c = cp * st * cf + sp * sf, sp * st * cf - cp * sf, ct * cf
        wx = phi_dot - st * psi_dot
        wy = cf * theta_dot + sf * ct * psi_dot
        wz = -sf * theta_dot + cf * ct * psi_dot
        rx, ry = b3x / c, b3y / c
        m00, m01 = b1x - rx * b1z, b2x - rx * b2z  # M = [P b1, P b2]
        m10, m11 = b1y - ry * b1z, b2y - ry * b2z
        rdx, rdy = (m00 * wy - m01 * wx) / c, (m10 * wy - m11 * wx) / c
        c_dot = wy * b1z - wx * b2z
        ax, ay, az, jx, jy, jz = reference[6:12]
        sx, sy, sz = snap
        G = az + law.g
        G2, G3 = G * G, G * G * G
        rate_x, rate_y = jx / G - ax * jz / G2, jy / G - ay * jz / G2
        accel_x = sx / G - 2.0 * jx * jz / G2 - ax * sz / G2 + 2.0 * ax * jz * jz / G3
        accel_y = sy / G - 2.0 * jy * jz / G2 - ay * sz / G2 + 2.0 * ay * jz * jz / G3
        error = [state[i] - reference[i] for i in range(3)]
        error += [state[6 + i] - reference[3 + i] for i in range(3)]
        error += [ay / G - ry, rx - ax / G, rdx - rate_x, rate_y - rdy]
        feedback, clipped = self._clip(self._polynomials(error), self._bounds)
        k_t, v_x, v_y = feedback
        thrust = (law.mass * G + k_t) / c
        scale = 2.0 * c_dot / c
        hx, hy = accel_x + v_y + scale * rdx, accel_y - v_x + scale * rdy
        det = m00 * m11 - m01 * m10
        q0, q1 = c * (m11 * hx - m01 * hy) / det, c * (m00 * hy - m10 * hx) / det
        dwy, dwx = q0 - wx * wz, wy * wz - q1
        omega = law.yaw_rate_limit
        command = -law.yaw_angle_gain * psi
        command = -omega if command < -omega else omega if command > omega else command
        dwz = law.yaw_rate_gain * (command - wz)
        Ix, Iy, Iz = law.Ix, law.Iy, law.Iz
        wrench = [
            thrust,
            Ix * dwx + (Iz - Iy) * wy * wz,
            Iy * dwy + (Ix - Iz) * wz * wx,
            Iz * dwz + (Iy - Ix) * wx * wy,
        ]
        return feedback, clipped, wrench
