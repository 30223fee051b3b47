"""The z-up 8-state quadrotor model, its reference attitude and its tracking-error dynamics.

The paper (Sec. III-B) writes the model in a z-down frame (gravity +g on v_z).
Here it is the same physics in the z-up world frame of DESIGN.md: with
``state8 = [p (3), v (3), phi, theta]``, inputs ``u = [f_t (N), u_x, u_y]``
and an optional wind acceleration ``w`` (3,), m/s^2::

    dp = v
    dv = (f_t / m) R(phi, theta) - [0, 0, g] + w,   R = [cos(phi) sin(theta), -sin(phi),
                                                         cos(phi) cos(theta)]
    dphi = u_x / Ix,   dtheta = u_y / Iy

``R`` is the body z-axis in the world for ZYX Euler angles with yaw 0.

The tracking-error coordinates are the modes' (:mod:`drake_codesign.control.modes`); their
error dynamics are :func:`drake_codesign.control.coordinates.error_derivative`. Improved
mode's reference thrust and attitude (that produce the planned acceleration exactly) are
:func:`reference_thrust_attitude` and their rates :func:`reference_attitude_rates`.

The same model is also written once with Drake symbolic expressions
(:func:`symbolic_state_derivative`), used for the hover linearization and checked against
the numpy form in the tests.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from pydrake.symbolic import Expression, cos, sin

if TYPE_CHECKING:
    from drake_codesign.control.certificate import Assumptions


def thrust_direction(phi: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """The body z-axis in the world, R(phi, theta): shape (..., 3) for angles of shape (...)."""
    return np.stack(
        [np.cos(phi) * np.sin(theta), -np.sin(phi), np.cos(phi) * np.cos(theta)], axis=-1
    )


def state_derivative(
    state8: np.ndarray, inputs: np.ndarray, wind: np.ndarray, assumptions: Assumptions
) -> np.ndarray:
    """The z-up 8-state model: d(state8)/dt, shape (..., 8).

    Args:
        state8: (..., 8) [p (m), v (m/s), phi, theta (rad)].
        inputs: (..., 3) [f_t (N), u_x, u_y (N m)].
        wind: (..., 3) wind acceleration, m/s^2.
    """
    state8, inputs = np.asarray(state8, float), np.asarray(inputs, float)
    acceleration = (inputs[..., :1] / assumptions.mass) * thrust_direction(
        state8[..., 6], state8[..., 7]
    )
    acceleration[..., 2] -= assumptions.g
    return np.concatenate(
        [
            state8[..., 3:6],
            acceleration + wind,
            inputs[..., 1:2] / assumptions.Ix,
            inputs[..., 2:3] / assumptions.Iy,
        ],
        axis=-1,
    )


def reference_thrust_attitude(
    a_ref: np.ndarray, assumptions: Assumptions
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Thrust and attitude that give the planned acceleration exactly (no wind).

    Solves ``(f/m) R(phi, theta) = a_ref + [0, 0, g]``.

    Args:
        a_ref: (..., 3) planned acceleration, m/s^2 (needs a_z > -g).
    Returns:
        f_ref (N), phi_ref (rad), theta_ref (rad), each of shape (...).
    """
    a_ref = np.asarray(a_ref, float)
    ax, ay, az = a_ref[..., 0], a_ref[..., 1], a_ref[..., 2] + assumptions.g
    horizontal = np.hypot(ax, az)
    f_ref = assumptions.mass * np.sqrt(ax**2 + ay**2 + az**2)
    return f_ref, np.arctan2(-ay, horizontal), np.arctan2(ax, az)


def reference_attitude_rates(
    a_ref: np.ndarray, j_ref: np.ndarray, assumptions: Assumptions
) -> tuple[np.ndarray, np.ndarray]:
    """Time derivatives of phi_ref and theta_ref along the plan, rad/s, each of shape (...).

    Args:
        a_ref: (..., 3) planned acceleration, m/s^2.
        j_ref: (..., 3) planned jerk, m/s^3.
    """
    a_ref, j_ref = np.asarray(a_ref, float), np.asarray(j_ref, float)
    ax, ay, az = a_ref[..., 0], a_ref[..., 1], a_ref[..., 2] + assumptions.g
    jx, jy, jz = j_ref[..., 0], j_ref[..., 1], j_ref[..., 2]
    horizontal_sq = ax**2 + az**2
    horizontal = np.sqrt(horizontal_sq)
    horizontal_rate = (ax * jx + az * jz) / horizontal
    phi_rate = (-jy * horizontal + ay * horizontal_rate) / (ay**2 + horizontal_sq)
    theta_rate = (az * jx - ax * jz) / horizontal_sq
    return phi_rate, theta_rate


def symbolic_state_derivative(state8, inputs, wind, assumptions: Assumptions) -> np.ndarray:
    """The z-up 8-state model with Drake symbolic expressions: (8,) array of Expression.

    Args:
        state8: 8 pydrake.symbolic Variables/Expressions [p, v, phi, theta].
        inputs: 3 Variables/Expressions [f_t, u_x, u_y].
        wind: 3 Variables/Expressions (or numbers), m/s^2.
    """
    phi, theta = state8[6], state8[7]
    direction = [cos(phi) * sin(theta), -sin(phi), cos(phi) * cos(theta)]
    thrust_per_mass = inputs[0] / assumptions.mass
    derivative = [Expression(state8[3 + i]) for i in range(3)]
    derivative += [thrust_per_mass * direction[i] + wind[i] for i in range(3)]
    derivative[5] -= assumptions.g
    derivative += [inputs[1] / assumptions.Ix, inputs[2] / assumptions.Iy]
    return np.array(derivative, dtype=object)
