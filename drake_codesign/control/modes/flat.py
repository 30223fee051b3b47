"""Flat mode: the attitude error as thrust-direction ratios, a linearizing controller.

Variables ``e1..e8`` and :data:`~drake_codesign.control.flat.FLAT_EXTRA_VARIABLES`: e7, e8
are the ratio errors of :mod:`drake_codesign.control.flat` (where the formulas and the
proven bounds are), the extra variables the reference thrust, the reference ratio rates
and the trigonometric factors of the linearizing controller; their rates follow from the
true angle rates by the chain rule.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from drake_codesign.control import flat
from drake_codesign.control.modes.base import (
    ERROR_VARIABLES,
    CoordinateMode,
    scalar_state_error,
    state_error,
)
from drake_codesign.control.polynomial import SparsePolynomial

if TYPE_CHECKING:
    from drake_codesign.control.certificate import Assumptions


class FlatMode(CoordinateMode):
    """See the module docstring."""

    name = "flat"
    variables = ERROR_VARIABLES + flat.FLAT_EXTRA_VARIABLES
    attitude_is_ratio = True
    attitude_description = "thrust-direction ratios"
    models = ("axes",)
    default_preset = "flat-map1"
    notes_variables = (
        "e1..e6 = [p - p_ref, v - v_ref]; e7 = tan(phi)/cos(theta) + a_y/gamma_v, "
        "e8 = tan(theta) - a_x/gamma_v (thrust-direction ratio errors, dimensionless; "
        "gamma_v = a_z + g); f_ref_z = m gamma_v; rate_x, rate_y = d/dt (a_x, a_y)/gamma_v; "
        "tilt_gain = 1/(cos(phi) cos(theta)), cos2_theta = cos(theta)^2, roll_gain = "
        "cos(phi)^2 cos(theta), coupling = sin(phi) cos(phi) tan(theta) of the true angles "
        "(drake_codesign.control.flat). Inputs [f_t (N), u_x, u_y (N m)] = the controller "
        "polynomials at these 15 variables."
    )
    axes_soundness = (
        "proof for the true trigonometric dynamics of the 8-state model "
        "(continuous time, attitude-rate inputs, DESIGN.md): the linearizing controller makes "
        "every axis an exact linear chain with one gain interval and a proven bound on the "
        "thrust feedback leaking through the tilt (drake_codesign.control.flat); per-axis "
        "vertex conditions re-checked with numpy; the sampled rotor-level flight stack is "
        "checked by simulation only"
    )

    def variables_from_state(self, state8, ref_p, ref_v, ref_a, ref_j, assumptions):
        state8 = np.asarray(state8, dtype=float)
        error = state_error(state8, ref_p, ref_v)
        g = assumptions.g
        phi, theta = state8[..., 6], state8[..., 7]
        error[..., 6], error[..., 7] = flat.error_from_attitude(phi, theta, ref_a, g)
        extra = flat.extra_variables(phi, theta, ref_a, ref_j, assumptions.mass, g)
        return np.concatenate([error, extra], axis=-1)

    def variables_from_error(self, error, ref_a, ref_j, assumptions):
        error = np.asarray(error, dtype=float)
        a = assumptions
        phi, theta = flat.attitude_from_error(error[..., 6], error[..., 7], ref_a, a.g)
        extra = flat.extra_variables(phi, theta, ref_a, ref_j, a.mass, a.g)
        return np.concatenate([error, extra], axis=-1)

    def attitude_rows(self, error, phi_dot, theta_dot, ref_a, ref_j, assumptions):
        g = assumptions.g
        phi, theta = flat.attitude_from_error(error[..., 6], error[..., 7], ref_a, g)
        rates = flat.flat_attitude_rates(
            phi, theta, phi_dot, theta_dot, ref_a, np.asarray(ref_j, float), g
        )
        return phi, theta, rates

    def scalar_variables(
        self, state8: Sequence[float], reference: Sequence[float], assumptions: Assumptions
    ) -> list[float]:
        error = scalar_state_error(state8, reference)
        g, m = assumptions.g, assumptions.mass
        ax, ay, gamma = reference[6], reference[7], reference[8] + g
        jx, jy, jz = reference[9], reference[10], reference[11]
        phi, theta = state8[6], state8[7]
        cos_phi, cos_theta = math.cos(phi), math.cos(theta)
        tan_theta = math.tan(theta)
        return error + [
            math.tan(phi) / cos_theta + ay / gamma,
            tan_theta - ax / gamma,
            m * gamma,
            (jx * gamma - ax * jz) / (gamma * gamma),
            (jy * gamma - ay * jz) / (gamma * gamma),
            1.0 / (cos_phi * cos_theta),
            cos_theta * cos_theta,
            cos_phi * cos_phi * cos_theta,
            math.sin(phi) * cos_phi * tan_theta,
        ]

    def controller_polynomials(self, K, assumptions):
        """The linearizing controller of :mod:`drake_codesign.control.flat`; K (3, 8) is the
        feedback [k_t (N), v_x, v_y (1/s)] = K e."""
        index = {name: i for i, name in enumerate(self.variables)}

        def polynomial(terms: dict[tuple[str, ...], float]) -> SparsePolynomial:
            exponents, coefficients = [], []
            for names, coefficient in terms.items():
                row = np.zeros(len(self.variables), dtype=np.int64)
                for name in names:
                    row[index[name]] += 1
                exponents.append(row)
                coefficients.append(coefficient)
            return SparsePolynomial(np.array(exponents), np.array(coefficients))

        def times(factors: tuple[str, ...], gains: np.ndarray, scale: float) -> dict:
            return {(*factors, f"e{i + 1}"): scale * gains[i] for i in range(8) if gains[i] != 0}

        Ix, Iy = assumptions.Ix, assumptions.Iy
        thrust = {("tilt_gain", "f_ref_z"): 1.0, **times(("tilt_gain",), K[0], 1.0)}
        u_y = {("cos2_theta", "rate_x"): Iy, **times(("cos2_theta",), K[2], Iy)}
        u_x = {
            ("roll_gain", "rate_y"): -Ix,
            **times(("roll_gain",), K[1], Ix),
            ("coupling", "cos2_theta", "rate_x"): -Ix,
            **times(("coupling", "cos2_theta"), K[2], -Ix),
        }
        return {"thrust": polynomial(thrust), "u_x": polynomial(u_x), "u_y": polynomial(u_y)}
