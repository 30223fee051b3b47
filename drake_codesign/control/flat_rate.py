"""Flat-rate mode: the thrust direction and its rate as states, torques as the inputs.

The 8-state model of flat mode (:mod:`drake_codesign.control.flat`) commands roll/pitch
RATES; the rigid body that flies has them as states, driven by torques. This model keeps
the flat coordinates and adds the rates. With the body z-axis ``b3 = R e_z`` (world frame,
``R = Rz(psi) Ry(theta) Rx(phi)``) the thrust-direction ratios are
``r = (b3_x, b3_y) / b3_z`` (for psi = 0: ``(tan(theta), -tan(phi)/cos(theta))``), and the
errors are (e1..e6 position and velocity as in every mode)::

    e7  = rho_y - r_y,        e8 = r_x - rho_x          (as flat mode's e7, e8)
    e10 = d e7 / dt,          e9 = d e8 / dt            (ratio-rate errors, 1/s)

with ``rho = a_xy / gamma``, ``gamma = g + a_z`` the reference ratios
(:func:`reference_ratio_derivatives` gives rho, drho/dt and d2rho/dt2, which needs the
reference's snap). Nothing here depends on the yaw angle: the translation sees the thrust
direction only.

The law (:func:`flat_rate_wrench`), for feedback ``k = (k_t, v_x, v_y)`` = K e::

    f_t = (m gamma + k_t) / b3_z
    r'' = (rho_x'' + v_y, rho_y'' - v_x)                     (asked ratio accelerations)
    [dw_y + w_x w_z, -dw_x + w_y w_z] = b3_z M^-1 (r'' + 2 (db3_z/dt / b3_z) r')
    dw_z = k_r (clip(-k_psi psi, -Omega, Omega) - w_z)       (a slow, bounded yaw hold)
    T = I dw + w x (I w)                                      (Euler's equations)

where w is the body angular velocity and ``M = [P b1, P b2]``, ``P v = v_xy - r v_z``
(from ``d b3/dt = w_y b1 - w_x b2``: ``r' = M (w_y, -w_x) / b3_z`` and
``r'' = M (dw_y + w_x w_z, -dw_x + w_y w_z) / b3_z - 2 (db3_z/dt / b3_z) r'``). On the rigid
body (no approximation) the errors then obey, exactly::

    de1 = e4, de4 = gamma e8 + (k_t/m) r_x + w_x, de8 = e9, de9 = v_y
    de2 = e5, de5 = -gamma e7 + (k_t/m) r_y + w_y, de7 = e10, de10 = v_x
    de3 = e6, de6 = k_t/m + w_z

two 4-state chains and one 2-state chain with gamma in [g - a, g + a] and the thrust
feedback leaking through the tilt, |r_i| <= T (:func:`tilt_ratio_bound` of flat mode).
:func:`thrust_leak` bounds the leak (k_t/m) r_i in one of two sound ways: all of it as a
disturbance, or split along r_x = rho_x + e8 (r_y = rho_y - e7) into a disturbance
(k_t/m) rho_i and a change of the chain gain by k_t/m.

:func:`rotor_budget` bounds, on the certified set (|e7|, |e8| <= alpha, |e9|, |e10| <=
beta, |k_t| <= kappa, |v| <= V, |w_z| <= Omega), the torques and the thrust, and gives the
largest V for which every rotor's squared speed stays inside [0, w_max^2]: on the set the
mixer (:mod:`drake_codesign.systems.mixer`) reproduces the asked wrench exactly, it never
clamps. The bounds use (proven in :func:`rotor_budget`'s docstring) |w_xy| <= |r'| and
|db3_z/dt| / b3_z <= |w_xy| |r|.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from drake_codesign.control.flat import ratio_rate_bound, tilt_ratio_bound
from drake_codesign.errors import InputError
from drake_codesign.vehicle import QuadrotorConstants

_ROUND_UP = 1.0 + 1e-9

FLAT_RATE_VARIABLES = tuple(f"e{i}" for i in range(1, 11))
"""The variables of a flat-rate certificate: e1..e10 (the controller is linear in them)."""


@dataclass(frozen=True)
class RateLawParameters(QuadrotorConstants):
    """The constants of the flat-rate law and of the rotors it must fit (SI units).

    Attributes:
        the vehicle's, :class:`~drake_codesign.vehicle.QuadrotorConstants` (the rigid body
            and the rotors of :mod:`drake_codesign.systems.mixer`), then:
        yaw_angle_gain: k_psi, 1/s: the yaw-rate command is clip(-k_psi psi, +-Omega).
        yaw_rate_gain: k_r, 1/s: dw_z = k_r (command - w_z).
        yaw_rate_limit: Omega, rad/s: the bound |w_z| <= Omega the budget assumes.
    """

    yaw_angle_gain: float = 0.5
    yaw_rate_gain: float = 2.0
    yaw_rate_limit: float = 0.01

    def to_json(self) -> dict[str, float]:
        """The parameters as a JSON object (the certificate's ``notes.rate_law``)."""
        return {name: float(getattr(self, name)) for name in self.__dataclass_fields__}

    @staticmethod
    def from_json(data: dict) -> RateLawParameters:
        """The inverse of :meth:`to_json` (unknown keys raise KeyError, bad values ValueError)."""
        known = set(RateLawParameters.__dataclass_fields__)
        unknown = set(data) - known
        if unknown:
            raise KeyError(sorted(unknown)[0])
        values = {k: float(v) for k, v in data.items()}
        if any(not math.isfinite(v) or v < 0 for v in values.values()):
            raise ValueError("rate-law parameters must be finite and non-negative")
        return RateLawParameters(**values)


def reference_ratio_derivatives(
    a: np.ndarray, j: np.ndarray, s: np.ndarray, g: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """gamma (...), rho, drho/dt (1/s), d2rho/dt2 (1/s^2), each (..., 2) [x, y].

    Args:
        a, j, s: (..., 3) planned acceleration (a_z > -g), jerk and snap (m/s^4).
    """
    a, j, s = (np.asarray(x, float) for x in (a, j, s))
    gamma = a[..., 2] + g
    G = gamma[..., None]
    jz, sz = j[..., 2:3], s[..., 2:3]
    rho = a[..., :2] / G
    rate = j[..., :2] / G - a[..., :2] * jz / G**2
    accel = (
        s[..., :2] / G
        - 2.0 * j[..., :2] * jz / G**2
        - a[..., :2] * sz / G**2
        + 2.0 * a[..., :2] * jz**2 / G**3
    )
    return gamma, rho, rate, accel


def rotation(phi, theta, psi) -> np.ndarray:
    """R = Rz(psi) Ry(theta) Rx(phi): shape (..., 3, 3), columns b1, b2, b3."""
    phi, theta, psi = np.broadcast_arrays(*(np.asarray(x, float) for x in (phi, theta, psi)))
    cf, sf, ct, st, cp, sp = (np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta),
                              np.cos(psi), np.sin(psi))  # fmt: skip
    rows = [
        [cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf],
        [sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf],
        [-st, ct * sf, ct * cf],
    ]
    return np.stack([np.stack(row, axis=-1) for row in rows], axis=-2)


def body_rates(state: np.ndarray) -> np.ndarray:
    """Body angular velocity (..., 3), rad/s, of plant states (..., 12) (Euler-angle rates)."""
    state = np.asarray(state, float)
    phi, theta = state[..., 3], state[..., 4]
    phi_dot, theta_dot, psi_dot = state[..., 9], state[..., 10], state[..., 11]
    return np.stack(
        [
            phi_dot - np.sin(theta) * psi_dot,
            np.cos(phi) * theta_dot + np.sin(phi) * np.cos(theta) * psi_dot,
            -np.sin(phi) * theta_dot + np.cos(phi) * np.cos(theta) * psi_dot,
        ],
        axis=-1,
    )


@dataclass(frozen=True)
class ThrustDirection:
    """The thrust direction of plant states and its rate (all arrays, leading dims ...).

    Attributes:
        R: (..., 3, 3) rotation.  w: (..., 3) body rates, rad/s.
        c: (...) b3_z.  r: (..., 2) ratios.  r_dot: (..., 2) their rates, 1/s.
        M: (..., 2, 2) [P b1, P b2].  c_dot: (...) d b3_z / dt, 1/s.
    """

    R: np.ndarray
    w: np.ndarray
    c: np.ndarray
    r: np.ndarray
    r_dot: np.ndarray
    M: np.ndarray
    c_dot: np.ndarray

    @staticmethod
    def of(state: np.ndarray) -> ThrustDirection:
        """Of plant states (..., 12) (:data:`~drake_codesign.systems.quadrotor.QuadrotorState`)."""
        state = np.asarray(state, float)
        R = rotation(state[..., 3], state[..., 4], state[..., 5])
        w = body_rates(state)
        b1, b2, b3 = R[..., :, 0], R[..., :, 1], R[..., :, 2]
        c = b3[..., 2]
        r = b3[..., :2] / c[..., None]
        P1 = b1[..., :2] - r * b1[..., 2:3]
        P2 = b2[..., :2] - r * b2[..., 2:3]
        M = np.stack([P1, P2], axis=-1)
        steer = np.stack([w[..., 1], -w[..., 0]], axis=-1)
        r_dot = np.einsum("...ij,...j->...i", M, steer) / c[..., None]
        c_dot = w[..., 1] * b1[..., 2] - w[..., 0] * b2[..., 2]
        return ThrustDirection(R, w, c, r, r_dot, M, c_dot)


def flat_rate_error(
    state: np.ndarray,
    p_ref: np.ndarray,
    v_ref: np.ndarray,
    a_ref: np.ndarray,
    j_ref: np.ndarray,
    g: float,
) -> np.ndarray:
    """The errors e1..e10 (..., 10) of plant states (..., 12) against the plan (each (..., 3))."""
    state = np.asarray(state, float)
    direction = ThrustDirection.of(state)
    _, rho, rho_dot, _ = reference_ratio_derivatives(a_ref, j_ref, np.zeros_like(a_ref), g)
    e = np.empty((*state.shape[:-1], 10))
    e[..., 0:3] = state[..., 0:3] - p_ref
    e[..., 3:6] = state[..., 6:9] - v_ref
    e[..., 6] = rho[..., 1] - direction.r[..., 1]
    e[..., 7] = direction.r[..., 0] - rho[..., 0]
    e[..., 8] = direction.r_dot[..., 0] - rho_dot[..., 0]
    e[..., 9] = rho_dot[..., 1] - direction.r_dot[..., 1]
    return e


def flat_rate_wrench(
    state: np.ndarray,
    feedback: np.ndarray,
    a_ref: np.ndarray,
    j_ref: np.ndarray,
    s_ref: np.ndarray,
    law: RateLawParameters,
) -> np.ndarray:
    """The law's wrench [f_t (N), T_x, T_y, T_z (N m)]: shape (..., 4).

    Args:
        state: (..., 12) plant states.
        feedback: (..., 3) [k_t (N), v_x, v_y (1/s^2)] = K e (the certificate's controller).
        a_ref, j_ref, s_ref: (..., 3) planned acceleration, jerk and snap.
    """
    state, feedback = np.asarray(state, float), np.asarray(feedback, float)
    d = ThrustDirection.of(state)
    gamma, _, _, rho_ddot = reference_ratio_derivatives(a_ref, j_ref, s_ref, law.g)
    thrust = (law.mass * gamma + feedback[..., 0]) / d.c
    asked = np.stack([rho_ddot[..., 0] + feedback[..., 2], rho_ddot[..., 1] - feedback[..., 1]], -1)
    rhs = asked + 2.0 * (d.c_dot / d.c)[..., None] * d.r_dot
    q = d.c[..., None] * np.linalg.solve(d.M, rhs[..., None])[..., 0]
    wx, wy, wz = d.w[..., 0], d.w[..., 1], d.w[..., 2]
    dwy = q[..., 0] - wx * wz
    dwx = wy * wz - q[..., 1]
    omega = law.yaw_rate_limit
    command = np.clip(-law.yaw_angle_gain * state[..., 5], -omega, omega)
    dwz = law.yaw_rate_gain * (command - wz)
    Ix, Iy, Iz = law.Ix, law.Iy, law.Iz
    return np.stack(
        [
            thrust,
            Ix * dwx + (Iz - Iy) * wy * wz,
            Iy * dwy + (Ix - Iz) * wz * wx,
            Iz * dwz + (Iy - Ix) * wx * wy,
        ],
        axis=-1,
    )


THRUST_LEAKS = ("tilt", "split")
"""The ways :func:`thrust_leak` bounds the thrust feedback leaking through the tilt."""


def thrust_leak(
    acceleration: float,
    angle_limit: float,
    thrust_deviation: float,
    mass: float,
    g: float,
    model: str = "tilt",
) -> tuple[float, float]:
    """(disturbance m/s^2, gain widening 1/s^2): the x/y chains' bound of the leak k_t r / m.

    In the x chain de4 = gamma e8 + (k_t/m) r_x + wind with |k_t| <= kappa
    (``thrust_deviation``) and r_x = rho_x + e8 (y: r_y = rho_y - e7, de5 = -gamma e7 +
    (k_t/m) r_y + wind, the same with the signs of the y chain). ``model``:

    * ``"tilt"``: all of it as a disturbance, |(k_t/m) r_x| <= kappa T / m with T = a / (g
      - a) + alpha; the gain stays gamma in [g - a, g + a] (widening 0).
    * ``"split"``: (k_t/m) r_x = (k_t/m) rho_x + (k_t/m) e8: the first part a disturbance
      |.| <= kappa (a / (g - a)) / m (|rho_x| = |a_x| / gamma <= a / (g - a)), the second
      part a change of the chain gain, gamma + k_t/m in [g - a - kappa/m, g + a + kappa/m]
      (widening kappa/m). Both are exact rewritings with proven bounds, so both are sound;
      "split" no longer multiplies kappa by alpha, and costs a wider gain interval.
    """
    if model == "tilt":
        return thrust_deviation * tilt_ratio_bound(acceleration, g, angle_limit) / mass, 0.0
    if model == "split":
        reference = tilt_ratio_bound(acceleration, g, 0.0)  # |rho_i| <= a / (g - a)
        return thrust_deviation * reference / mass, thrust_deviation / mass
    raise ValueError(f"thrust leak model must be one of {THRUST_LEAKS}, got {model!r}")


def ratio_acceleration_bound(acceleration: float, jerk: float, snap: float, g: float) -> float:
    """Bound of |d2rho/dt2| per axis for per-axis |a|, |j|, |s| bounds, 1/s^2.

    Term by term of :func:`reference_ratio_derivatives` with gamma >= g - a.
    """
    low = g - acceleration
    return (
        snap / low
        + 2.0 * jerk**2 / low**2
        + acceleration * snap / low**2
        + 2.0 * acceleration * jerk**2 / low**3
    )


@dataclass(frozen=True)
class RotorBudget:
    """What the rotors leave for the feedback on the certified set (all proven bounds).

    Attributes:
        tilt: T, per-axis bound of |r_i|.  rate: per-axis bound of |drho/dt|, 1/s.
        ratio_acceleration: per-axis bound of |d2rho/dt2|, 1/s^2.
        body_rate: bound of |(w_x, w_y)|_2, rad/s.
        thrust_low, thrust_high: the range of f_t on the set, N.
        yaw_torque: bound of |T_z|, N m.
        torque: the largest |T_x|, |T_y| every rotor fits at the thrust range, N m.
        feedback_limit: V, the largest per-axis |v_x|, |v_y| (1/s^2) that keeps
            |T_x|, |T_y| <= torque; <= 0 when nothing is left.
    """

    tilt: float
    rate: float
    ratio_acceleration: float
    body_rate: float
    thrust_low: float
    thrust_high: float
    yaw_torque: float
    torque: float
    feedback_limit: float

    def to_json(self) -> dict[str, float]:
        """As a JSON object (``notes.rotor_budget``)."""
        return {name: float(getattr(self, name)) for name in self.__dataclass_fields__}


def rotor_budget(
    acceleration: float,
    jerk: float,
    snap: float,
    angle_limit: float,
    rate_limit: float,
    thrust_deviation: float,
    law: RateLawParameters,
) -> RotorBudget:
    """The proven torque and thrust bounds on the certified set, and the feedback limit V.

    On the set |e7|, |e8| <= alpha (``angle_limit``), |e9|, |e10| <= beta (``rate_limit``),
    |k_t| <= kappa, per-axis |v| <= V and |w_z| <= Omega (``law.yaw_rate_limit``; it holds
    because dw_z = k_r (c - w_z) with |c| <= Omega for I_x = I_y, see notes.soundness):

    * |r_i| <= T = a / (g - a) + alpha, |r'_i| <= beta + R, so |r|_2 <= sqrt(2) T and
      |r'|_2 <= W := sqrt(2) (beta + R).
    * M = (I + r r') Q with Q the xy-projection of (b1, b2), whose singular values lie
      in [b3_z, 1] (the projection of the plane normal to b3): for a unit u normal to b3,
      u_z = -u_xy . r so P u = (I + r r') u_xy. Hence ||M^-1|| <= 1 / b3_z and
      |w_xy| = |b3_z M^-1 r'| <= |r'| <= W.
    * |db3_z/dt| = |w_y b1_z - w_x b2_z| <= |w_xy| sqrt(1 - b3_z^2) = |w_xy| b3_z |r|_2.
    * |dw_xy| <= |r''|_2 + 2 |db3_z/dt / b3_z| |r'|_2 + Omega |w_xy|
      <= sqrt(2) (D + V) + 2 sqrt(2) T W^2 + Omega W =: Lambda (D: d2rho/dt2 bound).
    * |T_x| <= Ix Lambda + |Iz - Iy| W Omega, |T_y| <= Iy Lambda + |Ix - Iz| W Omega,
      |T_z| <= 2 Iz k_r Omega + |Iy - Ix| W^2 / 2.
    * f_t in [m (g - a) - kappa, (m (g + a) + kappa) sqrt(1 + 2 T^2)] (1/b3_z =
      sqrt(1 + |r|^2)).
    * every squared rotor speed is f_t / 4b +- T_z / 4d +- T_{x|y} / 2bl: it lies in
      [0, w_max^2] when |T_{x|y}| <= 2bl min(f_low/4b - |T_z|/4d, w_max^2 - f_high/4b -
      |T_z|/4d) (``torque``); V is the largest feedback limit that keeps Lambda inside it.
    """
    s = law
    low = s.g - acceleration
    tilt = tilt_ratio_bound(acceleration, s.g, angle_limit)
    rate = ratio_rate_bound(acceleration, jerk, s.g)
    accel = ratio_acceleration_bound(acceleration, jerk, snap, s.g)
    W = math.sqrt(2.0) * (rate_limit + rate)
    omega = s.yaw_rate_limit
    thrust_low = s.mass * low - thrust_deviation
    thrust_high = (s.mass * (s.g + acceleration) + thrust_deviation) * math.sqrt(1 + 2 * tilt**2)
    yaw = 2.0 * s.Iz * s.yaw_rate_gain * omega + abs(s.Iy - s.Ix) * W * W / 2.0
    # Rounded outward, so that floating-point error never makes a bound too small.
    W, yaw = W * _ROUND_UP, yaw * _ROUND_UP
    thrust_low, thrust_high = thrust_low / _ROUND_UP, thrust_high * _ROUND_UP
    b, l, d = s.thrust_coefficient, s.arm_length, s.drag_coefficient
    share = min(
        thrust_low / (4 * b) - yaw / (4 * d),
        s.max_rotor_speed**2 - thrust_high / (4 * b) - yaw / (4 * d),
    )
    torque = 2.0 * b * l * share * (1.0 - 1e-6)
    lam = min(
        (torque - abs(s.Iz - s.Iy) * W * omega) / s.Ix,
        (torque - abs(s.Ix - s.Iz) * W * omega) / s.Iy,
    )
    limit = (lam - omega * W - 2.0 * math.sqrt(2.0) * tilt * W * W) / math.sqrt(2.0) - accel
    if thrust_low <= 0 or share <= 0:
        limit = min(limit, 0.0)
    return RotorBudget(tilt, rate, accel, W, thrust_low, thrust_high, yaw, torque, limit)


def state_from_error(
    error: np.ndarray,
    p_ref: np.ndarray,
    v_ref: np.ndarray,
    a_ref: np.ndarray,
    j_ref: np.ndarray,
    psi: np.ndarray,
    w_z: np.ndarray,
    g: float,
) -> np.ndarray:
    """Plant states (..., 12) with errors ``error`` (..., 10), yaw psi and body yaw rate w_z.

    The inverse of :func:`flat_rate_error` for a given yaw and yaw rate (which the errors
    do not see): b3 from the ratios, the ZYX angles from b3 and psi, (w_x, w_y) from the
    ratio rates, the Euler-angle rates from the body rates.
    """
    error = np.asarray(error, float)
    _, rho, rho_dot, _ = reference_ratio_derivatives(a_ref, j_ref, np.zeros_like(a_ref), g)
    r = np.stack([rho[..., 0] + error[..., 7], rho[..., 1] - error[..., 6]], axis=-1)
    r_dot = np.stack([rho_dot[..., 0] + error[..., 8], rho_dot[..., 1] - error[..., 9]], axis=-1)
    psi = np.broadcast_to(np.asarray(psi, float), r.shape[:-1])
    w_z = np.broadcast_to(np.asarray(w_z, float), r.shape[:-1])
    b3 = np.concatenate([r, np.ones((*r.shape[:-1], 1))], axis=-1)
    b3 = b3 / np.linalg.norm(b3, axis=-1, keepdims=True)
    cp, sp = np.cos(psi), np.sin(psi)
    x, y = cp * b3[..., 0] + sp * b3[..., 1], -sp * b3[..., 0] + cp * b3[..., 1]
    phi = -np.arcsin(np.clip(y, -1.0, 1.0))
    theta = np.arctan2(x, b3[..., 2])
    R = rotation(phi, theta, psi)
    b1, b2, c = R[..., :, 0], R[..., :, 1], R[..., 2, 2]
    M = np.stack([b1[..., :2] - r * b1[..., 2:3], b2[..., :2] - r * b2[..., 2:3]], axis=-1)
    steer = c[..., None] * np.linalg.solve(M, r_dot[..., None])[..., 0]  # (w_y, -w_x)
    w_x, w_y = -steer[..., 1], steer[..., 0]
    sf, cf, st, ct = np.sin(phi), np.cos(phi), np.sin(theta), np.cos(theta)
    theta_dot = cf * w_y - sf * w_z
    psi_dot = (sf * w_y + cf * w_z) / ct
    phi_dot = w_x + st * psi_dot
    state = np.empty((*r.shape[:-1], 12))
    state[..., 0:3] = np.asarray(p_ref, float) + error[..., 0:3]
    state[..., 6:9] = np.asarray(v_ref, float) + error[..., 3:6]
    state[..., 3], state[..., 4], state[..., 5] = phi, theta, psi
    state[..., 9], state[..., 10], state[..., 11] = phi_dot, theta_dot, psi_dot
    return state


def rigid_body_rates(state: np.ndarray, wrench: np.ndarray, wind: np.ndarray, law) -> np.ndarray:
    """d state / dt (..., 12) of the rigid body (Newton-Euler, ZYX angles), vectorized.

    The same equations as :func:`drake_codesign.systems.quadrotor.rigid_body_derivatives`
    (which the tests compare it with), for arrays.
    """
    state, wrench = np.asarray(state, float), np.asarray(wrench, float)
    R = rotation(state[..., 3], state[..., 4], state[..., 5])
    w = body_rates(state)
    inertia = np.array([law.Ix, law.Iy, law.Iz])
    dw = (wrench[..., 1:4] - np.cross(w, w * inertia)) / inertia
    phi, theta = state[..., 3], state[..., 4]
    phi_dot, theta_dot, psi_dot = state[..., 9], state[..., 10], state[..., 11]
    sf, cf, st, ct = np.sin(phi), np.cos(phi), np.sin(theta), np.cos(theta)
    bias = np.stack(
        [
            -psi_dot * theta_dot * ct,
            -theta_dot * phi_dot * sf + psi_dot * (phi_dot * cf * ct - theta_dot * sf * st),
            -theta_dot * phi_dot * cf - psi_dot * (phi_dot * sf * ct + theta_dot * cf * st),
        ],
        axis=-1,
    )
    u = dw - bias  # = E rpy_ddot, E = [[1, 0, -st], [0, cf, sf ct], [0, -sf, cf ct]]
    psi_ddot = (sf * u[..., 1] + cf * u[..., 2]) / ct
    theta_ddot = cf * u[..., 1] - sf * u[..., 2]
    phi_ddot = u[..., 0] + st * psi_ddot
    out = np.empty_like(state)
    out[..., 0:3] = state[..., 6:9]
    out[..., 3:6] = state[..., 9:12]
    accel = wrench[..., 0:1] / law.mass * R[..., :, 2] + np.asarray(wind, float)
    accel[..., 2] -= law.g
    out[..., 6:9] = accel
    out[..., 9], out[..., 10], out[..., 11] = phi_ddot, theta_ddot, psi_ddot
    return out


def law_from_certificate(certificate, source: str) -> RateLawParameters:
    """``notes.rate_law`` of a flat-rate certificate; InputError naming the key if bad."""
    data = certificate.notes.get("rate_law")
    if not isinstance(data, dict):
        raise InputError(source, "notes.rate_law", "a flat-rate certificate needs its rate law")
    try:
        law = RateLawParameters.from_json(data)
    except KeyError as error:
        raise InputError(source, f"notes.rate_law.{error.args[0]}", "unknown key") from None
    except (TypeError, ValueError) as error:
        raise InputError(source, "notes.rate_law", str(error)) from None
    a = certificate.assumptions
    if (law.mass, law.Ix, law.Iy, law.g) != (a.mass, a.Ix, a.Iy, a.g):
        raise InputError(source, "notes.rate_law", "mass, Ix, Iy, g differ from the assumptions")
    return law
