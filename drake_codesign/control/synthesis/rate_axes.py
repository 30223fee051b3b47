"""Flat-rate per-axis synthesis: one SOS program per block, stated through the engine.

The x, y, z blocks (:func:`~drake_codesign.control.rate_blocks.rate_blocks`: the chains
of :mod:`drake_codesign.control.flat_rate`, solver-free) each get a quadratic V_k = e' P e
and a linear feedback K e; the set is {max(V_x, V_y, V_z) <= 1}.

With ``settings.hold_period`` the blocks also carry the proven inter-sample allowance of
the sample-and-hold (:mod:`drake_codesign.control.hold_allowance`,
:func:`~drake_codesign.control.rate_blocks.allowance_of`). The allowance depends on the solved
(P, K) through their feedback rates, so :func:`synthesize_rate_axes` iterates: solve with
an allowance, recompute it from the solution, keep the solution when the recomputed one
is within what the blocks carried, else solve again with the larger one.

The conditions, in the variables Q = P^-1 and Y = K Q (convex for a fixed S-procedure
multiplier lam, searched on a grid as in :mod:`drake_codesign.control.synthesis.axes`), are
polynomial SOS conditions in Drake indeterminates (:func:`drake_codesign.control.synthesis.engine.
add_sos`): for every gain vertex the quadratic form in (z, s)

    -2 z' (A Q + B Y) z - lam z' Q z - 2 s d' z + lam s^2

is SOS for every disturbance vertex d (the S-procedure form of dV/dt <= 0 on {V = 1} for
every d in the box; z -> -z maps d to -d, so (d_v, +-d_u) are the vertices), and with a
pole radius r the form (z, y) -> r z'Qz + 2 z'(A Q + B Y) y + r y'Qy is SOS. The
ellipsoid-in-slab conditions |K e| <= V and |e_i| <= limit on {V_k <= 1} are genuine
matrix inequalities ([[V^2, Y], [Y', Q]] >= 0) and linear bounds on Q_ii. Every solution
is re-checked with numpy on (P, K)
(:func:`~drake_codesign.control.rate_blocks.recheck`) before it is kept.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np
from pydrake.solvers import MathematicalProgram
from pydrake.symbolic import Polynomial, Variables

from drake_codesign.control.flat_rate import RotorBudget
from drake_codesign.control.hold_allowance import BlockRates, HoldAllowance, HoldInfeasibleError
from drake_codesign.control.rate_blocks import (
    RateBlock,
    allowance_of,
    budget,
    rate_blocks,
    recheck,
)
from drake_codesign.control.synthesis import engine
from drake_codesign.control.synthesis.axes import (
    search_multipliers,
    shrunk_to_pass,
    solve_blocks,
)
from drake_codesign.control.synthesis.engine import StepReport, SynthesisError
from drake_codesign.control.synthesis.settings import SynthesisSettings

_TIGHTEN = 1e-5
_LAMBDA_GRID = tuple(np.geomspace(0.05, 60.0, 16))
_HOLD_ITERATIONS = 8  # allowance fixed-point rounds (synthesize_rate_axes)
_HOLD_INFLATION = 1.1  # each round carries the recomputed allowance raised by this factor


def _shrunk_to_pass(block: RateBlock, P: np.ndarray, K: np.ndarray):
    """:func:`drake_codesign.control.synthesis.axes.shrunk_to_pass` with :func:`recheck`."""
    return shrunk_to_pass(recheck, block, P, K)


def _quadratic_form(prog: MathematicalProgram, matrix: np.ndarray, name: str):
    """The quadratic form u' matrix u in new indeterminates u: (Polynomial, u)."""
    u = prog.NewIndeterminates(matrix.shape[0], name)
    with np.errstate(invalid="ignore"):
        expression = u @ matrix @ u
    return Polynomial(expression, Variables(u)), u


