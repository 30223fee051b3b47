"""The flight computer's sampled law compiled with numba: one kernel call per sample.

The Python law (:class:`~.tracking_controller.ClippedController`,
:func:`~.attitude_loop.attitude_wrench`, :func:`~.mixer.mix`, :class:`~.attitude_loop.RateLaw`)
is the reference; these kernels are the same formulas, written in the same operation order
on the same IEEE doubles, compiled by numba with ``fastmath=False`` (LLVM then neither
contracts a product and a sum into an FMA nor reorders a sum) and numba's default
``error_model="python"`` (a division by zero raises ``ZeroDivisionError``, as in Python).
``math.cos``, ``sin``, ``tan`` and ``atan2`` call the C library's functions, as Python's
``math`` does; ``math.hypot`` does not (CPython computes it itself, and the C library's
``hypot``, which numba calls, differed from it in the last bit for about 1 pair in 1000:
measured), so :func:`_hypot` is CPython 3.11's algorithm written out.
tests/test_systems_compiled_law.py checks the kernels against the Python law bit for bit at
random states (clips and clamps included) and in flights, tests/test_sim_golden.py the
recorded flights. The formulas are written twice on purpose: numba compiles none of the
Python law's functions (they take lists and parameter objects), and the Python law stays
the reference the kernels are tested against.

A kernel reads the plant state (12,), the reference (12,) and, for flat-rate, the snap (3,)
as the numpy arrays the ports give, and writes the flight computer's held group
(:data:`~.flight_computer.HELD_ROWS`, its mutable view inside the update) in place: the
command (3,), rotor speeds (4,), Drake's rotor inputs (4,) and the two counters. The
certificate's and the vehicle's numbers are arrays built once per system
(:class:`LawArrays`): no Python object is touched inside a kernel.

Compiled code is cached on disk (``cache=True``): in ``__pycache__`` next to this file,
or, when that directory is not writable, in numba's user-wide cache directory
(``NUMBA_CACHE_DIR`` sets another).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from drake_codesign.control.certificate import CONTROLLER_OUTPUTS, Certificate
from drake_codesign.control.modes import MODES
from drake_codesign.systems.flight_computer import COMPILED_VARIABLES
from drake_codesign.systems.parameters import AttitudeLoopGains, QuadrotorParameters

# Rows of LawArrays.constants (module globals: numba compiles them in as constants).
_IX, _IY, _IZ, _B, _L, _D, _LIMIT = 0, 1, 2, 3, 4, 5, 6
"""The simulated UAV: inertias (kg m^2), thrust and drag coefficients, arm (m), w_max^2."""
_RATE_GAIN, _YAW_GAIN, _YAW_RATE_GAIN = 7, 8, 9
"""The attitude loop's gains (:class:`~.parameters.AttitudeLoopGains`)."""
_G, _MASS = 10, 11
"""The certificate's assumed g (m/s^2) and mass (kg), for its variables (flat-rate: its
rate law's)."""
_LOW, _HIGH = 12, 13
"""Input bound k: [_LOW + 2 k] and [_HIGH + 2 k]."""
_VARIABLES = 18
"""Which variables (:data:`VARIABLE_KINDS`), as a float."""
_LAW_IX, _LAW_IY, _LAW_IZ = 19, 20, 21
_YAW_RATE_LIMIT, _YAW_ANGLE_GAIN, _LAW_YAW_RATE_GAIN = 22, 23, 24
"""Flat-rate only: the rate law's inertias and yaw loop (``notes.rate_law``)."""
_SIZE = 25

VARIABLE_KINDS = {name: float(i) for i, name in enumerate(COMPILED_VARIABLES)}
"""The index of each 8-state mode whose controller variables the kernels compute."""
_PAPER, _IMPROVED = VARIABLE_KINDS["paper"], VARIABLE_KINDS["improved"]

_COMMAND, _SPEEDS, _INPUTS, _SATURATIONS, _CLAMPS = 0, 3, 7, 11, 12
"""The first row of each part of the held group (flight_computer.HELD_ROWS; a test checks)."""
_CLAMP_TOLERANCE = 1e-9  # mixer.CLAMP_TOLERANCE (a test checks they are equal)
_DBL_MIN = 2.2250738585072014e-308


_OPTIONS = {"fastmath": False, "error_model": "python"}
"""numba's defaults, stated: IEEE arithmetic as written, Python's ZeroDivisionError."""


