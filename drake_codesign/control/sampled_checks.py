"""The sampled-data (discrete-time) conditions of the flat-rate law flown with a held wrench:
the drift bounds, the one-hold map, the in-between level and their numpy re-check
(solver-free; the synthesis is :mod:`drake_codesign.control.synthesis.sampled_rate`).

The flight computer evaluates the flat-rate law at t_k = k h and holds the wrench (the
rotor speeds) until t_k + h. On one hold, with s = t - t_k in [0, h] and the feedback
u_k = K e_k read at the sample, the errors of each block of
:mod:`~drake_codesign.control.rate_blocks` obey exactly::

    de = A(gamma_k) e + B u_k + E d(s),     e(0) = e_k

where gamma_k is the chain gain at the sample (x/y: g + a_z(t_k), z: 1/m) and d collects
what is not the held law at the sample, bounded GROWING from the sample (all per axis):

* x/y velocity row: wind + kappa T / m (the held k_t leaking through the tilt; with
  thrust_leak "split" kappa (a / (g - a)) / m and the gain at the sample gamma_k + k_t,k / m,
  also held, :func:`~drake_codesign.control.flat_rate.thrust_leak`) +
  T |delta_f(s)| (the held thrust's vertical share against m gamma(t_k + s) + k_t) +
  |gamma(t_k + s) - gamma_k| |e8| <= d0 + d1 s with d1 = T f' + alpha J;
* x/y last row: w(s) = (r'' - rho'')(t_k + s) - u_k, w(0) = 0, |dw/ds| <= g0 + E3 + g1 |w|
  (:mod:`~drake_codesign.control.hold_allowance`'s geometry and rho''' bounds WITHOUT its
  feedback-rate terms: the held u_k does not move), so |w(s)| <= R s with
  R = g0 + E3 + g1 h (g0 + E3) / (1 - h g1);
* z velocity row: wind + |delta_f(s)| with |delta_f(s)| <= f' s,
  f' = thrust_high rho1 / m + J (delta_f(0) = 0: the law is exact at the sample).

A is strictly upper triangular (nilpotent), so e^{A h} = sum_k A^k h^k / k! and
Bd = sum_k A^k B h^{k+1} / (k+1)! are exact and AFFINE in gamma (every product of A's has
at most one gamma entry). The one-hold map is

    e_{k+1} = (Ad(gamma_k) + Bd(gamma_k) K) e_k + w_k,   |w_k,j| <= W_j (componentwise)

with W = sum_k |A|^k (d0 h^{k+1}/(k+1)! + d1 h^{k+2}/(k+2)!) (|A| at max |gamma|): the
integrated effect of every admissible d(s). **Sample-time invariance**: V(e_{k+1}) <= 1
whenever V(e_k) <= 1, for both gain vertices and every vertex of the box W (the condition
is convex in (Ad, Bd, w), all affine in gamma), through the S-lemma (lossless for one
quadratic constraint) as the linear matrix inequality in Q = P^-1, Y = K Q::

    [[lam Q, 0, (Ad Q + Bd Y)'], [0, 1 - lam, w'], [Ad Q + Bd Y, w, Q]] >= 0

a genuine matrix inequality (a PSD constraint), for lam on a grid in (0, 1).

**In-between set.** For s in [0, h]: e(s) = M(s) e_k + w(s), M(s) = e^{A s} + (int_0^s
e^{A t} dt) B K and |w(s)| <= W componentwise (W grows with s). With ||.||_P the norm of
P^{1/2} (.) P^{-1/2}, sqrt(V(e(s))) <= ||M(s)||_P + max_{w in box} |P^{1/2} w| =: sqrt(c).
The sup over s is bounded rigorously by a grid of N points plus the Lipschitz bound
||dM/ds||_P = ||e^{A s}(A + B K)||_P <= e^{h ||A||_P} ||A + B K||_P (half a grid step);
M is affine in gamma, so the gain vertices bound it. With ``settings.in_between_bound``
"s-lemma" the bound at a grid point s_j is instead, over the vertices w of the box at
s_j + h / (2N) (the effect bound W(s) = sum_k |A|^k (d0 s^{k+1}/(k+1)! + d1 s^{k+2}/(k+2)!)
grows with s, so it covers w(s') for every s' within half a grid step), the S-lemma bound
max {V(M e + w): V(e) <= 1} <= lam + V(w) + q' (lam P - M'PM)^{-1} q (q = M'P w, any lam
with lam P > M'PM; completing the square, lossless at the best lam): the triangle bound
charges the whole drift of the hold at every instant and adds it to ||M||_P, while the
flow only contracts by O(s). The Lipschitz term is the same. **What the certificate's set means**:
the samples stay in {V <= 1} (the sample-time set), the flight between samples in
{V <= c} (the in-between set); the deltas a continuous-time chain checks are those of
{V <= c} (sqrt(c) times the sample-time extents) and the design bounds the drift and the
rotor budget use (|e7|, |e8| <= alpha, |e9|, |e10| <= beta) hold on {V <= c}; the feedback
limits |K e| <= V and |k_t| <= kappa are needed only at the samples (the law is read
there and held). The argument is the usual first-exit induction: while the errors are in
{V <= c}, which lies strictly inside the design bounds, every drift bound holds.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from drake_codesign.control.axis_blocks import set_bound_margins
from drake_codesign.control.hold_allowance import HoldInfeasibleError, ratio_jerk_bound
from drake_codesign.control.hold_allowance import _geometry as _geometry_rate
from drake_codesign.control.multiplier_search import golden_section_argmax
from drake_codesign.control.rate_blocks import (
    RateBlock,
    RateLimits,
    budget,
    law_parameters,
    xy_leak,
)

_ROUND_UP = 1.0 + 1e-9
_GRID = 400  # in-between grid points on [0, h]


@dataclass(frozen=True)
class SampledDrift:
    """The proven growth of what is not the held law within one hold (module docstring).

    Attributes:
        hold_period: h, s.  crackle: C, m/s^5.
        ratio_rate: R, 1/s^3: |w(s)| <= R s in the x/y last rows.
        thrust_rate: f', m/s^3: |delta_f(s)| <= f' s.
        xy_velocity: (d0 m/s^2, d1 m/s^3): the x/y velocity rows' bound d0 + d1 s.
        z_velocity: (d0, d1): the z velocity row's.
        max_gain: max |gamma| of the x/y chains, 1/s^2.
    """

    hold_period: float
    crackle: float
    ratio_rate: float
    thrust_rate: float
    xy_velocity: tuple[float, float]
    z_velocity: tuple[float, float]
    max_gain: float

    def rows(self, block: RateBlock) -> tuple[np.ndarray, np.ndarray]:
        """(d0 (n,), d1 (n,)): the per-row bound d0 + d1 s of ``block``'s disturbance."""
        d0, d1 = np.zeros(block.size), np.zeros(block.size)
        if block.size == 2:
            d0[1], d1[1] = self.z_velocity
        else:
            d0[1], d1[1] = self.xy_velocity
            d1[3] = self.ratio_rate
        return d0, d1

    def to_json(self) -> dict:
        """As a JSON object (``notes.sampled_drift``)."""
        return {
            "hold_period": self.hold_period, "crackle": self.crackle,
            "ratio_rate": self.ratio_rate, "thrust_rate": self.thrust_rate,
            "xy_velocity": list(self.xy_velocity), "z_velocity": list(self.z_velocity),
            "max_gain": self.max_gain,
        }  # fmt: skip


