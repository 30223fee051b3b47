"""Independent adversarial audit of a flat-rate certificate (issue 12) on the true rigid body.

Written without :mod:`drake_codesign.control.verify_rate` or the flat-rate formulas of
:mod:`drake_codesign.control.flat_rate`: the rotation, the thrust-direction ratios, their
rates (finite differences of the rotation along the Euler-angle rates) and the inverse
map from errors to plant states are this script's own. What it takes from the package is
the certificate (V's parts, the controller, the assumptions, ``notes.rate_law``), the law
that flies (:class:`~drake_codesign.systems.attitude_loop.RateLaw`, the system under
test), the mixer (:func:`~drake_codesign.systems.mixer.mix`) and the plant
(:func:`~drake_codesign.systems.quadrotor.rigid_body_derivatives`, and the Drake
``QuadrotorPlant`` systems for spot checks and flights).

Two parts:

* ``points``: on the boundary of the certified set (one block on its ellipsoid, the
  others inside), references with |a|, |j|, |s| in their boxes, any yaw, |w_z| <= Omega,
  the worst wind vertex: dV_k/dt of the active block by a central difference of the
  certificate's own V along the plant's derivative (wrench -> mixer -> rotor speeds ->
  rotor wrench -> rigid body), the mixer's clamp, the feedback clip. Random samples, then
  Nelder-Mead from the worst ones (maximizing dV/dt, minimizing the rotor margin).
* ``flights``: closed-loop flights of the rotor-level Diagram (FlightComputer at 100 Hz
  and, for comparison, at 1 kHz; Drake's error-controlled RK3 at 1e-9, so the integrator
  is not the gap) from the worst boundary points, with an adversarial bang-bang snap
  reference inside the certified a/j/s boxes and a switching wind at the wind bound:
  max V/eta on a 1 ms log, mixer clamps, feedback clips.

Sampling can refute a certificate, never prove it. Prints tables; exit 0 always (it
reports, it does not judge).
"""

from __future__ import annotations

import argparse
import math
import time
from fractions import Fraction

import numpy as np
from pydrake.polynomial import Polynomial
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import TrajectorySource, VectorLogSink
from pydrake.trajectories import PiecewisePolynomial
from scipy.optimize import minimize

from drake_codesign.control.certificate import CONTROLLER_OUTPUTS, Certificate, shipped_certificates
from drake_codesign.control.polynomial import polynomial_parts
from drake_codesign.pipeline import load_certificate
from drake_codesign.systems.attitude_loop import RateLaw
from drake_codesign.systems.flight_computer import FlightComputer
from drake_codesign.systems.mixer import mix, squared_rotor_speeds
from drake_codesign.systems.parameters import (
    AttitudeLoopGains,
    ControlTiming,
    QuadrotorParameters,
)
from drake_codesign.systems.quadrotor import QuadrotorPlant, rigid_body_derivatives, rotor_wrench

_H = 1e-6  # s, central difference along the flow
_FD = 1e-6  # rad, finite difference of the rotation


# --- geometry (this script's own) ---------------------------------------------------------


