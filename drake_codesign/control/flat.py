"""Flat mode: the attitude error as thrust-direction ratios, and a linearizing controller.

The body z-axis ``R(phi, theta)`` of :mod:`drake_codesign.control.dynamics` divided by
its vertical component is the ratio vector ``r = (tan(theta), -tan(phi) / cos(theta))``.
With the vertical reference acceleration ``gamma_v = g + a_z`` (> 0) the planned
acceleration is ``a_ref = gamma_v (r_ref, 1) - g e_z`` with ``r_ref = (a_x, a_y) / gamma_v``,
and flat mode measures the attitude error as::

    e7 = tan(phi) / cos(theta) + a_y / gamma_v     (= -(r_y - r_ref,y); ~ phi - phi_ref)
    e8 = tan(theta) - a_x / gamma_v                (=   r_x - r_ref,x;  ~ theta - theta_ref)

(e1..e6 are the position and velocity errors as in the other modes). The controller
with feedback ``k_t`` (N) and ``v = (v_x, v_y)`` (1/s) is::

    f_t = (m gamma_v + k_t) / (cos(phi) cos(theta))                         (tilt_gain)
    u_y = Iy cos(theta)^2 (v_y + rate_x)                                       (cos2_theta)
    u_x = Ix [cos(phi)^2 cos(theta) (v_x - rate_y)                             (roll_gain)
              - sin(phi) cos(phi) tan(theta) cos(theta)^2 (v_y + rate_x)]     (coupling)

with ``rate = d r_ref / dt = (j_xy gamma_v - a_xy j_z) / gamma_v^2``. On the true
trigonometric dynamics (no approximation) this gives::

    de4 = gamma_v e8 + (k_t/m) tan(theta) + w_x
    de5 = -gamma_v e7 - (k_t/m) tan(phi) / cos(theta) + w_y
    de6 = k_t/m + w_z
    de7 = v_x,   de8 = v_y

so every axis is a linear chain whose only uncertainty is gamma_v in [g - a, g + a] and
a bounded additive term: the wind and the thrust feedback leaking through the tilt,
|tan(theta)|, |tan(phi) / cos(theta)| <= T = a / (g - a) + alpha on a set with
|e7|, |e8| <= alpha (:func:`flat_limits`). The certificate's controller stays a polynomial,
in the variables e1..e8 and :data:`FLAT_EXTRA_VARIABLES` (computed from the state and the
plan by :func:`extra_variables`).
"""

from __future__ import annotations

import math

import numpy as np

FLAT_EXTRA_VARIABLES = (
    "f_ref_z",  # m gamma_v = m (a_z + g), N
    "rate_x",  # d/dt (a_x / gamma_v), 1/s
    "rate_y",  # d/dt (a_y / gamma_v), 1/s
    "tilt_gain",  # 1 / (cos(phi) cos(theta))
    "cos2_theta",  # cos(theta)^2
    "roll_gain",  # cos(phi)^2 cos(theta)
    "coupling",  # sin(phi) cos(phi) tan(theta)
)


def reference_ratio(a_ref: np.ndarray, g: float) -> tuple[np.ndarray, np.ndarray]:
    """gamma_v (...) and the reference ratios (..., 2) [x, y] of a_ref (..., 3), a_z > -g."""
    a_ref = np.asarray(a_ref, float)
    gamma = a_ref[..., 2] + g
    return gamma, a_ref[..., :2] / gamma[..., None]