def sampled_drift(limits: RateLimits) -> SampledDrift:
    """The drift bounds of ``limits.hold_period`` and ``limits.crackle`` on the design set.

    Raises:
        HoldInfeasibleError: the ratio drift's self-amplification h g1 reaches 1.
    """
    s = limits
    h, C = s.hold_period, s.crackle
    law, rotors = law_parameters(s), budget(s)
    m, omega = law.mass, law.yaw_rate_limit
    T, R, D, V = rotors.tilt, rotors.rate, rotors.ratio_acceleration, rotors.feedback_limit
    W = math.sqrt(2.0) * (s.rate_limit + R)
    rho1 = 2.0 * T * (s.rate_limit + R)
    thrust_rate = (rotors.thrust_high * rho1 / m + s.jerk) * _ROUND_UP
    E3 = ratio_jerk_bound(s.acceleration, s.jerk, s.snap, C, law.g)
    g0 = _geometry_rate(W, T, rho1, D + V, omega, law, rotors.yaw_torque)
    g1 = _geometry_rate(W, T, rho1, D + V + 1.0, omega, law, rotors.yaw_torque) - g0
    if h * g1 >= 1.0:
        raise HoldInfeasibleError(f"ratio drift: h g1 = {h * g1:.3g} >= 1")
    if h * law.yaw_rate_gain > 1.0:  # |w_z| <= Omega survives the hold only when h k_r <= 1
        raise HoldInfeasibleError(f"yaw hold: h k_r = {h * law.yaw_rate_gain:.3g} > 1")
    sup_w = h * (g0 + E3) / (1.0 - h * g1)
    ratio_rate = (g0 + E3 + g1 * sup_w) * _ROUND_UP
    leak, widening = xy_leak(s)
    xy = (
        (s.wind + leak) * _ROUND_UP,
        (T * thrust_rate + s.angle_limit * s.jerk) * _ROUND_UP,
    )
    return SampledDrift(h, C, ratio_rate, thrust_rate, xy, (s.wind, thrust_rate),
                        law.g + s.acceleration + widening)  # fmt: skip


