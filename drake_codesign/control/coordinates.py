"""From the UAV state and the reference to the controller's variables, inputs and error rates.

State ``state8 = [p (3), v (3), phi, theta]`` of the z-up 8-state model (DESIGN.md); the
reference is the planned position, velocity, acceleration and jerk, each (3,). What the
variables are is the certificate's mode's (:data:`drake_codesign.control.modes.MODES`:
paper, improved, flat; flat-rate certificates are evaluated from the 12-state plant state
by :mod:`drake_codesign.control.flat_rate`); these functions ask the mode.
"""

from __future__ import annotations

import numpy as np

from drake_codesign.control.certificate import CONTROLLER_OUTPUTS, Assumptions, Certificate
from drake_codesign.control.dynamics import thrust_direction
from drake_codesign.control.modes import MODES


def controller_variables(
    certificate: Certificate,
    state8: np.ndarray,
    ref_p: np.ndarray,
    ref_v: np.ndarray,
    ref_a: np.ndarray,
    ref_j: np.ndarray,
) -> np.ndarray:
    """The values of ``certificate.variables``: shape (..., len(variables)).

    All arguments may carry leading batch dimensions (state8 (..., 8), references (..., 3)).
    """
    mode = MODES[certificate.mode]
    return mode.variables_from_state(state8, ref_p, ref_v, ref_a, ref_j, certificate.assumptions)


def error_to_variables(
    certificate: Certificate, error: np.ndarray, ref_a: np.ndarray, ref_j: np.ndarray
) -> np.ndarray:
    """From the error e (..., 8) and the planned acceleration/jerk (..., 3) to the variables."""
    mode = MODES[certificate.mode]
    return mode.variables_from_error(error, ref_a, ref_j, certificate.assumptions)


def controller_inputs(
    certificate: Certificate,
    state8: np.ndarray,
    ref_p: np.ndarray,
    ref_v: np.ndarray,
    ref_a: np.ndarray,
    ref_j: np.ndarray,
) -> np.ndarray:
    """The unclipped inputs [f_t (N), u_x, u_y]: shape (..., 3)."""
    z = controller_variables(certificate, state8, ref_p, ref_v, ref_a, ref_j)
    return evaluate_controller(certificate, z)


def evaluate_controller(certificate: Certificate, z: np.ndarray) -> np.ndarray:
    """The controller's polynomials at variables z (..., n_vars): shape (..., 3)."""
    return np.stack(
        [np.asarray(certificate.controller[name](z)) for name in CONTROLLER_OUTPUTS], axis=-1
    )


def error_derivative(
    mode: str,
    error: np.ndarray,
    inputs: np.ndarray,
    a_ref: np.ndarray,
    j_ref: np.ndarray,
    wind: np.ndarray,
    assumptions: Assumptions,
) -> np.ndarray:
    """The true (trigonometric) tracking-error dynamics de/dt, shape (..., 8).

    Args:
        mode: the name of an 8-state mode of :data:`~drake_codesign.control.modes.MODES`
            (``"paper"``, ``"improved"``, ``"flat"``): its error coordinates.
        error: (..., 8) tracking error e.
        inputs: (..., 3) [f_t, u_x, u_y] applied to the UAV.
        a_ref, j_ref: (..., 3) planned acceleration and jerk.
        wind: (..., 3) wind acceleration, m/s^2.
    """
    error = np.asarray(error, float)
    a_ref = np.asarray(a_ref, float)
    inputs = np.asarray(inputs, float)
    phi_dot, theta_dot = inputs[..., 1] / assumptions.Ix, inputs[..., 2] / assumptions.Iy
    phi, theta, attitude_rates = MODES[mode].attitude_rows(
        error, phi_dot, theta_dot, a_ref, j_ref, assumptions
    )
    acceleration = (inputs[..., :1] / assumptions.mass) * thrust_direction(phi, theta)
    acceleration[..., 2] -= assumptions.g
    attitude = np.stack(np.broadcast_arrays(*attitude_rates), axis=-1)
    velocity = np.broadcast_to(error[..., 3:6], attitude.shape[:-1] + (3,))
    return np.concatenate([velocity, acceleration + wind - a_ref, attitude], axis=-1)
