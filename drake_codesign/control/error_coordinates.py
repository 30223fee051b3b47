"""From the UAV state and the reference to the controller's variables and inputs.

State ``state8 = [p (3), v (3), phi, theta]`` of the z-up 8-state model
(DESIGN.md); the reference is the planned position, velocity, acceleration and
jerk, each (3,).

* paper mode, variables ``e1..e8``: the paper's error
  ``e = [p - p_ref, v - v_ref, phi, theta]``; the inputs are ``k(e)``, no feed-forward.
* improved mode, variables ``e1..e8, f_ref, phi_ref_rate, theta_ref_rate``:
  ``e = [p - p_ref, v - v_ref, phi - phi_ref, theta - theta_ref]`` with the reference
  thrust and attitude that give the planned acceleration exactly, ``(f_ref/m) R(phi_ref,
  theta_ref) = a_ref + [0, 0, g]``, and their rates along the plan (they need the planned
  jerk); see :func:`drake_codesign.control.dynamics.reference_thrust_attitude` and
  :func:`~drake_codesign.control.dynamics.reference_attitude_rates` for the formulas.
  The certificate's controller is polynomial in these 11 variables (thrust = f_ref + ...,
  u_x = Ix phi_ref_rate + ..., u_y = Iy theta_ref_rate + ...).
* flat mode, variables ``e1..e8`` and :data:`~drake_codesign.control.flat.FLAT_EXTRA_VARIABLES`:
  e7, e8 are the thrust-direction ratio errors of :mod:`drake_codesign.control.flat`, the
  extra variables the reference thrust, the reference ratio rates and the trigonometric
  factors of the linearizing controller.
"""

from __future__ import annotations

import numpy as np

from drake_codesign.control.certificate import CONTROLLER_OUTPUTS, Certificate
from drake_codesign.control.dynamics import reference_attitude_rates, reference_thrust_attitude
from drake_codesign.control.flat import (
    FLAT_EXTRA_VARIABLES,
    attitude_from_error,
    error_from_attitude,
    extra_variables,
)
from drake_codesign.control.flat_rate import FLAT_RATE_VARIABLES

PAPER_VARIABLES = ("e1", "e2", "e3", "e4", "e5", "e6", "e7", "e8")
IMPROVED_VARIABLES = PAPER_VARIABLES + ("f_ref", "phi_ref_rate", "theta_ref_rate")
FLAT_VARIABLES = PAPER_VARIABLES + FLAT_EXTRA_VARIABLES
MODE_VARIABLES = {
    "paper": PAPER_VARIABLES,
    "improved": IMPROVED_VARIABLES,
    "flat": FLAT_VARIABLES,
    "flat-rate": FLAT_RATE_VARIABLES,
}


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
    state8 = np.asarray(state8, dtype=float)
    error = state8.copy()
    error[..., :3] -= ref_p
    error[..., 3:6] -= ref_v
    if certificate.mode == "paper":
        return error
    if certificate.mode == "improved":
        _, phi_ref, theta_ref = reference_thrust_attitude(ref_a, certificate.assumptions)
        error[..., 6] -= phi_ref
        error[..., 7] -= theta_ref
        return error_to_variables(certificate, error, ref_a, ref_j)
    if certificate.mode == "flat":
        g = certificate.assumptions.g
        phi, theta = state8[..., 6], state8[..., 7]
        error[..., 6], error[..., 7] = error_from_attitude(phi, theta, ref_a, g)
        extra = extra_variables(phi, theta, ref_a, ref_j, certificate.assumptions.mass, g)
        return np.concatenate([error, extra], axis=-1)
    raise ValueError(f"unsupported certificate mode {certificate.mode!r}")


def error_to_variables(
    certificate: Certificate, error: np.ndarray, ref_a: np.ndarray, ref_j: np.ndarray
) -> np.ndarray:
    """From the error e (..., 8) and the planned acceleration/jerk (..., 3) to the variables."""
    error = np.asarray(error, dtype=float)
    if certificate.mode == "paper":
        return error
    if certificate.mode == "flat":
        a = certificate.assumptions
        phi, theta = attitude_from_error(error[..., 6], error[..., 7], ref_a, a.g)
        extra = extra_variables(phi, theta, ref_a, ref_j, a.mass, a.g)
        return np.concatenate([error, extra], axis=-1)
    f_ref, _, _ = reference_thrust_attitude(ref_a, certificate.assumptions)
    phi_rate, theta_rate = reference_attitude_rates(ref_a, ref_j, certificate.assumptions)
    shape = error.shape[:-1]
    extra = [np.broadcast_to(x, shape) for x in (f_ref, phi_rate, theta_rate)]
    return np.concatenate([error, np.stack(extra, axis=-1)], axis=-1)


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
