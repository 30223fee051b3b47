"""Sampled-data blocks under a bounded-RATE wind: a set that moves with the wind.

A wind BOUND |w| <= W lets the wind flip sign instantly, so the sampled blocks of
:mod:`~drake_codesign.control.synthesis.sampled_rate` must survive the tilt equilibrium
-w / gamma jumping by 2 W / gamma. The wind the simulator flies is smooth; with the
assumption |w_i| <= W and |dw_i/dt| <= R per axis each block's set is centred on the
closed loop's equilibrium under the current wind::

    S = {(e, w): |w| <= W, (e - G w)' P (e - G w) <= 1}

in the block's errors e (x: e1, e4, e8, e9; y: e2, e5, e7, e10; z: e3, e6) and its axis'
wind w (m/s^2). The block's chain is de = A(gamma) e + B u + e_v (w + d) (e_v: the
velocity row; d the hold's drift bounds WITHOUT the wind, :func:`wind_free_drift`) and G
(:func:`equilibrium_offset`) solves (A(gamma0) + B K) G = -e_v at the middle gain gamma0:
for a constant wind the errors rest at G w (x: e8 = -w / gamma0, e1 = -K3 e8 / K1,
about 6 w / lambda^2 for four poles at -lambda; x/y: K G = 0, the law's feedback is zero
there; z: K G = -m, the thrust cancels the wind).

**One hold, exactly.** With u_k = K e_k held and xi = e - G w, w(t_k + s) = w_k + om(s),
|om(s)| <= R s::

    xi(s) = (e^{A s} + (int_0^s e^{A t} dt) B K) xi_k + r(s) w_k - G om(s) + v(s)
    r(s)  = (int_0^s e^{A t} dt) (A(gamma) - A(gamma0)) G     (zero at gamma0)

with v(s) the effect of d and of om through the velocity row (|om(t)| <= R t: a d1 term
R, :func:`~drake_codesign.control.sampled_checks.taylor_box`). Every term is
exact but v's box: the map is affine in gamma (A nilpotent), r w_k a segment (|w_k| <=
W by the assumption), G om(h) a segment, v a box; the sample-time condition "xi_{k+1} in
the ellipsoid for every xi_k in it" is convex in the disturbance, so the vertices of
box + segments (:func:`hold_vertices`) suffice, and by the S-lemma it is the LMI of
sampled_rate in Q = P^-1 with K FIXED (so G and r are numbers):
[[lam Q, 0, (M Q)'], [0, 1 - lam, w'], [M Q, w, Q]] >= 0, M = Ad + Bd K.
``analysis/wind_rate_flat_rate.py`` solves it for gains K of a pole family
(:func:`pole_gains`) and searches the poles; at wind 0.5 and the simulator's wind rate
it finds no set, and ``analysis/wind_levers_flat_rate.py`` finds none with gains searched
jointly with the set nor with the yaw share's what-if feedback limit, so no certificate,
preset or synthesis setting uses this module: it lives beside its analysis scripts, out
of the package (docs/DESIGN.md, "A wind-RATE assumption", "Two more levers").

**Bounds.** The feedback at the sample K e_k = K xi_k + (K G) w_k: |K xi| <= V - |K G| W on
the ellipsoid; the in-between set is {(e, w): |w| <= W, xi' P xi <= c} with c from
sampled_rate's in-between level with the box of :func:`in_between_box` (the segments
bounded by boxes; sound, looser); the design bounds |e_i| <= sqrt(c Q_ii) + |G_i| W and
delta_position = sqrt(c Q_11) + |G_1| W (exact extents of the set).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, replace

import numpy as np
from pydrake.solvers import MathematicalProgram

from drake_codesign.control.rate_blocks import RateBlock
from drake_codesign.control.sampled_checks import (
    SampledDrift,
    _lemma_margin,
    box_vertices,
    hold_map,
    in_between_level,
    sampled_drift,
    taylor_box,
)
from drake_codesign.control.synthesis import engine

_TIGHTEN = 1e-5
#: 1 - lam of the S-lemma multiplier grid.
_ONE_MINUS_LAMBDA = tuple(np.geomspace(5e-4, 0.1, 10))
_LEVEL_GUESS = 1.01


def wind_free_drift(settings) -> SampledDrift:
    """The hold's drift bounds without the wind (the wind enters through the set's centre
    and the wind-rate terms)."""
    return sampled_drift(replace(settings, wind=0.0))


def middle_gain(block: RateBlock) -> float:
    """gamma0, the middle of the block's gain interval."""
    return 0.5 * (block.gains[0] + block.gains[1])