def _solve_block(block: RateBlock, lam: float, settings: SynthesisSettings, solvers):
    """The convex (Q, Y) SOS program of one block for multiplier lam: (P, K, status, name)."""
    n = block.size
    prog = MathematicalProgram()
    with np.errstate(invalid="ignore"):
        Q = prog.NewSymmetricContinuousVariables(n, "Q")
        Y = prog.NewContinuousVariables(1, n, "Y")
        tau = prog.NewContinuousVariables(1, "tau")[0]
        for A, B in block.vertex_matrices():
            closed = A @ Q + B @ Y
            top = -(closed + closed.T) - lam * Q
            for d in block.disturbance_vertices():
                M = np.block([[top, -d[:, None]], [-d[None, :], np.array([[lam]])]])
                p, u = _quadratic_form(prog, M, "zs")
                engine.add_sos(prog, p, list(u), 1, margin=settings.lmi_margin, min_degree=1,
                               name="invariance")  # fmt: skip
            if settings.max_pole_radius is not None:
                r = settings.max_pole_radius
                N = np.block([[r * Q, closed], [closed.T, r * Q]])
                p, u = _quadratic_form(prog, N, "zy")
                engine.add_sos(prog, p, list(u), 1, min_degree=1, name="poles")
        c = block.feedback_limit * (1.0 - _TIGHTEN)
        # Ellipsoid in the slab |K e| <= c: a genuine matrix inequality.
        prog.AddPositiveSemidefiniteConstraint(np.block([[np.array([[c * c]]), Y], [Y.T, Q]]))
        for i, bound in block.state_limits:
            prog.AddLinearConstraint(Q[i, i] <= (bound * (1.0 - _TIGHTEN)) ** 2)
        prog.AddLinearConstraint(Q[0, 0] <= tau)
        prog.AddLinearCost(tau)
    result, used = engine.solve(prog, solvers)
    status = result.get_solution_result().name
    if not result.is_success():
        return None, None, status, used
    Q_value = result.GetSolution(Q)
    P = np.linalg.inv((Q_value + Q_value.T) / 2.0)
    P = (P + P.T) / 2.0
    return P, (result.GetSolution(Y) @ P).reshape(n), status, used


@dataclass(frozen=True)
class RateAxisSolution:
    """The ellipsoid and gain of one block (see :class:`~.axes.AxisSolution`).

    Attributes:
        block: what was solved.  P: (n, n).  K: (n,).  multiplier: lam of the kept solve.
        margin: the numpy re-check's worst margin.  status: solver status.
        wall_time_s: time of the block's search, s.
        shrink: the factor f the near-miss shrink applied to the solver's P (P = f
            P_solver; 1: none, :func:`~.axes.shrunk_to_pass`).
    """

    block: RateBlock
    P: np.ndarray
    K: np.ndarray
    multiplier: float
    margin: float
    status: str
    wall_time_s: float
    shrink: float = 1.0

    @property
    def extents(self) -> np.ndarray:
        """(n,) max |e_i| over the block's ellipsoid."""
        return np.sqrt(np.diag(np.linalg.inv(self.P)))


def solve_block(block: RateBlock, settings: SynthesisSettings, solvers, progress=None):
    """The smallest position extent of one block over a multiplier grid, refined.

    Args:
        progress: called as progress(lam, extent or NaN, status, accepted, seconds, solver).
    Returns the :class:`RateAxisSolution`, or None when no candidate passes :func:`recheck`.
    """
    began = time.perf_counter()
    best = search_multipliers(
        block,
        _LAMBDA_GRID,
        lambda lam: (*_solve_block(block, lam, settings, solvers), True),
        _shrunk_to_pass,
        settings.max_pole_radius,
        progress,
    )
    if not best:
        return None
    return RateAxisSolution(block, best["P"], best["K"], best["lam"], best["margin"],
                            best["status"], time.perf_counter() - began,
                            best["shrink"])  # fmt: skip