def _compiled(function):
    """``njit`` with the disk cache, or without it where numba finds no writable cache
    directory (it then refuses ``cache=True`` at import): compiled in every process."""
    try:
        return njit(cache=True, **_OPTIONS)(function)
    except RuntimeError:  # "cannot cache function ...: no locator available for file ..."
        return njit(**_OPTIONS)(function)


@dataclass(frozen=True)
class LawArrays:
    """The numbers of one flight computer's law, as the kernels' arrays.

    Attributes:
        factors: (n_monomials, max_degree) int64: each monomial of the certificate's merged
            polynomial table (:class:`~.tracking_controller.CompiledPolynomials`, its order)
            as the indices of its variable factors, left to right, padded with -1.
        coefficients: (3, n_monomials) its coefficients, one row per controller output.
        constants: (25,) the vehicle's, the gains' and the certificate's numbers (rows
            named in this module).
        n_variables: the certificate's number of variables.
    """

    factors: np.ndarray
    coefficients: np.ndarray
    constants: np.ndarray
    n_variables: int


def law_arrays(
    certificate: Certificate, parameters: QuadrotorParameters, gains: AttitudeLoopGains
) -> LawArrays:
    """The kernels' arrays for ``certificate`` flown on ``parameters`` with ``gains``."""
    from drake_codesign.systems.tracking_controller import merged_monomials

    monomials, coefficients = merged_monomials(
        [certificate.controller[name] for name in CONTROLLER_OUTPUTS]
    )
    degree = max([sum(exponents) for exponents in monomials] + [1])
    factors = np.full((len(monomials), degree), -1, dtype=np.int64)
    for i, exponents in enumerate(monomials):
        row = [j for j, e in enumerate(exponents) for _ in range(e)]
        factors[i, : len(row)] = row
    p, assumed = parameters, certificate.assumptions
    values = {
        _IX: p.Ix, _IY: p.Iy, _IZ: p.Iz, _B: p.thrust_coefficient, _L: p.arm_length,
        _D: p.drag_coefficient, _LIMIT: p.max_rotor_speed**2,  # the same power as mix's
        _RATE_GAIN: gains.rate_gain, _YAW_GAIN: gains.yaw_gain,
        _YAW_RATE_GAIN: gains.yaw_rate_gain, _G: assumed.g, _MASS: assumed.mass,
    }  # fmt: skip
    for k in range(3):
        values[_LOW + 2 * k] = assumed.input_lower[k]
        values[_HIGH + 2 * k] = assumed.input_upper[k]
    if MODES[certificate.mode].rigid_body:
        from drake_codesign.control.flat_rate import law_from_certificate

        law = law_from_certificate(certificate, "certificate")
        values.update({
            _G: law.g, _MASS: law.mass, _LAW_IX: law.Ix, _LAW_IY: law.Iy, _LAW_IZ: law.Iz,
            _YAW_RATE_LIMIT: law.yaw_rate_limit, _YAW_ANGLE_GAIN: law.yaw_angle_gain,
            _LAW_YAW_RATE_GAIN: law.yaw_rate_gain,
        })  # fmt: skip
    else:
        values[_VARIABLES] = VARIABLE_KINDS[certificate.mode]
    constants = np.zeros(_SIZE)
    for row, value in values.items():
        constants[row] = value
    n_variables = len(monomials[0]) if monomials else len(MODES[certificate.mode].variables)
    return LawArrays(factors, np.ascontiguousarray(coefficients), constants, n_variables)


# --- the law's parts (the Python functions they mirror in brackets) --------------------------


@_compiled
def _polynomials(z, factors, coefficients):
    """The three polynomials at z (CompiledPolynomials.evaluate: each monomial's product left to
    right, then 0.0 + c_0 m_0 + c_1 m_1 + ... per polynomial, every monomial included)."""
    u_0, u_1, u_2 = 0.0, 0.0, 0.0
    for i in range(factors.shape[0]):
        m = 1.0  # 1.0 * x == x exactly: the product of the factors alone
        for j in range(factors.shape[1]):
            f = factors[i, j]
            if f < 0:
                break
            m = m * z[f]
        u_0 = u_0 + coefficients[0, i] * m
        u_1 = u_1 + coefficients[1, i] * m
        u_2 = u_2 + coefficients[2, i] * m
    return u_0, u_1, u_2


@_compiled
def _clip(u, low, high):
    """(clip3's entry) u clipped to [low, high], NaN unclipped."""
    return low if u < low else high if u > high else u