def _chain(block: RateBlock, gain: float) -> tuple[np.ndarray, np.ndarray]:
    """(A (n, n), B (n, 1)) of ``block`` at the chain gain ``gain``."""
    A, B = (x.copy() for x in block.vertex_matrices()[0])
    if block.size == 2:
        B[1, 0] = gain
    else:
        A[1, 2] = gain
    return A, B


def velocity_row(block: RateBlock) -> np.ndarray:
    """(n,) e_v: where the wind enters (the velocity row)."""
    e = np.zeros(block.size)
    e[1] = 1.0
    return e


def equilibrium_offset(block: RateBlock, K: np.ndarray) -> np.ndarray:
    """(n,) G with (A(gamma0) + B K) G = -e_v: the errors at rest in a constant unit wind."""
    A, B = _chain(block, middle_gain(block))
    return np.linalg.solve(A + B @ np.asarray(K, float)[None, :], -velocity_row(block))


def pole_gains(block: RateBlock, poles) -> np.ndarray:
    """(n,) K placing the chain's continuous-time poles at the middle gain: x/y chains
    s^4 + a3 s^3 + a2 s^2 + a1 s + a0 with K = -(a0/g, a1/g, a2, a3); z: s^2 + a1 s + a0
    with K = -(a0, a1) / b (g, b: the middle gain)."""
    coefficients = np.real(np.poly(np.asarray(poles)))[::-1][:-1]  # a0, a1, ...
    gain = middle_gain(block)
    if block.size == 2:
        return -coefficients / gain
    return -np.array([coefficients[0] / gain, coefficients[1] / gain, coefficients[2],
                      coefficients[3]])  # fmt: skip


