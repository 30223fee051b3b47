"""Paper mode: the paper's error ``e = [p - p_ref, v - v_ref, phi, theta]``, no feed-forward.

The planned acceleration is a disturbance of the error dynamics
(``de[3:6] = (f_t/m) R(e7, e8) - [0, 0, g] - a``); the inputs are the controller
polynomials at e alone. The shipped controller of the paper program is degree 2 in e
(:mod:`drake_codesign.control.synthesis.paper_program`); a linear feedback K becomes
``thrust = m g (1 + (e7^2 + e8^2)/2) + K[0] e`` (tilt compensation), ``u = K[1:] e``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from drake_codesign.control.modes.base import (
    ERROR_VARIABLES,
    CoordinateMode,
    scalar_state_error,
    state_error,
)
from drake_codesign.control.polynomial import SparsePolynomial

if TYPE_CHECKING:
    from drake_codesign.control.certificate import Assumptions


class PaperMode(CoordinateMode):
    """See the module docstring."""

    name = "paper"
    variables = ERROR_VARIABLES
    feeds_forward = False
    attitude_description = "roll, pitch"
    models = ("taylor", "hover")
    default_preset = "paper"
    notes_variables = (
        "e = [p - p_ref (3, m), v - v_ref (3, m/s), phi, theta (rad)], z-up model of DESIGN.md; "
        "inputs [f_t (N), u_x, u_y (N m)] = the controller polynomials at e, no feed-forward."
    )

    def variables_from_state(self, state8, ref_p, ref_v, ref_a, ref_j, assumptions):
        error = state_error(state8, ref_p, ref_v)
        return error

    def variables_from_error(self, error, ref_a, ref_j, assumptions):
        return np.asarray(error, dtype=float)

    def attitude_rows(self, error, phi_dot, theta_dot, ref_a, ref_j, assumptions):
        return error[..., 6], error[..., 7], (phi_dot, theta_dot)

    def scalar_variables(
        self, state8: Sequence[float], reference: Sequence[float], assumptions: Assumptions
    ) -> list[float]:
        return scalar_state_error(state8, reference) + [state8[6], state8[7]]

    def controller_polynomials(self, K, assumptions):
        n_vars = len(self.variables)
        hover = assumptions.mass * assumptions.g
        polynomials = {}
        for k, name in enumerate(("thrust", "u_x", "u_y")):
            exponents = [np.eye(n_vars, dtype=np.int64)[i] for i in range(8)]
            coefficients = list(K[k])
            if name == "thrust":
                exponents.append(np.zeros(n_vars, dtype=np.int64))
                coefficients.append(hover)
                for i in (6, 7):  # tilt compensation m g (e7^2 + e8^2) / 2
                    row = np.zeros(n_vars, dtype=np.int64)
                    row[i] = 2
                    exponents.append(row)
                    coefficients.append(hover / 2.0)
            polynomials[name] = SparsePolynomial(np.array(exponents), np.array(coefficients))
        return polynomials