@_compiled
def _clip3(u_0, u_1, u_2, constants):
    """(clip3) the command clipped to the certificate's bounds, and whether any entry was."""
    c_0 = _clip(u_0, constants[_LOW], constants[_HIGH])
    c_1 = _clip(u_1, constants[_LOW + 2], constants[_HIGH + 2])
    c_2 = _clip(u_2, constants[_LOW + 4], constants[_HIGH + 4])
    clipped = (  # clip3's list comparison: an unclipped entry is the same float object
        u_0 < constants[_LOW]
        or u_0 > constants[_HIGH]
        or u_1 < constants[_LOW + 2]
        or u_1 > constants[_HIGH + 2]
        or u_2 < constants[_LOW + 4]
        or u_2 > constants[_HIGH + 4]
    )
    return c_0, c_1, c_2, clipped


@_compiled
def _two_sum(a, b):
    """(CPython's dl_fast_sum) a + b as (hi, lo), exactly, for |a| >= |b|."""
    hi = a + b
    lo = (a - hi) + b
    return hi, lo


@_compiled
def _split(x):
    """(CPython's dl_split) Veltkamp's split of x into two 26-bit halves."""
    t = x * 134217729.0
    hi = t - (t - x)
    return hi, x - hi


@_compiled
def _two_product(x, y):
    """(CPython's dl_mul) x * y as (hi, lo), exactly (Dekker's product, no FMA)."""
    x_hi, x_lo = _split(x)
    y_hi, y_lo = _split(y)
    p = x_hi * y_hi
    q = x_hi * y_lo + x_lo * y_hi
    z = p + q
    zz = p - z + q + x_lo * y_lo
    return z, zz


@_compiled
def _hypot(x, y):
    """``math.hypot(x, y)`` as CPython 3.11 computes it (Modules/mathmodule.c, vector_norm:
    scaled, lossless squares and sum, one differential correction), for finite x, y."""
    x, y = abs(x), abs(y)
    largest = x if x > y else y
    if largest == 0.0:
        return largest
    if math.isnan(x) or math.isnan(y):
        return math.nan
    _, exponent = math.frexp(largest)
    if exponent < -1023:  # subnormal: scaled up first (as CPython's recursion)
        return _DBL_MIN * _hypot(x / _DBL_MIN, y / _DBL_MIN)
    scale = math.ldexp(1.0, -exponent)
    csum, frac_1, frac_2 = 1.0, 0.0, 0.0
    for value in (x, y):
        scaled = value * scale
        hi, lo = _two_product(scaled, scaled)
        csum, low = _two_sum(csum, hi)
        frac_1 += lo
        frac_2 += low
    h = math.sqrt(csum - 1.0 + (frac_1 + frac_2))
    hi, lo = _two_product(-h, h)
    csum, low = _two_sum(csum, hi)
    frac_1 += lo
    frac_2 += low
    correction = csum - 1.0 + (frac_1 + frac_2)
    h += correction / (2.0 * h)
    return h / scale


@_compiled
def _variables(state, reference, constants, n_variables):
    """(the modes' scalar_variables) the controller variables (n_variables,) of the plant
    ``state`` (12,) (its 8-state [p, v, phi, theta] = state[0, 1, 2, 6, 7, 8, 3, 4]) and
    the reference (12,), for the mode constants[_VARIABLES] (:data:`VARIABLE_KINDS`)."""
    z = np.empty(n_variables)
    z[0] = state[0] - reference[0]  # scalar_state_error
    z[1] = state[1] - reference[1]
    z[2] = state[2] - reference[2]
    z[3] = state[6] - reference[3]
    z[4] = state[7] - reference[4]
    z[5] = state[8] - reference[5]
    phi, theta = state[3], state[4]
    kind = constants[_VARIABLES]
    if kind == _PAPER:
        z[6] = phi
        z[7] = theta
    elif kind == _IMPROVED:
        ax, ay, az = reference[6], reference[7], reference[8] + constants[_G]
        jx, jy, jz = reference[9], reference[10], reference[11]
        horizontal_sq = ax * ax + az * az
        horizontal = math.sqrt(horizontal_sq)
        z[6] = phi - math.atan2(-ay, _hypot(ax, az))
        z[7] = theta - math.atan2(ax, az)
        z[8] = constants[_MASS] * math.sqrt(ax * ax + ay * ay + az * az)
        horizontal_rate = (ax * jx + az * jz) / horizontal
        z[9] = (-jy * horizontal + ay * horizontal_rate) / (ay * ay + horizontal_sq)
        z[10] = (az * jx - ax * jz) / horizontal_sq
    else:  # flat
        g, m = constants[_G], constants[_MASS]
        ax, ay, gamma = reference[6], reference[7], reference[8] + g
        jx, jy, jz = reference[9], reference[10], reference[11]
        cos_phi, cos_theta = math.cos(phi), math.cos(theta)
        tan_theta = math.tan(theta)
        z[6] = math.tan(phi) / cos_theta + ay / gamma
        z[7] = tan_theta - ax / gamma
        z[8] = m * gamma
        z[9] = (jx * gamma - ax * jz) / (gamma * gamma)
        z[10] = (jy * gamma - ay * jz) / (gamma * gamma)
        z[11] = 1.0 / (cos_phi * cos_theta)
        z[12] = cos_theta * cos_theta
        z[13] = cos_phi * cos_phi * cos_theta
        z[14] = math.sin(phi) * cos_phi * tan_theta
    return z


