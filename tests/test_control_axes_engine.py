"""The per-axis blocks stated through the SOS engine against the hand-assembled Gram LMIs
they replace: the same optimum within solver tolerance, and the engine's re-checks."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pydrake.solvers import ClarabelSolver, MathematicalProgram

from drake_codesign.control.synthesis import axes, engine
from drake_codesign.control.synthesis.settings import PRESETS

SETTINGS = PRESETS["improved-map0-wind025"]


def _gram_lmi_block(block: axes.AxisBlock, lam: float, settings) -> np.ndarray:
    """The old formulation, written out as matrices: the Gram matrix of the invariance
    condition in the basis [z; 1] and the pole-disk matrix, each >= 0. Returns P (n, n)."""
    n = block.size
    prog = MathematicalProgram()
    with np.errstate(invalid="ignore"):
        Q = prog.NewSymmetricContinuousVariables(n, "Q")
        Y = prog.NewContinuousVariables(1, n, "Y")
        tau = prog.NewContinuousVariables(1, "tau")[0]
        d = block.disturbance_vector()
        for A, B in block.vertex_matrices():
            closed = A @ Q + B @ Y
            top = -(closed + closed.T) - lam * Q
            M = np.block([[top, -d[:, None]], [-d[None, :], np.array([[lam]])]])
            prog.AddPositiveSemidefiniteConstraint(M - settings.lmi_margin * np.eye(n + 1))
            r = settings.max_pole_radius
            prog.AddPositiveSemidefiniteConstraint(np.block([[r * Q, closed], [closed.T, r * Q]]))
        c = block.feedback_limit * (1.0 - 1e-5)
        prog.AddPositiveSemidefiniteConstraint(np.block([[np.array([[c * c]]), Y], [Y.T, Q]]))
        if block.angle_limit is not None:
            prog.AddLinearConstraint(Q[2, 2] <= (block.angle_limit * (1.0 - 1e-5)) ** 2)
        prog.AddLinearConstraint(Q[0, 0] <= tau)
        prog.AddLinearCost(tau)
    result = ClarabelSolver().Solve(prog)
    assert result.is_success()
    return np.linalg.inv(result.GetSolution(Q))


@pytest.mark.parametrize("index, lam", [(0, 1.0), (0, 3.0), (1, 2.0), (2, 1.0)])
def test_engine_block_has_the_gram_lmi_optimum(index, lam):
    """Same program, two statements: the position extents agree to solver tolerance."""
    block = axes.axis_blocks(SETTINGS)[index]
    solvers = engine.choose_solvers("Clarabel")
    P, K, status, used, sos_margin = axes._solve_block(block, lam, SETTINGS, solvers)
    assert status == "kSolutionFound" and used == "Clarabel"
    assert sos_margin > 0  # the engine's numpy re-check of every invariance SOS
    reference = _gram_lmi_block(block, lam, SETTINGS)
    ours, theirs = math.sqrt(np.linalg.inv(P)[0, 0]), math.sqrt(np.linalg.inv(reference)[0, 0])
    assert ours == pytest.approx(theirs, rel=1e-4)
    assert axes.recheck(block, P, K) > -1e-4 * block.feedback_limit


def test_engine_conditions_are_the_symbolic_dynamics():
    """The invariance polynomial the engine is given equals -dV/dt - lam (V - 1) computed
    from the block's closed-loop dynamics in numpy, at random points (numeric Q, Y)."""
    from pydrake.symbolic import Polynomial, Variables

    block = axes.axis_blocks(SETTINGS)[0]
    rng = np.random.default_rng(3)
    n, lam = block.size, 2.0
    prog = MathematicalProgram()
    z = prog.NewIndeterminates(n, "z")
    G = rng.standard_normal((n, n))
    Q = G @ G.T + np.eye(n)
    Y = rng.standard_normal((1, n))
    d = block.disturbance_vector()
    for A, B in block.vertex_matrices():
        with np.errstate(invalid="ignore"):  # symbolic numpy arithmetic
            f = axes._closed_loop_dynamics(block, A, B, Q, Y, z, d)
            p = Polynomial(-2.0 * (z @ f) - lam * (z @ Q @ z - 1.0), Variables(z))
        K = Y @ np.linalg.inv(Q)
        for _ in range(5):
            point = rng.standard_normal(n)
            e = Q @ point
            e_dot = (A + B @ K) @ e + d
            P = np.linalg.inv(Q)
            expected = -2.0 * e @ P @ e_dot - lam * (e @ P @ e - 1.0)
            value = p.Evaluate(dict(zip(z, point, strict=True)))
            assert value == pytest.approx(expected, rel=1e-9, abs=1e-9)


def test_a_near_miss_set_is_shrunk_and_a_broken_gain_stays_rejected():
    """The z block of flat map1 calm at lam 7.11: the feedback bound is active and the
    invariance condition has slack, the case the shrink is for."""
    settings = PRESETS["improved-map1-calm"]
    block = axes.axis_blocks(settings)[2]
    P, K, *_ = axes._solve_block(block, 7.11, settings, engine.choose_solvers("auto"))
    # Enlarge the set by 4e-5: the feedback reach now misses the limit by about 1e-5.
    grown = P / (1.0 + 4e-5)
    assert axes.recheck(block, grown, K) < 0
    shrunk, margin, factor = axes._shrunk_to_pass(block, grown, K)
    assert margin >= 0 and np.all(np.linalg.eigvalsh(shrunk - grown) >= 0)
    assert factor > 1.0 and np.array_equal(shrunk, grown * factor)  # recorded as applied
    assert axes._shrunk_to_pass(block, shrunk, K)[2] == 1.0  # a set that passes stays
    _, margin, factor = axes._shrunk_to_pass(block, P, 3.0 * K)
    assert margin < 0 and factor == 1.0


def test_pole_margin_sees_a_fast_gain():
    block = axes.axis_blocks(SETTINGS)[0]
    P, K, *_ = axes._solve_block(block, 2.0, SETTINGS, engine.choose_solvers("auto"))
    assert axes.pole_margin(block, K, SETTINGS.max_pole_radius) >= 0
    assert axes.pole_margin(block, 50.0 * K, SETTINGS.max_pole_radius) < 0
    assert axes.pole_margin(block, K, None) == math.inf
