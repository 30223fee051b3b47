"""A sampled-data (discrete-time) certificate of the flat-rate law flown with a held wrench:
its synthesis.

The conditions, their derivation and their numpy re-check are solver-free
(:mod:`drake_codesign.control.sampled_checks`): the one-hold map of each block of
:func:`~drake_codesign.control.rate_blocks.rate_blocks`, e_{k+1} = (Ad(gamma_k) +
Bd(gamma_k) K) e_k + w_k with |w_k,j| <= W_j, keeps the sample-time set {V <= 1} when, for
both gain vertices and every vertex of the box W, the linear matrix inequality in
Q = P^-1, Y = K Q (the S-lemma, lossless for one quadratic constraint)::

    [[lam Q, 0, (Ad Q + Bd Y)'], [0, 1 - lam, w'], [Ad Q + Bd Y, w, Q]] >= 0

holds for some lam in (0, 1) (a genuine matrix inequality, a PSD constraint; lam on a grid).
Each candidate's in-between level c is then computed and the candidate kept only when the
numpy re-check passes at that level (:func:`solve_sampled_block`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from pydrake.solvers import MathematicalProgram

from drake_codesign.control.hold_allowance import HoldInfeasibleError
from drake_codesign.control.rate_blocks import RateBlock, rate_blocks
from drake_codesign.control.sampled_checks import (
    SampledBlockSolution,
    SampledDrift,
    box_vertices,
    discrete_vertices,
    effect_box,
    in_between_level,
    recheck_sampled,
    sampled_drift,
)
from drake_codesign.control.synthesis import engine
from drake_codesign.control.synthesis.engine import SynthesisError
from drake_codesign.control.synthesis.settings import SynthesisSettings

_TIGHTEN = 1e-5
#: 1 - lam of the S-lemma multiplier grid (the contraction per hold is O(h)).
_ONE_MINUS_LAMBDA = tuple(np.geomspace(5e-4, 0.1, 14))
_LEVEL_ROUNDS = 6  # in-between level fixed-point rounds
#: the level the program's state bounds first assume, per in-between bound (raised when
#: no candidate passes); the S-lemma bound's levels lie near 1.
_FIRST_GUESS = {"triangle": 1.2, "s-lemma": 1.01}


def _solve(block: RateBlock, drift: SampledDrift, level: float, lam: float, settings, solvers):
    """The (Q, Y) program for one multiplier: (P, K) or (None, None), status, solver."""
    n, h = block.size, drift.hold_period
    prog = MathematicalProgram()
    box = effect_box(block, drift, h)
    margin = settings.lmi_margin
    with np.errstate(invalid="ignore"):  # numpy's NaN checks on symbolic entries
        Q = prog.NewSymmetricContinuousVariables(n, "Q")
        Y = prog.NewContinuousVariables(1, n, "Y")
        for Ad, Bd in discrete_vertices(block, h):
            closed = Ad @ Q + Bd @ Y
            for w in box_vertices(box):
                M = np.block([
                    [lam * Q, np.zeros((n, 1)), closed.T],
                    [np.zeros((1, n)), np.array([[1.0 - lam]]), w[None, :]],
                    [closed, w[:, None], Q],
                ])  # fmt: skip
                # A genuine matrix inequality (S-lemma of one quadratic constraint).
                prog.AddPositiveSemidefiniteConstraint(M - margin * np.eye(2 * n + 1))
        c = block.feedback_limit * (1.0 - _TIGHTEN)
        prog.AddPositiveSemidefiniteConstraint(np.block([[np.array([[c * c]]), Y], [Y.T, Q]]))
        for i, bound in block.state_limits:
            prog.AddLinearConstraint(Q[i, i] <= bound**2 * (1.0 - _TIGHTEN) / level)
        prog.AddLinearCost(Q[0, 0])
    result, used = engine.solve(prog, solvers)
    status = result.get_solution_result().name
    if not result.is_success():
        return None, None, status, used
    Qv = result.GetSolution(Q)
    P = np.linalg.inv((Qv + Qv.T) / 2.0)
    P = (P + P.T) / 2.0
    return P, (result.GetSolution(Y) @ P).reshape(n), status, used


def solve_sampled_block(
    block: RateBlock, drift: SampledDrift, settings, solvers, log=None, used: set | None = None
):
    """The smallest in-between position extent over the multiplier grid.

    The program tightens the state bounds by a guessed level c (they must hold on
    {V <= c}); every candidate's own level is then computed (:func:`in_between_level`) and
    the candidate kept only when :func:`recheck_sampled` passes at that level. When none
    passes, the guess is raised to the smallest level seen and the grid solved again.

    Returns the :class:`SampledBlockSolution`, or None when nothing passes the re-checks.
    """
    method = settings.in_between_bound
    guess = _FIRST_GUESS[method]
    for _ in range(_LEVEL_ROUNDS):
        best = None
        needed = math.inf
        for one_minus in _ONE_MINUS_LAMBDA:
            lam = 1.0 - one_minus
            P, K, status, name = _solve(block, drift, guess, lam, settings, solvers)
            if used is not None:
                used.add(name)
            if P is None or not (np.all(np.isfinite(P)) and np.all(np.isfinite(K))):
                if log:
                    log(f"  {block.name} c={guess:.3f} lam=1-{one_minus:.2g}: {status}")
                continue
            try:
                if np.linalg.eigvalsh(P)[0] <= 0:
                    raise np.linalg.LinAlgError("P is not positive definite")
                level = in_between_level(block, P, K, drift, method=method)
                margin = recheck_sampled(block, P, K, drift, level)
                extent = math.sqrt(level * np.linalg.inv(P)[0, 0])
            except np.linalg.LinAlgError as error:
                if log:
                    log(f"  {block.name} c={guess:.3f} lam=1-{one_minus:.2g}: rejected ({error})")
                continue
            if log:
                log(f"  {block.name} c={guess:.3f} lam=1-{one_minus:.2g}: extent {extent:.4g}"
                    f" level {level:.4f} margin {margin:.2g}")  # fmt: skip
            needed = min(needed, level)
            if margin >= 0 and (best is None or extent < best[0]):
                best = (extent, SampledBlockSolution(block, P, K, lam, margin, level))
        if best is not None:
            return best[1]
        if not math.isfinite(needed) or needed <= guess:
            return None
        guess = needed * 1.02
    return None


@dataclass(frozen=True)
class SampledSynthesisResult:
    """The x, y, z sampled-data certificates of a flat-rate ``settings`` with a hold.

    Attributes:
        settings, drift, blocks (x, y, z), K (3, 10), wall_time_s, solver (names used).
    """

    settings: SynthesisSettings
    drift: SampledDrift
    blocks: tuple[SampledBlockSolution, SampledBlockSolution, SampledBlockSolution]
    K: np.ndarray
    wall_time_s: float
    solver: str = ""

    def error_bounds(self) -> np.ndarray:
        """(10,) max |e_i| on the in-between set."""
        bounds = np.zeros(10)
        for b in self.blocks:
            bounds[list(b.block.indices)] = b.extents
        return bounds

    def sample_bounds(self) -> np.ndarray:
        """(10,) max |e_i| on the sample-time set."""
        bounds = np.zeros(10)
        for b in self.blocks:
            bounds[list(b.block.indices)] = b.sample_extents
        return bounds


def synthesize_sampled(settings: SynthesisSettings, log=None) -> SampledSynthesisResult:
    """Sampled-data certificates of the three blocks at ``settings.hold_period``.

    Raises:
        SynthesisError: no drift bound at this hold, or a block has no certificate.
    """
    if settings.hold_period is None or settings.crackle is None:
        raise SynthesisError("a sampled-data certificate needs hold_period and crackle")
    start = time.perf_counter()
    try:
        drift = sampled_drift(settings)
    except HoldInfeasibleError as error:
        raise SynthesisError(f"hold drift: {error}") from None
    solvers = engine.choose_solvers(settings.solver)
    solutions, used = [], set()
    K = np.zeros((3, 10))
    for block in rate_blocks(settings):
        solution = solve_sampled_block(block, drift, settings, solvers, log, used)
        if solution is None:
            raise SynthesisError(
                f"block {block.name}: no sampled-data certificate at hold "
                f"{settings.hold_period:g} s"
            )
        solutions.append(solution)
        K[block.output, list(block.indices)] = solution.K
    return SampledSynthesisResult(settings, drift, tuple(solutions), K,
                                  time.perf_counter() - start, ", ".join(sorted(used)))  # fmt: skip