def _rot(phi: float, theta: float, psi: float) -> np.ndarray:
    """Rz(psi) Ry(theta) Rx(phi) as a product of elementary rotations (3, 3)."""
    c, s = math.cos, math.sin
    Rx = np.array([[1, 0, 0], [0, c(phi), -s(phi)], [0, s(phi), c(phi)]])
    Ry = np.array([[c(theta), 0, s(theta)], [0, 1, 0], [-s(theta), 0, c(theta)]])
    Rz = np.array([[c(psi), -s(psi), 0], [s(psi), c(psi), 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def _ratios(angles) -> np.ndarray:
    """b3_xy / b3_z (2,)."""
    b3 = _rot(*angles)[:, 2]
    return b3[:2] / b3[2]


def _kinematics(angles) -> tuple[np.ndarray, np.ndarray]:
    """(J (2, 3): d ratios / d angles, E (3, 3): body rate per unit Euler-angle rate)."""
    angles = np.asarray(angles, float)
    R = _rot(*angles)
    J = np.zeros((2, 3))
    E = np.zeros((3, 3))
    for i in range(3):
        step = np.zeros(3)
        step[i] = _FD
        J[:, i] = (_ratios(angles + step) - _ratios(angles - step)) / (2 * _FD)
        dR = (_rot(*(angles + step)) - _rot(*(angles - step))) / (2 * _FD)
        W = R.T @ dR  # skew: hat(w)
        E[:, i] = [W[2, 1], W[0, 2], W[1, 0]]
    return J, E


def _reference_ratios(a, j, g):
    """(rho (2,), drho/dt (2,)) of planned acceleration a (3,) and jerk j (3,)."""
    G = g + a[2]
    return a[:2] / G, j[:2] / G - a[:2] * j[2] / G**2


def errors(state, p_ref, v_ref, a, j, g) -> np.ndarray:
    """e1..e10 (10,) of a plant state (12,) (the certificate's variables, its notes)."""
    angles, rates = state[3:6], state[9:12]
    J, _ = _kinematics(angles)
    r, r_dot = _ratios(angles), J @ rates
    rho, rho_dot = _reference_ratios(a, j, g)
    e = np.empty(10)
    e[0:3] = state[0:3] - p_ref
    e[3:6] = state[6:9] - v_ref
    e[6], e[7] = rho[1] - r[1], r[0] - rho[0]
    e[8], e[9] = r_dot[0] - rho_dot[0], rho_dot[1] - r_dot[1]
    return e


def state_of(e, a, j, psi, w_z, g) -> np.ndarray:
    """A plant state (12,) with errors e (10,) against a reference at p = v = 0."""
    rho, rho_dot = _reference_ratios(a, j, g)
    r = np.array([rho[0] + e[7], rho[1] - e[6]])
    r_dot = np.array([rho_dot[0] + e[8], rho_dot[1] - e[9]])
    b3 = np.array([r[0], r[1], 1.0]) / math.sqrt(1 + r @ r)
    u = _rot(0.0, 0.0, -psi) @ b3  # = Ry(theta) Rx(phi) e_z
    phi, theta = -math.asin(u[1]), math.atan2(u[0], u[2])
    J, E = _kinematics((phi, theta, psi))
    rates = np.linalg.solve(np.vstack([J, E[2]]), np.array([r_dot[0], r_dot[1], w_z]))
    state = np.zeros(12)
    state[0:3], state[6:9] = e[0:3], e[3:6]
    state[3:6], state[9:12] = (phi, theta, psi), rates
    return state


# --- the certificate ------------------------------------------------------------------------


class Audit:
    """The certificate, its law and its plant."""

    def __init__(self, name: str):
        self.certificate = c = load_certificate(name)
        law = c.notes["rate_law"]
        self.params = QuadrotorParameters(**{k: law[k] for k in (
            "mass", "Ix", "Iy", "Iz", "g", "thrust_coefficient", "arm_length",
            "drag_coefficient", "max_rotor_speed")})  # fmt: skip
        self.omega = law["yaw_rate_limit"]
        self.law = RateLaw(c, self.params)
        self.parts = polynomial_parts(c.V)
        self.eta = c.eta
        self.supports, self.P = [], []
        for part in self.parts:
            support = np.flatnonzero(part.exponents.sum(axis=0) > 0)
            P = np.zeros((len(support), len(support)))
            for row, coef in zip(part.exponents, part.coefficients, strict=True):
                idx = [list(support).index(i) for i in np.repeat(np.arange(10), row)]
                if idx[0] == idx[1]:
                    P[idx[0], idx[0]] += coef
                else:
                    P[idx[0], idx[1]] += coef / 2
                    P[idx[1], idx[0]] += coef / 2
            self.supports.append(support)
            self.P.append(P / c.eta)
        a = c.assumptions
        self.box = np.array([a.acceleration, a.jerk, a.snap])
        self.wind = a.wind
        self.lower, self.upper = np.array(a.input_lower), np.array(a.input_upper)
        self.winds = np.array(np.meshgrid(*[[-1.0, 1.0]] * 3)).reshape(3, -1).T * a.wind

    def values(self, e) -> np.ndarray:
        """V_k / eta (n_blocks,) at e (10,)."""
        return np.array([float(p(e)) for p in self.parts]) / self.eta

    def wrench(self, state, a, j, s):
        """(feedback (3,), clipped, wrench (4,)) of the law that flies (reference at p = v = 0)."""
        reference = np.concatenate([np.zeros(6), a, j]).tolist()
        feedback, clipped, wrench = self.law(state.tolist(), reference, list(s))
        return np.array(feedback), clipped, np.array(wrench)

    def evaluate(self, e, a, j, s, psi, w_z, active: int):
        """dV_k/dt (worst wind), rotor margin (fraction of w_max^2), feedback margin,
        clamped, raw feedback (3,)."""
        g = self.params.g
        state = state_of(e, a, j, psi, w_z, g)
        check = errors(state, np.zeros(3), np.zeros(3), a, j, g)
        if np.abs(check - e).max() > 1e-6:
            raise RuntimeError(f"state map inconsistent: {np.abs(check - e).max():.2e}")
        raw = np.array([float(self.certificate.controller[k](e)) for k in CONTROLLER_OUTPUTS])
        _, clipped, wrench = self.wrench(state, a, j, s)
        squared = np.array(squared_rotor_speeds(wrench.tolist(), self.params))
        limit = self.params.max_rotor_speed**2
        rotor = float(np.minimum(squared, limit - squared).min() / limit)
        speeds, clamped = mix(wrench.tolist(), self.params)
        thrust, *torques = rotor_wrench(speeds, self.params)
        calm_wind = [0.0, 0.0, 0.0]
        flow = rigid_body_derivatives(
            state.tolist(), thrust, torques, calm_wind, self.params, sin=math.sin, cos=math.cos
        )
        flow = np.array(flow)

        def e_at(h):
            p = 0.5 * a * h**2 + j * h**3 / 6 + s * h**4 / 24
            v = a * h + 0.5 * j * h**2 + s * h**3 / 6
            return errors(state + h * flow, p, v, a + j * h + 0.5 * s * h**2, j + s * h, g)

        part = self.parts[active]
        calm = (float(part(e_at(_H))) - float(part(e_at(-_H)))) / (2 * _H * self.eta)
        # Wind enters dv/dt alone, so dV/dt is affine in it: worst vertex = calm + |grad_v| w.
        grad = np.zeros(3)
        for i in range(3):
            step = np.zeros(10)
            step[3 + i] = 1e-7
            grad[i] = (float(part(e + step)) - float(part(e - step))) / (2e-7 * self.eta)
        worst = calm + float(np.abs(grad).sum()) * self.wind
        feedback = float(np.minimum(raw - self.lower, self.upper - raw).min())
        return worst, rotor, feedback, clamped, raw

    # Parameterization for the search: x (unbounded) -> a point of the boundary of block k.
    def decode(self, x, active: int):
        e = np.zeros(10)
        at = 0
        for k, (support, P) in enumerate(zip(self.supports, self.P, strict=True)):
            u = x[at : at + len(support)]
            at += len(support)
            norm = math.sqrt(max(u @ P @ u, 1e-300))
            radius = 1.0 if k == active else 0.5 * (1 + math.tanh(x[at]))
            if k != active:
                at += 1
            e[support] = u / norm * radius
        ref = np.tanh(x[at : at + 9]).reshape(3, 3) * self.box[:, None]
        psi = math.pi * math.tanh(x[at + 9])
        w_z = self.omega * math.tanh(x[at + 10])
        return e, ref[0], ref[1], ref[2], psi, w_z

    def n_search(self) -> int:
        return 10 + len(self.parts) - 1 + 11


def search(audit: Audit, n_random: int, n_climb: int, iterations: int, rng) -> dict:
    """Random boundary samples per block, then Nelder-Mead from the worst: the extremes."""
    out = {"dVdt": (-math.inf, None), "rotor": (math.inf, None), "feedback": (math.inf, None),
           "clamps": 0, "clips": 0, "n": 0}  # fmt: skip

    def run(x, k):
        e, a, j, s, psi, w_z = audit.decode(x, k)
        value = audit.evaluate(e, a, j, s, psi, w_z, k)
        out["n"] += 1
        out["clamps"] += int(value[3])
        out["clips"] += int(value[2] < -1e-12)
        point = (k, e, a, j, s, psi, w_z)
        if value[0] > out["dVdt"][0]:
            out["dVdt"] = (value[0], point)
        if value[1] < out["rotor"][0]:
            out["rotor"] = (value[1], point)
        if value[2] < out["feedback"][0]:
            out["feedback"] = (value[2], point)
        return value

    for k in range(len(audit.parts)):
        starts = []
        for _ in range(n_random):
            x = rng.standard_normal(audit.n_search()) * 1.5
            x[-11:-2] = rng.choice([-4.0, 4.0], 9) if rng.uniform() < 0.7 else x[-11:-2]
            starts.append((run(x, k), x))
        for key, sign in ((0, -1.0), (1, 1.0)):
            ranked = sorted(starts, key=lambda item, key=key, sign=sign: sign * item[0][key])
            for _, x0 in ranked[:n_climb]:
                options = {"maxiter": iterations, "xatol": 1e-6, "fatol": 1e-12}
                minimize(lambda x, key=key, sign=sign, k=k: sign * run(x, k)[key], x0,
                         method="Nelder-Mead", options=options)  # fmt: skip
    return out


def linear_worst(audit: Audit, n: int, rng) -> list[float]:
    """Per block, the largest dV_k/dt on its ellipsoid of the exact chain the law claims
    (module flat_rate's docstring), by dense sampling: the target the search should reach.

    x: de1 = e4, de4 = gamma e8 + d, de8 = e9, de9 = v_y; y: de2 = e5, de5 = -gamma e7 + d,
    de7 = e10, de10 = v_x; z: de3 = e6, de6 = k_t/m + d_z; gamma in [g - a, g + a],
    |d| <= wind + kappa T / m with kappa = max |k_t| and T = a/(g - a) + max |e8| on the
    set (the extents of this certificate, not its notes), |d_z| <= wind.
    """
    c, p = audit.certificate, audit.params
    K = np.array([[float(c.controller[k](row)) for row in np.eye(10)] for k in CONTROLLER_OUTPUTS])
    acc = c.assumptions.acceleration
    extents = np.zeros(10)
    for support, P in zip(audit.supports, audit.P, strict=True):
        extents[support] = np.sqrt(np.diag(np.linalg.inv(P)))
    kappa = max(math.sqrt(K[0, s] @ np.linalg.inv(P) @ K[0, s]) if 2 in s else 0.0
                for s, P in zip(audit.supports, audit.P, strict=True))  # fmt: skip
    tilt = acc / (p.g - acc) + max(extents[6], extents[7])
    worst = []
    for support, P in zip(audit.supports, audit.P, strict=True):
        size = len(support)
        u = rng.standard_normal((n, size))
        u /= np.sqrt(np.einsum("ni,ij,nj->n", u, P, u))[:, None]
        best = -math.inf
        if size == 2:
            gains = [(None, 1.0 / p.mass)]
            output, dmax = 0, audit.wind
        else:
            sign = 1.0 if 7 in support else -1.0
            gains = [(sign * (p.g - acc), 1.0), (sign * (p.g + acc), 1.0)]
            output = 2 if 7 in support else 1
            dmax = audit.wind + kappa * tilt / p.mass
        for gain, input_gain in gains:
            A = np.zeros((size, size))
            B = np.zeros(size)
            A[0, 1] = 1.0
            if size == 2:
                B[1] = input_gain
            else:
                A[1, 2], A[2, 3], B[3] = gain, 1.0, 1.0
            closed = A + np.outer(B, K[output, support])
            grad = 2 * u @ P
            rate = np.einsum("ni,ni->n", grad, u @ closed.T) + np.abs(grad[:, 1]) * dmax
            best = max(best, float(rate.max()))
        worst.append(best)
    return worst


def chain_residual(audit: Audit, n: int, rng) -> tuple[float, float]:
    """max |de/dt (plant) - de/dt (claimed chains)| over n random points of the set, with
    random references in the boxes, yaw, |w_z| <= Omega and wind vertices; and the largest
    |de/dt| (scale). The claim (flat_rate's docstring): de1..3 = e4..6, de4 = gamma e8 +
    (k_t/m) r_x + w_x, de5 = -gamma e7 + (k_t/m) r_y + w_y, de6 = k_t/m + w_z, de7 = e10,
    de8 = e9, de9 = v_y, de10 = v_x."""
    g = audit.params.g
    worst, scale = 0.0, 0.0
    for _ in range(n):
        x = rng.standard_normal(audit.n_search())
        e, a, j, s, psi, w_z = audit.decode(x, int(rng.integers(len(audit.parts))))
        e *= rng.uniform() ** 0.1  # inside, near the boundary
        wind = rng.choice([-1.0, 1.0], 3) * audit.wind
        state = state_of(e, a, j, psi, w_z, g)
        feedback, _, wrench = audit.wrench(state, a, j, s)
        speeds, _ = mix(wrench.tolist(), audit.params)
        thrust, *torques = rotor_wrench(speeds, audit.params)
        flow = rigid_body_derivatives(
            state.tolist(), thrust, torques, wind.tolist(), audit.params, sin=math.sin, cos=math.cos
        )
        flow = np.array(flow)

        def e_at(h, state=state, flow=flow, a=a, j=j, s=s):
            p = 0.5 * a * h**2 + j * h**3 / 6 + s * h**4 / 24
            v = a * h + 0.5 * j * h**2 + s * h**3 / 6
            return errors(state + h * flow, p, v, a + j * h + 0.5 * s * h**2, j + s * h, g)

        measured = (e_at(_H) - e_at(-_H)) / (2 * _H)
        gamma = g + a[2]
        rho = a[:2] / gamma
        r = np.array([rho[0] + e[7], rho[1] - e[6]])
        k_t, v_x, v_y = feedback
        m = audit.params.mass
        claimed = np.array([
            e[3], e[4], e[5],
            gamma * e[7] + k_t / m * r[0] + wind[0],
            -gamma * e[6] + k_t / m * r[1] + wind[1],
            k_t / m + wind[2],
            e[9], e[8], v_y, v_x,
        ])  # fmt: skip
        worst = max(worst, float(np.abs(measured - claimed).max()))
        scale = max(scale, float(np.abs(claimed).max()))
    return worst, scale


# --- exact arithmetic ----------------------------------------------------------------------


def _positive_definite(M: list[list[Fraction]]) -> bool:
    """Exact: every pivot of Gaussian elimination of the symmetric M is positive."""
    A = [row[:] for row in M]
    for k in range(len(A)):
        if A[k][k] <= 0:
            return False
        for i in range(k + 1, len(A)):
            f = A[i][k] / A[k][k]
            for j in range(k + 1, len(A)):
                A[i][j] -= f * A[k][j]
    return True


def _inverse(M: list[list[Fraction]]) -> list[list[Fraction]]:
    n = len(M)
    A = [row[:] + [Fraction(int(i == j)) for j in range(n)] for i, row in enumerate(M)]
    for k in range(n):
        pivot = next(i for i in range(k, n) if A[i][k] != 0)
        A[k], A[pivot] = A[pivot], A[k]
        A[k] = [x / A[k][k] for x in A[k]]
        for i in range(n):
            if i != k and A[i][k] != 0:
                f = A[i][k]
                A[i] = [x - f * y for x, y in zip(A[i], A[k], strict=True)]
    return [row[n:] for row in A]


def _sqrt_up(x: Fraction) -> Fraction:
    """A rational upper bound of sqrt(x) (float sqrt, rounded outward by 1e-12)."""
    return Fraction(math.sqrt(float(x))) * Fraction(1 + 10**-12)


def _quad(u, M, v) -> Fraction:
    return sum(u[i] * M[i][j] * v[j] for i in range(len(u)) for j in range(len(v)))


def exact_check(audit: Audit) -> list[tuple[str, bool, str]]:
    """The per-axis conditions and the rotor budget of the certificate in rational arithmetic
    (the file's floats taken exactly; square roots bounded outward): a proof of the linear
    chains' invariance and of the no-clamp claim, given the paper derivation.

    Conditions (this script's reading of the claim, not the certificate's notes): each
    block's ellipsoid inside |e_ratio| <= alpha, |e_rate| <= beta and the feedback slab;
    the S-procedure Gram matrix of dV/dt <= 0 on V = 1 positive definite at each gain
    vertex, with the disturbance wind + kappa T / m, T = a / (g - a) + alpha; the rotor
    budget's feedback limit, recomputed, at least the certified V.
    """
    c = audit.certificate
    notes, a = c.notes, c.assumptions
    law = {k: Fraction(v) for k, v in notes["rate_law"].items()}
    m, g = law["mass"], law["g"]
    acc, jerk, snap = Fraction(a.acceleration), Fraction(a.jerk), Fraction(a.snap)
    alpha, beta = Fraction(notes["angle_limit"]), Fraction(notes["rate_limit_per_s"])
    kappa, V = Fraction(a.input_upper[0]), Fraction(a.input_upper[1])
    wind = Fraction(a.wind)
    K = [[Fraction(float(c.controller[k](row))) for row in np.eye(10)] for k in CONTROLLER_OUTPUTS]
    low = g - acc
    T = acc / low + alpha
    results = []
    for support, part in zip(audit.supports, audit.parts, strict=True):
        n = len(support)
        P = [[Fraction(0)] * n for _ in range(n)]
        for row, coefficient in zip(part.exponents, part.coefficients, strict=True):
            i, j = (list(support).index(q) for q in np.repeat(np.arange(10), row))
            value = Fraction(float(coefficient)) / Fraction(c.eta)
            if i == j:
                P[i][i] += value
            else:
                P[i][j] += value / 2
                P[j][i] += value / 2
        Q = _inverse(P)
        name = "z" if n == 2 else ("x" if 7 in support else "y")
        output = 0 if n == 2 else (2 if name == "x" else 1)
        k_row = [K[output][q] for q in support]
        ok = [_positive_definite(P), _quad(k_row, Q, k_row) <= (kappa if n == 2 else V) ** 2]
        if n == 4:
            ok += [Q[2][2] <= alpha**2, Q[3][3] <= beta**2]
            sign = 1 if name == "x" else -1
            vertices = [sign * low, sign * (g + acc)]
            dmax = wind + kappa * T / m
        else:
            vertices, dmax = [None], wind
        lam = Fraction(notes["axes"][name]["multiplier"])
        for gain in vertices:
            A = [[Fraction(0)] * n for _ in range(n)]
            B = [Fraction(0)] * n
            A[0][1] = Fraction(1)
            if n == 2:
                B[1] = 1 / m
            else:
                A[1][2], A[2][3], B[3] = gain, Fraction(1), Fraction(1)
            closed = [[A[i][j] + B[i] * k_row[j] for j in range(n)] for i in range(n)]
            PA = [
                [sum(P[i][q] * closed[q][j] for q in range(n)) for j in range(n)] for i in range(n)
            ]
            Pd = [P[i][1] * dmax for i in range(n)]
            M = [[-(PA[i][j] + PA[j][i]) - lam * P[i][j] for j in range(n)] + [-Pd[i]]
                 for i in range(n)]  # fmt: skip
            M.append([-Pd[i] for i in range(n)] + [lam])
            ok.append(_positive_definite(M))
        results.append((f"block {name}", all(ok), f"{sum(ok)}/{len(ok)} exact conditions hold"))
    # The rotor budget, recomputed in rationals.
    rate = jerk / low + acc * jerk / low**2
    accel = snap / low + 2 * jerk**2 / low**2 + acc * snap / low**2 + 2 * acc * jerk**2 / low**3
    root2 = _sqrt_up(Fraction(2))
    W = root2 * (beta + rate)
    omega = law["yaw_rate_limit"]
    f_low = m * low - kappa
    f_high = (m * (g + acc) + kappa) * _sqrt_up(1 + 2 * T**2)
    yaw = 2 * law["Iz"] * law["yaw_rate_gain"] * omega + abs(law["Iy"] - law["Ix"]) * W**2 / 2
    b, arm, d = law["thrust_coefficient"], law["arm_length"], law["drag_coefficient"]
    share = min(f_low / (4 * b) - yaw / (4 * d),
                law["max_rotor_speed"] ** 2 - f_high / (4 * b) - yaw / (4 * d))  # fmt: skip
    torque = 2 * b * arm * share
    lam_x = (torque - abs(law["Iz"] - law["Iy"]) * W * omega) / law["Ix"]
    lam_y = (torque - abs(law["Ix"] - law["Iz"]) * W * omega) / law["Iy"]
    # |dw_xy| <= sqrt2 (D + V) + 2 sqrt2 T W^2 + omega W must stay below both
    need = root2 * (accel + V) + 2 * root2 * T * W**2 + omega * W
    ok = f_low > 0 and share > 0 and need <= min(lam_x, lam_y)
    room = float(min(lam_x, lam_y))
    results.append(("rotor budget", ok, f"needed {float(need):.6f} of {room:.6f} rad/s^2"))
    return results


# --- flights ----------------------------------------------------------------------------------


def bang_bang_reference(box, duration, dt, rng, a0=None, j0=None) -> PiecewisePolynomial:
    """Position (3, 1) with piecewise-constant snap +-s on intervals of dt, |a|, |j|, |s|
    inside ``box`` = (a, j, s) (a third-order limiter), starting at rest at the origin."""
    A, J, S = box
    n = int(round(duration / dt))
    segments, breaks = [], [0.0]
    x = np.zeros((3, 4))  # p, v, a, j per axis
    if a0 is not None:
        x[:, 2], x[:, 3] = 0.9 * np.asarray(a0), 0.9 * np.asarray(j0)
    target = rng.choice([-1.0, 1.0], 3)
    for i in range(n):
        if rng.uniform() < 0.15:
            target = rng.choice([-1.0, 1.0], 3)
        rows = []
        for axis in range(3):
            p, v, a, j = x[axis]
            # Jerk wanted: towards +-J, but brake so that a stays within A (with a margin)
            want = target[axis] * J
            stop = a + j * abs(j) / (2 * S)  # acceleration when the jerk is braked now
            if abs(stop) > 0.97 * A:
                want = -math.copysign(J, stop)
            s = float(np.clip((want - j) / dt, -S, S))
            coefficients = [p, v, a / 2, j / 6, s / 24]
            rows.append([Polynomial(np.array(coefficients))])
            x[axis] = [p + v * dt + a * dt**2 / 2 + j * dt**3 / 6 + s * dt**4 / 24,
                       v + a * dt + j * dt**2 / 2 + s * dt**3 / 6,
                       a + j * dt + s * dt**2 / 2, j + s * dt]  # fmt: skip
        segments.append(np.array(rows, dtype=object))
        breaks.append((i + 1) * dt)
    trajectory = PiecewisePolynomial(segments, breaks)
    t = np.concatenate([np.linspace(0, duration, 20001), np.asarray(breaks)])
    peaks = [np.abs(trajectory.derivative(k).vector_values(t)).max() for k in (2, 3, 4)]
    scale = min(1.0, *(b / p for p, b in zip(peaks, box, strict=True))) * (1 - 1e-6)
    if scale < 1.0:  # the limiter overshoots a little: scale the whole plan into the box
        trajectory = PiecewisePolynomial(
            [np.array([[Polynomial(np.array(trajectory.getPolynomial(i, r, 0).GetCoefficients())
                                   * scale)] for r in range(3)], dtype=object)
             for i in range(len(segments))], breaks)  # fmt: skip
    return trajectory


def fly(audit: Audit, start: np.ndarray, trajectory, wind_switch: float, period: float,
        duration: float, rng, plant_kind: str = "python"):  # fmt: skip
    """One flight from plant state ``start``; (max V/eta, clamps, clips, V/eta log)."""
    builder = DiagramBuilder()
    if plant_kind == "python":
        plant = builder.AddSystem(QuadrotorPlant(audit.params))
    else:
        from drake_codesign.systems.rigid_body import make_rigid_body_plant

        plant = builder.AddSystem(make_rigid_body_plant(audit.params, wind=True))
    computer = builder.AddSystem(
        FlightComputer(
            audit.certificate, audit.params, AttitudeLoopGains(), ControlTiming(period, period)
        )  # fmt: skip
    )
    reference = builder.AddSystem(TrajectorySource(trajectory, output_derivative_order=3))
    snap = builder.AddSystem(TrajectorySource(trajectory.derivative(4)))
    times = np.arange(0.0, duration + wind_switch, wind_switch)
    winds = rng.choice([-1.0, 1.0], (3, len(times))) * audit.wind
    wind = builder.AddSystem(TrajectorySource(PiecewisePolynomial.ZeroOrderHold(times, winds)))
    builder.Connect(wind.get_output_port(), plant.GetInputPort("wind"))
    builder.Connect(computer.GetOutputPort("rotor_speeds"), plant.GetInputPort("rotor_speeds"))
    builder.Connect(plant.GetOutputPort("state"), computer.GetInputPort("plant_state"))
    builder.Connect(reference.get_output_port(), computer.GetInputPort("reference"))
    builder.Connect(snap.get_output_port(), computer.GetInputPort("snap"))
    log = builder.AddSystem(VectorLogSink(12, 1e-3))
    builder.Connect(plant.GetOutputPort("state"), log.get_input_port())
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    if plant_kind == "python":
        plant_context.SetContinuousState(start)
    else:
        from drake_codesign.systems.rigid_body import set_rigid_body_state

        set_rigid_body_state(plant, context, start)
    integrator = simulator.get_mutable_integrator()
    integrator.set_target_accuracy(1e-9)
    integrator.set_maximum_step_size(1e-3)
    simulator.AdvanceTo(duration)
    data = log.FindLog(context)
    g = audit.params.g
    ratios = []
    for t, x in zip(data.sample_times(), data.data().T, strict=True):
        ref = np.concatenate([trajectory.value(t)[:, 0]] + [
            trajectory.derivative(k).value(t)[:, 0] for k in (1, 2, 3)])  # fmt: skip
        e = errors(x, ref[0:3], ref[3:6], ref[6:9], ref[9:12], g)
        ratios.append(audit.values(e).max())
    out = computer.GetOutputPort("clamp_events").Eval(computer.GetMyContextFromRoot(context))
    sat = computer.GetOutputPort("saturation_events").Eval(computer.GetMyContextFromRoot(context))
    return max(ratios), int(out[0]), int(sat[0]), np.array(ratios)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument(
        "--certificate",
        action="append",
        help="shipped name or path (default: every shipped "
        "flat-rate certificate; a path to e.g. a synthesized flat-rate-map0-wind05)",
    )
    parser.add_argument("--random", type=int, default=150, help="random samples per block")
    parser.add_argument("--climb", type=int, default=3, help="Nelder-Mead starts per target")
    parser.add_argument("--iterations", type=int, default=600)
    parser.add_argument("--flights", type=int, default=3, help="flights per certificate")
    parser.add_argument("--duration", type=float, default=3.0, help="flight length, s")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--residual-points", type=int, default=2000, help="chain residual")
    args = parser.parse_args()
    names = args.certificate or [
        name
        for name, path in sorted(shipped_certificates().items())
        if Certificate.load(path).mode == "flat-rate"
    ]
    rng = np.random.default_rng(args.seed)
    print(
        "| certificate | samples | worst dV/dt (1/s) | min rotor margin | min feedback "
        "margin | clamps | clips | s |"
    )
    print("|---|---|---|---|---|---|---|---|")
    worst_points = {}
    for name in names:
        audit = Audit(name)
        began = time.perf_counter()
        out = search(audit, args.random, args.climb, args.iterations, rng)
        worst_points[name] = out
        print(f"| {name} | {out['n']} | {out['dVdt'][0]:.3e} | {out['rotor'][0]:.4f} | "
              f"{out['feedback'][0]:.3e} | {out['clamps']} | {out['clips']} | "
              f"{time.perf_counter() - began:.0f} |", flush=True)  # fmt: skip
    for name in names:
        k, e, a, j, s, psi, w_z = worst_points[name]["dVdt"][1]
        lin = linear_worst(Audit(name), 200000, rng)
        print(
            f"  {name}: exact-chain worst dV_k/dt per block (dense sampling): "
            f"{[f'{v:.3e}' for v in lin]}"
        )
        print(
            f"  {name}: worst dV/dt at block {k}, e = {np.round(e, 5).tolist()}, a = "
            f"{np.round(a, 3).tolist()}, j = {np.round(j, 3).tolist()}, s = "
            f"{np.round(s, 2).tolist()}, psi = {psi:.3f}, w_z = {w_z:.4f}"
        )
    print("\n| certificate | points | max residual de/dt (plant - chains) | max abs de/dt |")
    print("|---|---|---|---|")
    for name in names:
        residual, scale = chain_residual(Audit(name), args.residual_points, rng)
        print(f"| {name} | {args.residual_points} | {residual:.2e} | {scale:.2e} |", flush=True)
    print("\n| certificate | condition | holds (exact) | detail |")
    print("|---|---|---|---|")
    for name in names:
        for label, holds, detail in exact_check(Audit(name)):
            print(f"| {name} | {label} | {holds} | {detail} |", flush=True)
    if args.flights <= 0:
        return
    print(
        "\n| certificate | flight | plant | period (s) | V/eta at 0 | max V/eta - 1 | at t (s) "
        "| clamps | clips |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for name in names:
        audit = Audit(name)
        for flight in range(args.flights):
            if flight == 0:  # the search's worst point, with its reference's a and j
                _, e, a0, j0, _, psi, w_z = worst_points[name]["dVdt"][1]
            else:  # a random boundary point
                x = rng.standard_normal(audit.n_search())
                e, a0, j0, _, psi, w_z = audit.decode(x, int(rng.integers(len(audit.parts))))
            # Snap switches every 30.1 ms: their phase against the 10 ms samples drifts, so
            # some come just after a sample (held wrong for a whole period).
            trajectory = bang_bang_reference(audit.box, args.duration + 0.5, 0.0301, rng, a0, j0)
            a0 = trajectory.derivative(2).value(0.0)[:, 0]
            j0 = trajectory.derivative(3).value(0.0)[:, 0]
            start = state_of(e, a0, j0, psi, w_z, audit.params.g)
            seed = int(rng.integers(1 << 30))
            for period, plant_kind in ((0.01, "python"), (0.01, "drake"), (0.001, "python")):
                peak, clamps, clips, ratios = fly(audit, start, trajectory, 0.37, period,
                                                  args.duration, np.random.default_rng(seed),
                                                  plant_kind)  # fmt: skip
                print(
                    f"| {name} | {flight} | {plant_kind} | {period:g} | {ratios[0]:.6f} | "
                    f"{peak - 1:+.3e} | {1e-3 * int(np.argmax(ratios)):.3f} | {clamps} | "
                    f"{clips} |",
                    flush=True,
                )


if __name__ == "__main__":
    main()