@_compiled
def _command(state, reference, factors, coefficients, constants, n_variables):
    """(ClippedController.__call__) the clipped command (3 floats) and whether clipped."""
    z = _variables(state, reference, constants, n_variables)
    u_0, u_1, u_2 = _polynomials(z, factors, coefficients)
    return _clip3(u_0, u_1, u_2, constants)


@_compiled
def _attitude_wrench(state, thrust, u_x, u_y, constants):
    """(attitude_wrench) the wrench [f_t, T_x, T_y, T_z] for the plant state and command."""
    phi, theta, psi = state[3], state[4], state[5]
    phi_dot, theta_dot, psi_dot = state[9], state[10], state[11]
    Ix, Iy, Iz = constants[_IX], constants[_IY], constants[_IZ]
    phi_ddot = constants[_RATE_GAIN] * (u_x / Ix - phi_dot)
    theta_ddot = constants[_RATE_GAIN] * (u_y / Iy - theta_dot)
    psi_ddot = -constants[_YAW_GAIN] * psi - constants[_YAW_RATE_GAIN] * psi_dot
    c_phi, s_phi, c_theta, s_theta = math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta)
    bias_0 = -psi_dot * theta_dot * c_theta
    bias_1 = -theta_dot * phi_dot * s_phi + psi_dot * (
        phi_dot * c_phi * c_theta - theta_dot * s_phi * s_theta
    )
    bias_2 = -theta_dot * phi_dot * c_phi - psi_dot * (
        phi_dot * s_phi * c_theta + theta_dot * c_phi * s_theta
    )
    w_dot_0 = phi_ddot - s_theta * psi_ddot + bias_0
    w_dot_1 = c_phi * theta_ddot + s_phi * c_theta * psi_ddot + bias_1
    w_dot_2 = -s_phi * theta_ddot + c_phi * c_theta * psi_ddot + bias_2
    w_0 = phi_dot - s_theta * psi_dot
    w_1 = c_phi * theta_dot + s_phi * c_theta * psi_dot
    w_2 = -s_phi * theta_dot + c_phi * c_theta * psi_dot
    h_0, h_1, h_2 = Ix * w_0, Iy * w_1, Iz * w_2
    return (
        thrust,
        Ix * w_dot_0 + (w_1 * h_2 - w_2 * h_1),
        Iy * w_dot_1 + (w_2 * h_0 - w_0 * h_2),
        Iz * w_dot_2 + (w_0 * h_1 - w_1 * h_0),
    )


@_compiled
def _squared_speeds(thrust, torque_x, torque_y, torque_z, constants):
    """(squared_rotor_speeds) the exact squared speeds s1..s4 of the wrench, unclamped."""
    b, l, d = constants[_B], constants[_L], constants[_D]
    pair_13 = 0.5 * (thrust / b - torque_z / d)
    pair_24 = 0.5 * (thrust / b + torque_z / d)
    return (
        0.5 * (pair_13 - torque_x / (b * l)),
        0.5 * (pair_24 - torque_y / (b * l)),
        0.5 * (pair_13 + torque_x / (b * l)),
        0.5 * (pair_24 + torque_y / (b * l)),
    )


@_compiled
def _largest_tilt_scale(base, tilt, limit):
    """(mixer._largest_tilt_scale)"""
    scale = 1.0
    for d in tilt:
        bound = (limit - base) / d if d > 0.0 else -base / d if d < 0.0 else 1.0
        if bound < scale:
            scale = bound
    return 0.0 if scale < 0.0 else scale


