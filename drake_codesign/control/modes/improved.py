"""Improved mode: the attitude error against the reference attitude, exact feed-forward.

Variables ``e1..e8, f_ref, phi_ref_rate, theta_ref_rate``: ``e = [p - p_ref, v - v_ref,
phi - phi_ref, theta - theta_ref]`` with the reference thrust and attitude that give the
planned acceleration exactly, ``(f_ref/m) R(phi_ref, theta_ref) = a_ref + [0, 0, g]``, and
their rates along the plan (they need the planned jerk):
:func:`~drake_codesign.control.dynamics.reference_thrust_attitude`,
:func:`~drake_codesign.control.dynamics.reference_attitude_rates`. The attitude error obeys
``de7 = u_x/Ix - dphi_ref``, ``de8 = u_y/Iy - dtheta_ref``. The controller is polynomial in
the 11 variables: ``thrust = f_ref + K[0] e``, ``u_x = Ix phi_ref_rate + K[1] e``,
``u_y = Iy theta_ref_rate + K[2] e``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from drake_codesign.control.dynamics import reference_attitude_rates, reference_thrust_attitude
from drake_codesign.control.modes.base import (
    ERROR_VARIABLES,
    CoordinateMode,
    scalar_state_error,
    state_error,
)
from drake_codesign.control.polynomial import SparsePolynomial

if TYPE_CHECKING:
    from drake_codesign.control.certificate import Assumptions


class ImprovedMode(CoordinateMode):
    """See the module docstring."""

    name = "improved"
    variables = ERROR_VARIABLES + ("f_ref", "phi_ref_rate", "theta_ref_rate")
    attitude_description = "roll, pitch - reference attitude"
    models = ("axes",)
    default_preset = "improved-map0-wind025"
    notes_variables = (
        "e1..e6 = [p - p_ref, v - v_ref]; e7 = phi - phi_ref, e8 = theta - theta_ref, where "
        "(f_ref/m) [cos(phi_ref) sin(theta_ref), -sin(phi_ref), cos(phi_ref) cos(theta_ref)] "
        "= a_ref + [0, 0, g]: f_ref = m |a_ref + g e_z|, phi_ref = atan2(-a_y, hypot(a_x, "
        "a_z + g)), theta_ref = atan2(a_x, a_z + g); phi_ref_rate, theta_ref_rate are their "
        "time derivatives along the plan (from a_ref and the planned jerk). Inputs [f_t (N), "
        "u_x, u_y (N m)] = the controller polynomials at these 11 variables."
    )
    axes_soundness = (
        "proof for the true trigonometric dynamics of the 8-state model "
        "(continuous time, attitude-rate inputs, DESIGN.md): per-axis vertex conditions "
        "with the couplings between axes and the trigonometric remainders as proven bounds "
        "(drake_codesign.control.synthesis.axes), re-checked with numpy; the sampled rotor-level "
        "flight stack is checked by simulation only"
    )

    def variables_from_state(self, state8, ref_p, ref_v, ref_a, ref_j, assumptions):
        error = state_error(state8, ref_p, ref_v)
        _, phi_ref, theta_ref = reference_thrust_attitude(ref_a, assumptions)
        error[..., 6] -= phi_ref
        error[..., 7] -= theta_ref
        return self.variables_from_error(error, ref_a, ref_j, assumptions)

    def variables_from_error(self, error, ref_a, ref_j, assumptions):
        error = np.asarray(error, dtype=float)
        f_ref, _, _ = reference_thrust_attitude(ref_a, assumptions)
        phi_rate, theta_rate = reference_attitude_rates(ref_a, ref_j, assumptions)
        shape = error.shape[:-1]
        extra = [np.broadcast_to(x, shape) for x in (f_ref, phi_rate, theta_rate)]
        return np.concatenate([error, np.stack(extra, axis=-1)], axis=-1)

    def attitude_rows(self, error, phi_dot, theta_dot, ref_a, ref_j, assumptions):
        _, phi_ref, theta_ref = reference_thrust_attitude(ref_a, assumptions)
        phi, theta = phi_ref + error[..., 6], theta_ref + error[..., 7]
        phi_rate, theta_rate = reference_attitude_rates(ref_a, ref_j, assumptions)
        return phi, theta, (phi_dot - phi_rate, theta_dot - theta_rate)

    def scalar_variables(
        self, state8: Sequence[float], reference: Sequence[float], assumptions: Assumptions
    ) -> list[float]:
        error = scalar_state_error(state8, reference) + [state8[6], state8[7]]
        ax, ay, az = reference[6], reference[7], reference[8] + assumptions.g
        jx, jy, jz = reference[9], reference[10], reference[11]
        horizontal_sq = ax * ax + az * az
        horizontal = math.sqrt(horizontal_sq)
        error[6] -= math.atan2(-ay, math.hypot(ax, az))
        error[7] -= math.atan2(ax, az)
        f_ref = assumptions.mass * math.sqrt(ax * ax + ay * ay + az * az)
        horizontal_rate = (ax * jx + az * jz) / horizontal
        phi_rate = (-jy * horizontal + ay * horizontal_rate) / (ay * ay + horizontal_sq)
        theta_rate = (az * jx - ax * jz) / horizontal_sq
        return error + [f_ref, phi_rate, theta_rate]

    def controller_polynomials(self, K, assumptions):
        n_vars = len(self.variables)
        polynomials = {}
        for k, name in enumerate(("thrust", "u_x", "u_y")):
            exponents = [np.eye(n_vars, dtype=np.int64)[i] for i in range(8)]
            coefficients = list(K[k])
            inertia = {"thrust": 1.0, "u_x": assumptions.Ix, "u_y": assumptions.Iy}[name]
            exponents.append(np.eye(n_vars, dtype=np.int64)[8 + k])
            coefficients.append(inertia)
            polynomials[name] = SparsePolynomial(np.array(exponents), np.array(coefficients))
        return polynomials