def reference_ratios(
    a_ref: np.ndarray, j_ref: np.ndarray, g: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """gamma_v (...), the reference ratios (..., 2) [x, y] and their rates (..., 2), 1/s.

    Args:
        a_ref, j_ref: (..., 3) planned acceleration (m/s^2, a_z > -g) and jerk (m/s^3).
    """
    a_ref, j_ref = np.asarray(a_ref, float), np.asarray(j_ref, float)
    gamma, ratio = reference_ratio(a_ref, g)
    rate = (j_ref[..., :2] * gamma[..., None] - a_ref[..., :2] * j_ref[..., 2:3]) / (
        gamma[..., None] ** 2
    )
    return gamma, ratio, rate


def error_from_attitude(
    phi: np.ndarray, theta: np.ndarray, a_ref: np.ndarray, g: float
) -> tuple[np.ndarray, np.ndarray]:
    """The flat attitude errors (e7, e8), each of shape (...), of the true angles (rad)."""
    _, ratio = reference_ratio(a_ref, g)
    e7 = np.tan(phi) / np.cos(theta) + ratio[..., 1]
    e8 = np.tan(theta) - ratio[..., 0]
    return e7, e8


def attitude_from_error(
    e7: np.ndarray, e8: np.ndarray, a_ref: np.ndarray, g: float
) -> tuple[np.ndarray, np.ndarray]:
    """The true angles (phi, theta), rad, each of shape (...), of the flat errors."""
    _, ratio = reference_ratio(a_ref, g)
    theta = np.arctan(ratio[..., 0] + e8)
    phi = np.arctan((e7 - ratio[..., 1]) * np.cos(theta))
    return phi, theta


def extra_variables(
    phi: np.ndarray, theta: np.ndarray, a_ref: np.ndarray, j_ref: np.ndarray, mass: float, g: float
) -> np.ndarray:
    """The values of :data:`FLAT_EXTRA_VARIABLES`: shape (..., 7).

    Args:
        phi, theta: (...) the true angles, rad.
        a_ref, j_ref: (..., 3) the planned acceleration and jerk.
    """
    gamma, _, rate = reference_ratios(a_ref, j_ref, g)
    phi, theta = np.asarray(phi, float), np.asarray(theta, float)
    cos_phi, cos_theta = np.cos(phi), np.cos(theta)
    columns = np.broadcast_arrays(
        mass * gamma,
        rate[..., 0],
        rate[..., 1],
        1.0 / (cos_phi * cos_theta),
        cos_theta**2,
        cos_phi**2 * cos_theta,
        np.sin(phi) * cos_phi * np.tan(theta),
    )
    return np.stack(columns, axis=-1)


def flat_attitude_rates(
    phi: np.ndarray,
    theta: np.ndarray,
    phi_rate: np.ndarray,
    theta_rate: np.ndarray,
    a_ref: np.ndarray,
    j_ref: np.ndarray,
    g: float,
) -> tuple[np.ndarray, np.ndarray]:
    """(de7, de8) of the true angle rates (rad/s), by the chain rule, each of shape (...)."""
    _, _, rate = reference_ratios(a_ref, j_ref, g)
    sec_theta = 1.0 / np.cos(theta)
    tan_phi, tan_theta = np.tan(phi), np.tan(theta)
    de7 = (
        (1.0 + tan_phi**2) * sec_theta * phi_rate
        + tan_phi * sec_theta * tan_theta * theta_rate
        + rate[..., 1]
    )
    de8 = (1.0 + tan_theta**2) * theta_rate - rate[..., 0]
    return de7, de8


def tilt_ratio_bound(acceleration: float, g: float, angle_limit: float) -> float:
    """T: bound of |tan(theta)| and |tan(phi) / cos(theta)| (hence of |tan(phi)|) on the set."""
    return acceleration / (g - acceleration) + angle_limit


def ratio_rate_bound(acceleration: float, jerk: float, g: float) -> float:
    """Bound of |rate_x|, |rate_y| for per-axis |a| <= acceleration, |j| <= jerk, 1/s.

    |j_x gamma - a_x j_z| / gamma^2 <= j / (g - a) + a j / (g - a)^2.
    """
    low = g - acceleration
    return jerk / low + acceleration * jerk / low**2


def thrust_range(
    mass: float, acceleration: float, g: float, kappa: float, tilt: float
) -> tuple[float, float]:
    """The range of f_t on the set, N: (m gamma_v + k_t) tilt_gain with |k_t| <= kappa and
    1 <= tilt_gain = sqrt((1 + tan(phi)^2)(1 + tan(theta)^2)) <= 1 + T^2."""
    low = mass * (g - acceleration) - kappa
    return low, (mass * (g + acceleration) + kappa) * (1.0 + tilt * tilt)


def feedback_limits(
    acceleration: float,
    jerk: float,
    g: float,
    tilt: float,
    input_lower: tuple[float, float, float],
    input_upper: tuple[float, float, float],
    Ix: float,
    Iy: float,
) -> tuple[float, float]:
    """The limits (|v_x|, |v_y|), 1/s, that keep u_x, u_y inside their bounds.

    |u_y| <= Iy (|v_y| + rate) (cos^2 <= 1); |u_x| <= Ix (|v_x| + rate + T^2 |theta_dot|)
    with |theta_dot| = |u_y| / Iy <= U_y / Iy and |sin(phi) cos(phi) tan(theta)| <=
    |tan(phi)| |tan(theta)| <= T^2, U = min(upper, -lower) the symmetric input range.
    """
    rate = ratio_rate_bound(acceleration, jerk, g)
    u_x = min(input_upper[1], -input_lower[1])
    u_y = min(input_upper[2], -input_lower[2])
    limit_y = u_y / Iy - rate
    limit_x = u_x / Ix - rate - tilt * tilt * u_y / Iy
    return limit_x, limit_y


def attitude_angle_bound(acceleration: float, g: float, angle_limit: float) -> float:
    """Bound of |phi - phi_ref|, |theta - theta_ref| (rad) on a set with |e7|, |e8| <= alpha.

    atan is 1-Lipschitz, so |theta - theta_ref| <= |e8|; phi = atan(q cos(theta)) with
    q = tan(phi)/cos(theta), |q - q_ref| = |e7|, |q_ref| <= a/(g - a), |cos(theta) -
    cos(theta_ref)| <= sin(atan T) |e8|, hence |phi - phi_ref| <= alpha (1 + q_max sin(atan T)).
    """
    tilt = tilt_ratio_bound(acceleration, g, angle_limit)
    q_max = acceleration / (g - acceleration)
    return angle_limit * (1.0 + q_max * math.sin(math.atan(tilt)))