@_compiled
def _largest_yaw_scale(base, tilt, yaw, tilt_scale, limit):
    """(mixer._largest_yaw_scale) the largest yaw factor, or -1.0 for None."""
    low, high = 0.0, 1.0
    for i in range(4):
        start = base + tilt_scale * tilt[i]
        d = yaw[i]
        if d == 0.0:
            if start < 0.0 or start > limit:
                return -1.0
            continue
        first, second = -start / d, (limit - start) / d
        if first > second:
            first, second = second, first
        if first > low:
            low = first
        if second < high:
            high = second
    return -1.0 if low > high else high


@_compiled
def _mix(thrust, torque_x, torque_y, torque_z, constants):
    """(mix) the rotor speeds w1..w4 (rad/s) realizing the wrench, and whether clamped."""
    limit = constants[_LIMIT]
    s1, s2, s3, s4 = _squared_speeds(thrust, torque_x, torque_y, torque_z, constants)
    if 0.0 <= s1 <= limit and 0.0 <= s2 <= limit and 0.0 <= s3 <= limit and 0.0 <= s4 <= limit:
        return math.sqrt(s1), math.sqrt(s2), math.sqrt(s3), math.sqrt(s4), False
    b = constants[_B]
    max_thrust = 4.0 * b * limit
    realizable_thrust = 0.0 if thrust < 0.0 else max_thrust if thrust > max_thrust else thrust
    base = 0.25 * (realizable_thrust / b)
    tilt = _squared_speeds(0.0, torque_x, torque_y, 0.0, constants)
    yaw = _squared_speeds(0.0, 0.0, 0.0, torque_z, constants)
    tilt_scale = 1.0
    yaw_scale = _largest_yaw_scale(base, tilt, yaw, 1.0, limit)
    if yaw_scale < 0.0:  # None
        low, high = _largest_tilt_scale(base, tilt, limit), 1.0
        for _ in range(30):
            middle = 0.5 * (low + high)
            if _largest_yaw_scale(base, tilt, yaw, middle, limit) < 0.0:
                high = middle
            else:
                low = middle
        tilt_scale = low
        yaw_scale = _largest_yaw_scale(base, tilt, yaw, low, limit)
        if yaw_scale < 0.0:  # `... or 0.0`
            yaw_scale = 0.0
    w = np.empty(4)
    for i in range(4):
        value = base + tilt_scale * tilt[i] + yaw_scale * yaw[i]
        value = 0.0 if value < 0.0 else limit if value > limit else value
        w[i] = math.sqrt(value)
    clamped = (
        realizable_thrust != thrust
        or tilt_scale < 1.0 - _CLAMP_TOLERANCE
        or yaw_scale < 1.0 - _CLAMP_TOLERANCE
    )
    return w[0], w[1], w[2], w[3], clamped


@_compiled
def _hold_speeds(held, w1, w2, w3, w4, clamped):
    """Writes the rotor speeds, Drake's rotor inputs (drake_rotor_inputs) and the clamp count."""
    held[_SPEEDS], held[_SPEEDS + 1], held[_SPEEDS + 2], held[_SPEEDS + 3] = w1, w2, w3, w4
    held[_INPUTS], held[_INPUTS + 1] = w2 * w2, w3 * w3
    held[_INPUTS + 2], held[_INPUTS + 3] = w4 * w4, w1 * w1
    if clamped:
        held[_CLAMPS] += 1.0


@_compiled
def _hold_command(held, c_0, c_1, c_2, clipped):
    """Writes the command and the saturation count."""
    held[_COMMAND], held[_COMMAND + 1], held[_COMMAND + 2] = c_0, c_1, c_2
    if clipped:
        held[_SATURATIONS] += 1.0


# --- the kernels: one call per sample ---------------------------------------------------------


@_compiled
def sample(state, reference, held, factors, coefficients, constants, n_variables):
    """FlightComputer._sample: speeds from the held command, then the new command, held."""
    wrench = _attitude_wrench(
        state, held[_COMMAND], held[_COMMAND + 1], held[_COMMAND + 2], constants
    )
    w1, w2, w3, w4, clamped = _mix(wrench[0], wrench[1], wrench[2], wrench[3], constants)
    c_0, c_1, c_2, clipped = _command(
        state, reference, factors, coefficients, constants, n_variables
    )
    _hold_command(held, c_0, c_1, c_2, clipped)
    _hold_speeds(held, w1, w2, w3, w4, clamped)