def hold_map(A: np.ndarray, B: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """(e^{A h} (n, n), int_0^h e^{A t} dt B (n, 1)) for a nilpotent A: exact finite sums."""
    n = A.shape[0]
    Ad, Bd, power = np.zeros((n, n)), np.zeros_like(B, dtype=float), np.eye(n)
    for k in range(n):
        Ad += power * h**k / math.factorial(k)
        Bd += power @ B * h ** (k + 1) / math.factorial(k + 1)
        power = power @ A
    return Ad, Bd


def effect_box(block: RateBlock, drift: SampledDrift, h: float) -> np.ndarray:
    """(n,) W: componentwise bound of the disturbance's effect at the end of a hold of h s
    (and at every s <= h: the bound grows with s)."""
    A_abs = np.abs(block.vertex_matrices()[0][0])
    if block.size == 4:
        A_abs[1, 2] = drift.max_gain
    return taylor_box(A_abs, *drift.rows(block), h)


def taylor_box(A_abs: np.ndarray, d0: np.ndarray, d1: np.ndarray, h: float) -> np.ndarray:
    """(n,) sum_k |A|^k (d0 h^{k+1}/(k+1)! + d1 h^{k+2}/(k+2)!), rounded up: the bound at
    s = h of the effect of a disturbance |d(s)| <= d0 + d1 s (per row) on a nilpotent chain
    whose |A| (n, n) bounds every vertex's entries."""
    n = A_abs.shape[0]
    box, power = np.zeros(n), np.eye(n)
    for k in range(n):
        box += power @ (d0 * h ** (k + 1) / math.factorial(k + 1)
                        + d1 * h ** (k + 2) / math.factorial(k + 2))  # fmt: skip
        power = power @ A_abs
    return box * _ROUND_UP


def box_vertices(box: np.ndarray) -> list[np.ndarray]:
    """The box's vertices up to a global sign (the ellipsoid is symmetric)."""
    vertices = []
    for signs in itertools.product((1.0, -1.0), repeat=len(box) - 1):
        vertices.append(box * np.array((1.0, *signs)))
    return vertices


def discrete_vertices(block: RateBlock, h: float) -> list[tuple[np.ndarray, np.ndarray]]:
    """(Ad, Bd) of the one-hold map at each end of the gain interval."""
    return [hold_map(A, B, h) for A, B in block.vertex_matrices()]


def _lemma_margin(P, closed, w, lam) -> float:
    """Min eigenvalue of [[lam P, 0], [0, 1 - lam]] - [closed w]' P [closed w]."""
    n = P.shape[0]
    G = np.zeros((n + 1, n + 1))
    G[:n, :n] = lam * P
    G[n, n] = 1.0 - lam
    F = np.hstack([closed, w[:, None]])
    return float(np.linalg.eigvalsh(G - F.T @ P @ F)[0])


def recheck_sampled(block: RateBlock, P, K, drift: SampledDrift, level: float) -> float:
    """Worst margin (>= 0: all hold) of the sample-time conditions, numpy only: invariance
    (S-lemma, best lam per vertex), |K e| <= feedback limit on {V <= 1}, and every state
    bound on the in-between set {V <= level}."""
    margins = set_bound_margins(P, K, block.feedback_limit, block.state_limits, level)
    if margins is None:  # not finite and positive definite: no ellipsoid
        return -1.0
    box = effect_box(block, drift, drift.hold_period)
    for Ad, Bd in discrete_vertices(block, drift.hold_period):
        closed = Ad + Bd @ K[None, :]
        for w in box_vertices(box):

            def f(lam, closed=closed, w=w):
                return _lemma_margin(P, closed, w, lam)

            margins.append(f(golden_section_argmax(f, 0.0, 1.0, 80)))
    return float(np.min(margins))  # a NaN margin fails, never drops out


def _p_norm(P_half, P_half_inv, M) -> float:
    return float(np.linalg.norm(P_half @ M @ P_half_inv, 2))


LEVEL_METHODS = ("triangle", "s-lemma")
"""How :func:`in_between_level` bounds V between samples (the synthesis settings'
``in_between_bound``)."""


def in_between_level(
    block: RateBlock,
    P,
    K,
    drift: SampledDrift,
    grid: int = _GRID,
    method: str = "triangle",
    vertices=None,
) -> float:
    """c >= sup over s in [0, h], both gain vertices, of V(e(t_k + s)) from {V <= 1}.

    Both methods take the grid plus the Lipschitz bound of the module docstring; they
    differ in the bound at a grid point s_j:

    * ``"triangle"``: ||M(s_j)||_P + max over the box W(h) of |P^{1/2} w|.
    * ``"s-lemma"``: sqrt of max over the vertices w of the box W(s_j + h / (2 grid))
      (the effect box grows with s, so it covers every s' within half a grid step) of
      the S-lemma bound of max {V(M e + w): V(e) <= 1} (:func:`_s_lemma_bounds`).

    ``vertices(s)`` (m, n): the vertices of a symmetric set (up to sign) holding the
    disturbance's effect at every s' <= s (None: the box of :func:`effect_box`; the
    research wind-rate blocks, analysis/research_models/wind_rate.py, give theirs).
    """
    if vertices is None:

        def vertices(s):
            return np.stack(box_vertices(effect_box(block, drift, s)))

    if method not in LEVEL_METHODS:
        raise ValueError(f"level method must be one of {LEVEL_METHODS}, got {method!r}")
    h = drift.hold_period
    eigenvalues, vectors = np.linalg.eigh(P)
    P_half = vectors @ np.diag(np.sqrt(eigenvalues)) @ vectors.T
    P_half_inv = vectors @ np.diag(1.0 / np.sqrt(eigenvalues)) @ vectors.T
    steps = np.linspace(0.0, h, grid + 1)
    if method == "s-lemma":
        half = h / (2.0 * grid)
        corners = np.stack([
            vertices(min(s + half, h)) @ P_half.T
            for s in steps
        ])  # fmt: skip
    worst = 0.0
    for A, B in block.vertex_matrices():
        closed = A + B @ K[None, :]
        lipschitz = math.exp(h * _p_norm(P_half, P_half_inv, A)) * _p_norm(
            P_half, P_half_inv, closed
        )
        maps = [  # the flow from the sample in V's unit-ball coordinates, per grid point
            P_half @ (Ad + Bd @ K[None, :]) @ P_half_inv
            for Ad, Bd in (hold_map(A, B, s) for s in steps)
        ]
        if method == "s-lemma":
            peak = math.sqrt(float(_s_lemma_bounds(np.stack(maps), corners).max()))
        else:
            peak = max(float(np.linalg.norm(flow, 2)) for flow in maps)
        worst = max(worst, peak + lipschitz * h / (2.0 * grid))
    if method == "s-lemma":
        return (worst**2) * _ROUND_UP
    w_norm = max(float(np.linalg.norm(P_half @ w)) for w in vertices(h))
    return ((worst + w_norm) ** 2) * _ROUND_UP


def _s_lemma_bounds(maps: np.ndarray, corners: np.ndarray, iterations: int = 80) -> np.ndarray:
    """(G,) upper bounds of max {|N_j y + v|^2 : |y| <= 1, v a row of corners[j]}.

    Args:
        maps: (G, n, n) the N_j (P^{1/2} M P^{-1/2}: the flow in V's unit-ball coordinates).
        corners: (G, m, n) the box vertices v (P^{1/2} w) at each grid point.

    For every lam with lam I - N'N positive definite, |N y + v|^2 = y'N'N y + 2 q'y +
    |v|^2 (q = N'v) <= lam |y|^2 + q' (lam I - N'N)^{-1} q + |v|^2 (complete the square),
    so c(lam) = lam + |v|^2 + q' (lam I - N'N)^{-1} q bounds it on the unit ball (the
    S-lemma's certificate, lossless at its best lam). c is convex on (sigma^2, inf),
    sigma = ||N||, and its minimizer lies below sigma^2 + |q| (where its slope is >= 0);
    a golden-section search picks lam, and the bound is evaluated with a Cholesky
    factorization of lam I - N'N, which proves the positive definiteness; where it fails,
    the triangle bound (sigma + |v|)^2 is used instead.
    """
    G, m, n = corners.shape
    gram = np.einsum("gki,gkj->gij", maps, maps)[:, None]  # N'N, (G, 1, n, n)
    eigenvalues, vectors = np.linalg.eigh(gram[:, 0])
    sigma2 = eigenvalues[:, -1:]  # (G, 1)
    q = np.einsum("gki,gmk->gmi", maps, corners)  # N'v, (G, m, n)
    vv = np.einsum("gmi,gmi->gm", corners, corners)
    projected = np.einsum("gij,gmi->gmj", vectors, q) ** 2  # (U'q)^2, (G, m, n)
    eye = np.eye(n)

    def search(lam):  # c(lam) in the eigenbasis of N'N: cheap, used to pick lam
        with np.errstate(all="ignore"):
            return lam + vv + (projected / (lam[..., None] - eigenvalues[:, None])).sum(-1)

    def bound(lam):  # c(lam) by a solve with lam I - N'N itself: the value returned
        with np.errstate(all="ignore"):
            x = np.linalg.solve(lam[..., None, None] * eye - gram, q[..., None])[..., 0]
            value = lam + vv + np.einsum("gmi,gmi->gm", q, x)
        return np.where(np.isfinite(value), value, np.inf)

    a = np.broadcast_to(sigma2 * (1.0 + 1e-9) + 1e-12, (G, m))
    b = a + np.linalg.norm(q, axis=-1) + 1e-9
    ratio = (math.sqrt(5.0) - 1.0) / 2.0
    for _ in range(iterations):
        c, d = b - ratio * (b - a), a + ratio * (b - a)
        left = search(c) < search(d)
        a, b = np.where(left, a, c), np.where(left, d, b)
    lam = (a + b) / 2.0
    shifted = lam[..., None, None] * eye - gram
    try:
        np.linalg.cholesky(shifted)
        proven = np.ones((G, m), dtype=bool)
    except np.linalg.LinAlgError:
        proven = np.array([[_is_positive_definite(x) for x in row] for row in shifted])
    triangle = (np.sqrt(sigma2) + np.sqrt(vv)) ** 2
    value = bound(lam)
    return np.where(proven & np.isfinite(value), np.minimum(value, triangle), triangle).max(axis=1)


def _is_positive_definite(matrix: np.ndarray) -> bool:
    try:
        np.linalg.cholesky(matrix)
    except np.linalg.LinAlgError:
        return False
    return True


@dataclass(frozen=True)
class SampledBlockSolution:
    """One block's sampled-data certificate.

    Attributes:
        block: the chain.  P: (n, n), the sample-time set {e' P e <= 1}.  K: (n,).
        multiplier: lam.  margin: :func:`recheck_sampled`'s worst margin.
        level: c, the in-between set {e' P e <= c}.
        shrink: the factor applied to the solver's P before the re-check: always 1 here
            (:func:`~drake_codesign.control.synthesis.sampled_rate.solve_sampled_block`
            keeps a candidate only when the solver's own P passes :func:`recheck_sampled`,
            with the program's bounds tightened (its _TIGHTEN) instead; the per-axis synthesis
            may shrink a near miss, :func:`~drake_codesign.control.synthesis.axes.shrunk_to_pass`).
    """

    block: RateBlock
    P: np.ndarray
    K: np.ndarray
    multiplier: float
    margin: float
    level: float
    shrink: float = 1.0

    @property
    def sample_extents(self) -> np.ndarray:
        """(n,) max |e_i| on the sample-time set."""
        return np.sqrt(np.diag(np.linalg.inv(self.P)))

    @property
    def extents(self) -> np.ndarray:
        """(n,) max |e_i| on the in-between set (what a continuous-time check uses)."""
        return math.sqrt(self.level) * self.sample_extents


def check_sampled_block(solution: SampledBlockSolution, drift: SampledDrift) -> dict[str, float]:
    """The numpy re-check of one block's stored certificate (verify's discrete checks).

    Returns ``margin``: :func:`recheck_sampled` at the stored level (>= 0: invariance at the
    samples, the feedback limit on {V <= 1} and the state bounds on {V <= c} hold) and
    ``level``: the in-between level recomputed from (P, K), which must be <= the stored c
    (by the S-lemma bound, the tighter of :data:`LEVEL_METHODS`: any valid bound of the
    sup within c proves the in-between set, whichever bound the synthesis used).
    """
    b = solution
    return {
        "margin": recheck_sampled(b.block, b.P, b.K, drift, b.level),
        "level": in_between_level(b.block, b.P, b.K, drift, method="s-lemma"),
    }