@dataclass(frozen=True)
class WindRateBlock:
    """One block with its feedback fixed and the moving set's offset (module docstring).

    Attributes:
        block: the chain (sampled_rate's).  K: (n,) feedback.  G: (n,) offset per unit wind.
        wind: W, m/s^2.  wind_rate: R, m/s^3.  drift: the wind-free hold drift bounds.
    """

    block: RateBlock
    K: np.ndarray
    G: np.ndarray
    wind: float
    wind_rate: float
    drift: SampledDrift

    @staticmethod
    def of(block: RateBlock, K, wind: float, wind_rate: float, drift: SampledDrift):
        """The block at feedback K with its equilibrium offset."""
        K = np.asarray(K, float)
        return WindRateBlock(block, K, equilibrium_offset(block, K), wind, wind_rate, drift)

    def drift_rows(self) -> tuple[np.ndarray, np.ndarray]:
        """(d0 (n,), d1 (n,)): the wind-free drift's per-row bound d0 + d1 s."""
        return self.drift.rows(self.block)

    def _rows(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        A_abs = np.max([np.abs(A) for A, _ in self.block.vertex_matrices()], axis=0)
        d0, d1 = self.drift_rows()
        return A_abs, d0, d1 + self.wind_rate * velocity_row(self.block)

    def drift_box(self, h: float) -> np.ndarray:
        """(n,) the box of v(h): the drift and the wind's change through the velocity row."""
        return taylor_box(*self._rows(), h)

    def middle_chain(self) -> np.ndarray:
        """(n, n) A(gamma0): the chain at the middle gain."""
        return _chain(self.block, middle_gain(self.block))[0]

    def closed_maps(self, h: float) -> list[tuple[np.ndarray, np.ndarray]]:
        """(A (n, n), M (n, n)) per gain vertex: the chain and the one-hold closed-loop map
        M = Ad + Bd K of xi_k."""
        maps = []
        for A, B in self.block.vertex_matrices():
            Ad, Bd = hold_map(A, B, h)
            maps.append((A, Ad + Bd @ self.K[None, :]))
        return maps

    def offset_rate(self, A: np.ndarray, h: float) -> np.ndarray:
        """(n,) r(h) of the vertex chain A: (int_0^h e^{A t} dt) (A - A(gamma0)) G."""
        A0 = self.middle_chain()
        _, integral = hold_map(A, (A - A0) @ self.G[:, None], h)
        return integral[:, 0]

    def hold_vertices(self, A: np.ndarray, h: float) -> np.ndarray:
        """(m, n) the vertices (up to sign) of r(h) w_k - G om(h) + v(h) at gain vertex A."""
        segments = (self.offset_rate(A, h) * self.wind, self.G * self.wind_rate * h)
        out = []
        for corner in box_vertices(self.drift_box(h)):
            for a, b in itertools.product((1.0, -1.0), repeat=2):
                out.append(corner + a * segments[0] + b * segments[1])
        return np.stack(out)

    def in_between_box(self, s: float) -> np.ndarray:
        """(n,) a box of r(s') w_k - G om(s') + v(s') for every s' <= s and both vertices."""
        A_abs, _, _ = self._rows()
        A0 = self.middle_chain()
        spread = np.max([np.abs((A - A0) @ self.G) for A, _ in self.block.vertex_matrices()],
                        axis=0)  # fmt: skip
        offset = taylor_box(A_abs, spread * self.wind, np.zeros(self.block.size), s)
        return self.drift_box(s) + offset + np.abs(self.G) * self.wind_rate * s

    def feedback_room(self) -> float:
        """V - |K G| W: what the feedback may use on the ellipsoid."""
        return self.block.feedback_limit - abs(float(self.K @ self.G)) * self.wind

    def limits(self) -> list[tuple[int, float]]:
        """(index, bound - |G_i| W): the ellipsoid's share of each design bound."""
        return [(i, b - abs(self.G[i]) * self.wind) for i, b in self.block.state_limits]


def solve_shape(wb: WindRateBlock, level: float, lam: float, settings, solvers, slack=False):
    """The Q program of ``wb`` at multiplier lam (smallest position extent of the
    ellipsoid at ``level``): (P, status, sigma) or (None, status, nan).

    With ``slack`` the feedback and design bounds are relaxed to (1 + sigma) times their
    squares, sigma >= 0 added to the cost: sigma > 0 at the optimum says no ellipsoid of
    this program meets the bounds at this K and lam, and by how much (an analysis tool).
    """
    n, h = wb.block.size, wb.drift.hold_period
    room = wb.feedback_room()
    limits = wb.limits()
    if room <= 0 or any(b <= 0 for _, b in limits):
        return None, "the equilibrium offset leaves no room", math.nan
    prog = MathematicalProgram()
    with np.errstate(invalid="ignore"):
        Q = prog.NewSymmetricContinuousVariables(n, "Q")
        sigma = prog.NewContinuousVariables(1, "sigma")[0]
        prog.AddBoundingBoxConstraint(0.0, math.inf if slack else 0.0, sigma)
        widen = (1.0 - _TIGHTEN) * (1.0 + sigma)
        for A, M in wb.closed_maps(h):
            closed = M @ Q
            for w in wb.hold_vertices(A, h):
                M = np.block([
                    [lam * Q, np.zeros((n, 1)), closed.T],
                    [np.zeros((1, n)), np.array([[1.0 - lam]]), w[None, :]],
                    [closed, w[:, None], Q],
                ])  # fmt: skip
                prog.AddPositiveSemidefiniteConstraint(M - settings.lmi_margin * np.eye(2 * n + 1))
        prog.AddLinearConstraint(room**2 * widen - wb.K @ Q @ wb.K >= 0)
        for i, bound in limits:
            prog.AddLinearConstraint(bound**2 / level * widen - Q[i, i] >= 0)
        prog.AddLinearCost(Q[0, 0] + sigma)
    result, _ = engine.solve(prog, solvers)
    status = result.get_solution_result().name
    if not result.is_success():
        return None, status, math.nan
    Qv = result.GetSolution(Q)
    P = np.linalg.inv((Qv + Qv.T) / 2.0)
    return (P + P.T) / 2.0, status, float(result.GetSolution(sigma))


#: 1 - lam of the screening scripts' slack programs (analysis/*_flat_rate.py).
SCREENING_GRID = (0.01, 0.03)


def screen_shape(wb: WindRateBlock, settings, solvers, level: float = 1.01) -> dict | None:
    """The slack program of ``wb`` (:func:`solve_shape` with ``slack``) at each 1 - lam of
    :data:`SCREENING_GRID`, the best by (sigma, extent): a screening result, not a check.

    Returns None when no multiplier gives a positive definite P, else a dict: sigma;
    extent (m, sqrt(level Q_11) + |G_1| W); one_minus_lambda; Q ((n, n) list); shares
    (what binds: each bounded quantity's square over its room's square, <= 1 + sigma).
    """
    found = []
    for one_minus in SCREENING_GRID:
        P, _, sigma = solve_shape(wb, level, 1.0 - one_minus, settings, solvers, slack=True)
        if P is None or not np.all(np.isfinite(P)) or np.linalg.eigvalsh(P)[0] <= 0:
            continue
        Q = np.linalg.inv(P)
        extent = math.sqrt(level * Q[0, 0]) + abs(float(wb.G[0])) * wb.wind
        shares = {"feedback": float(wb.K @ Q @ wb.K) / wb.feedback_room() ** 2}
        shares.update({f"e[{i}]": level * float(Q[i, i]) / b**2 for i, b in wb.limits()})
        found.append((sigma, extent, one_minus, Q.tolist(), shares))
    if not found:
        return None
    sigma, extent, one_minus, Q, shares = min(found, key=lambda f: f[:3])
    return {"sigma": sigma, "extent": extent, "one_minus_lambda": one_minus, "Q": Q,
            "shares": {k: round(v, 3) for k, v in shares.items()}}  # fmt: skip


def recheck(wb: WindRateBlock, P: np.ndarray, lam: float, level: float) -> float:
    """Worst margin (>= 0: all hold), numpy only: the S-lemma matrix at lam for every gain
    vertex and disturbance vertex, the feedback room on {xi'P xi <= 1} and every design
    bound on the in-between set (level c)."""
    if np.linalg.eigvalsh(P)[0] <= 0:
        return -1.0
    h = wb.drift.hold_period
    P_inv = np.linalg.inv(P)
    margins = [wb.feedback_room() - math.sqrt(max(wb.K @ P_inv @ wb.K, 0.0))]
    margins += [b - math.sqrt(level * P_inv[i, i]) for i, b in wb.limits()]
    for A, closed in wb.closed_maps(h):
        margins += [_lemma_margin(P, closed, w, lam) for w in wb.hold_vertices(A, h)]
    return float(min(margins))


def level_of(wb: WindRateBlock, P: np.ndarray) -> float:
    """The in-between level c of {xi'P xi <= 1} (sampled_rate's S-lemma bound)."""
    return in_between_level(
        wb.block, P, wb.K, wb.drift, method="s-lemma",
        vertices=lambda s: np.stack(box_vertices(wb.in_between_box(s))),
    )  # fmt: skip


@dataclass(frozen=True)
class WindRateSolution:
    """One block's certificate under the wind-rate assumption.

    Attributes:
        wb: the block, its feedback and offset.  P: (n, n) of xi = e - G w at the samples.
        multiplier: lam.  margin: :func:`recheck`'s.  level: c of the in-between set.
    """

    wb: WindRateBlock
    P: np.ndarray
    multiplier: float
    margin: float
    level: float

    @property
    def extents(self) -> np.ndarray:
        """(n,) max |e_i| on the in-between set: sqrt(c Q_ii) + |G_i| W."""
        ellipsoid = np.sqrt(self.level * np.diag(np.linalg.inv(self.P)))
        return ellipsoid + np.abs(self.wb.G) * self.wb.wind


def solve_gains(wb: WindRateBlock, settings, solvers) -> WindRateSolution | None:
    """The smallest position extent of ``wb`` (its K fixed) over the multiplier grid, each
    candidate kept only when :func:`recheck` passes at its own level."""
    best = None
    for one_minus in _ONE_MINUS_LAMBDA:
        lam = 1.0 - one_minus
        P, _, _ = solve_shape(wb, _LEVEL_GUESS, lam, settings, solvers)
        if P is None or not np.all(np.isfinite(P)):
            continue
        try:
            level = level_of(wb, P)
            margin = recheck(wb, P, lam, level)
        except np.linalg.LinAlgError:
            continue
        if margin < 0:
            continue
        solution = WindRateSolution(wb, P, lam, margin, level)
        if best is None or solution.extents[0] < best.extents[0]:
            best = solution
    return best