@_compiled
def sample_command(state, reference, held, factors, coefficients, constants, n_variables, count):
    """FlightComputer._sample_controller (``count``) and _initialize (not counted)."""
    c_0, c_1, c_2, clipped = _command(
        state, reference, factors, coefficients, constants, n_variables
    )
    _hold_command(held, c_0, c_1, c_2, clipped and count)


@_compiled
def sample_speeds(state, command, held, constants):
    """FlightComputer._sample_mixer: the speeds for the ``command`` (3,) held before."""
    wrench = _attitude_wrench(state, command[0], command[1], command[2], constants)
    w1, w2, w3, w4, clamped = _mix(wrench[0], wrench[1], wrench[2], wrench[3], constants)
    _hold_speeds(held, w1, w2, w3, w4, clamped)


@_compiled
def sample_rate_law(state, reference, snap, held, factors, coefficients, constants):
    """FlightComputer._sample_rate_law (RateLaw.__call__, then the mixer), held."""
    c = constants
    phi, theta, psi = state[3], state[4], state[5]
    phi_dot, theta_dot, psi_dot = state[9], state[10], state[11]
    cf, sf, ct, st = math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    b1x, b1y, b1z = cp * ct, sp * ct, -st
    b2x, b2y, b2z = cp * st * sf - sp * cf, sp * st * sf + cp * cf, ct * sf
    b3x, b3y, cz = cp * st * cf + sp * sf, sp * st * cf - cp * sf, ct * cf
    wx = phi_dot - st * psi_dot
    wy = cf * theta_dot + sf * ct * psi_dot
    wz = -sf * theta_dot + cf * ct * psi_dot
    rx, ry = b3x / cz, b3y / cz
    m00, m01 = b1x - rx * b1z, b2x - rx * b2z
    m10, m11 = b1y - ry * b1z, b2y - ry * b2z
    rdx, rdy = (m00 * wy - m01 * wx) / cz, (m10 * wy - m11 * wx) / cz
    c_dot = wy * b1z - wx * b2z
    ax, ay, az, jx, jy, jz = (
        reference[6],
        reference[7],
        reference[8],
        reference[9],
        reference[10],
        reference[11],
    )
    sx, sy, sz = snap[0], snap[1], snap[2]
    G = az + c[_G]
    G2, G3 = G * G, G * G * G
    rate_x, rate_y = jx / G - ax * jz / G2, jy / G - ay * jz / G2
    accel_x = sx / G - 2.0 * jx * jz / G2 - ax * sz / G2 + 2.0 * ax * jz * jz / G3
    accel_y = sy / G - 2.0 * jy * jz / G2 - ay * sz / G2 + 2.0 * ay * jz * jz / G3
    error = np.empty(10)
    for i in range(3):
        error[i] = state[i] - reference[i]
        error[3 + i] = state[6 + i] - reference[3 + i]
    error[6] = ay / G - ry
    error[7] = rx - ax / G
    error[8] = rdx - rate_x
    error[9] = rate_y - rdy
    u_0, u_1, u_2 = _polynomials(error, factors, coefficients)
    k_t, v_x, v_y, clipped = _clip3(u_0, u_1, u_2, c)
    thrust = (c[_MASS] * G + k_t) / cz
    scale = 2.0 * c_dot / cz
    hx, hy = accel_x + v_y + scale * rdx, accel_y - v_x + scale * rdy
    det = m00 * m11 - m01 * m10
    q0, q1 = cz * (m11 * hx - m01 * hy) / det, cz * (m00 * hy - m10 * hx) / det
    dwy, dwx = q0 - wx * wz, wy * wz - q1
    omega = c[_YAW_RATE_LIMIT]
    command = -c[_YAW_ANGLE_GAIN] * psi
    command = -omega if command < -omega else omega if command > omega else command
    dwz = c[_LAW_YAW_RATE_GAIN] * (command - wz)
    Ix, Iy, Iz = c[_LAW_IX], c[_LAW_IY], c[_LAW_IZ]
    w1, w2, w3, w4, clamped = _mix(
        thrust,
        Ix * dwx + (Iz - Iy) * wy * wz,
        Iy * dwy + (Ix - Iz) * wz * wx,
        Iz * dwz + (Iy - Ix) * wx * wy,
        c,
    )
    _hold_command(held, k_t, v_x, v_y, clipped)
    _hold_speeds(held, w1, w2, w3, w4, clamped)