@dataclass(frozen=True)
class RateSynthesisResult:
    """The three block solutions of a flat-rate synthesis.

    Attributes:
        settings: what was synthesized.  budget: the rotor budget the blocks were sized by.
        blocks: (x, y, z).  K: (3, 10) feedback [k_t, v_x, v_y] = K e.
        steps: one report per solver call.  solver: solver(s) used.  wall_time_s: s.
        allowance: with ``settings.hold_period``: the allowance the blocks carry (None
            without).  required: the allowance recomputed from the solution (within
            ``allowance``: the hold is proven).
    """

    settings: SynthesisSettings
    budget: RotorBudget
    blocks: tuple[RateAxisSolution, RateAxisSolution, RateAxisSolution]
    K: np.ndarray
    steps: tuple[StepReport, ...]
    solver: str
    wall_time_s: float
    allowance: HoldAllowance | None = None
    required: HoldAllowance | None = None

    def error_bounds(self) -> np.ndarray:
        """(10,) max |e_i| over the product set."""
        bounds = np.zeros(10)
        for solution in self.blocks:
            bounds[list(solution.block.indices)] = solution.extents
        return bounds


def _solve_blocks(settings: SynthesisSettings, blocks, progress):
    return solve_blocks(
        blocks,
        lambda block, solvers, report: solve_block(block, settings, solvers, report),
        settings,
        10,
        lambda block: (
            f"disturbance {block.disturbance:.3g} m/s^2, feedback limit {block.feedback_limit:.3g}"
            + (
                f", ratio drift {block.input_disturbance:.3g} 1/s^2"
                if block.input_disturbance
                else ""
            )
        ),  # fmt: skip
        progress,
    )


def synthesize_rate_axes(settings: SynthesisSettings, progress=None) -> RateSynthesisResult:
    """Solves the x, y and z blocks of a flat-rate ``settings``.

    With ``settings.hold_period``: rounds of (solve with an allowance, recompute it from
    the solution with :func:`allowance_of`) from the allowance of zero feedback rates, each
    carrying the last recomputed one raised by _HOLD_INFLATION, until the recomputed
    allowance is within the carried one (at most _HOLD_ITERATIONS rounds).

    Raises:
        InconsistentLimitsError: the limits leave no room for a controller.
        SynthesisError: a block has no valid certificate (message: block, statuses), or
            the hold allowance has no fixed point at this hold period.
    """
    start = time.perf_counter()
    rotors = budget(settings)
    allowance = required = None
    if settings.hold_period is None:
        solutions, K, steps, used_solvers = _solve_blocks(settings, rate_blocks(settings), progress)
    else:
        zero = BlockRates(0.0, 0.0, 0.0)
        steps, used_solvers = [], set()
        try:
            required = allowance_of(settings, rate_blocks(settings), [None] * 3, [None] * 3,
                                    rates=(zero, zero, zero))  # fmt: skip
        except HoldInfeasibleError as error:
            raise SynthesisError(f"hold allowance: {error}") from None
        for _ in range(_HOLD_ITERATIONS):
            allowance = required
            blocks = rate_blocks(settings, allowance)
            solutions, K, round_steps, round_solvers = _solve_blocks(settings, blocks, progress)
            steps += round_steps
            used_solvers |= round_solvers
            try:
                required = allowance_of(settings, blocks, [b.P for b in solutions],
                                        [b.K for b in solutions])  # fmt: skip
            except HoldInfeasibleError as error:
                raise SynthesisError(f"hold allowance: {error}") from None
            if allowance.covers(required):
                break
            required = replace(
                required,
                thrust_drift=max(required.thrust_drift, allowance.thrust_drift) * _HOLD_INFLATION,
                ratio_drift=max(required.ratio_drift, allowance.ratio_drift) * _HOLD_INFLATION,
                velocity_disturbance=max(
                    required.velocity_disturbance, allowance.velocity_disturbance
                )
                * _HOLD_INFLATION,
            )
        else:
            raise SynthesisError(
                f"hold allowance: no fixed point in {_HOLD_ITERATIONS} rounds at hold "
                f"{settings.hold_period:g} s (last carried ratio drift "
                f"{allowance.ratio_drift:.3g} 1/s^2, thrust drift {allowance.thrust_drift:.3g} "
                f"m/s^2; the solution needs {required.ratio_drift:.3g}, "
                f"{required.thrust_drift:.3g})"
            )
    return RateSynthesisResult(settings, rotors, tuple(solutions), K, tuple(steps),
                               ", ".join(sorted(used_solvers)),
                               time.perf_counter() - start, allowance, required)  # fmt: skip
