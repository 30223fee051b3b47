"""The LQR baseline: Drake's LQR on the hover linearization, with its best certified level.

The gain and quadratic cost-to-go come from ``LinearQuadraticRegulator`` on the
linearization of the symbolic model (:func:`drake_codesign.control.dynamics.
symbolic_state_derivative`) at hover. Its invariant set is {e' S e <= eta} with the
*smallest* eta for which the vertex conditions of the same model the synthesis uses hold
(checked with :func:`drake_codesign.control.synthesis.vertex_check.check_conditions`);
larger levels break the input or attitude limits. The synthesis must beat this set.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.symbolic import Jacobian, Variable
from pydrake.systems.controllers import LinearQuadraticRegulator

from drake_codesign.control.dynamics import symbolic_state_derivative
from drake_codesign.control.modes import MODES
from drake_codesign.control.synthesis.settings import SynthesisSettings
from drake_codesign.control.synthesis.uncertain_model import build_model
from drake_codesign.control.synthesis.vertex_check import ConditionCheck, check_conditions


@dataclass(frozen=True)
class LqrBaseline:
    """The LQR set: V = e' P e <= 1 with P = S / eta, feedback u_fb = K e.

    Attributes:
        P: (8, 8).  K: (3, 8).  eta: the level of S that was certified (NaN: none).
        check: the conditions at that level (or at the best level tried).
    """

    P: np.ndarray
    K: np.ndarray
    eta: float
    check: ConditionCheck


def hover_linearization(settings: SynthesisSettings) -> tuple[np.ndarray, np.ndarray]:
    """(A (8, 8), B (8, 3)) of the symbolic model at hover, inputs [f_t, u_x, u_y]."""
    x = [Variable(f"x{i}") for i in range(8)]
    u = [Variable(f"u{i}") for i in range(3)]
    derivative = symbolic_state_derivative(x, u, [0.0, 0.0, 0.0], settings.assumptions())
    hover = {v: 0.0 for v in x} | {u[0]: settings.mass * settings.g, u[1]: 0.0, u[2]: 0.0}

    def evaluate(matrix):
        return np.array([[entry.Evaluate(hover) for entry in row] for row in matrix])

    return evaluate(Jacobian(derivative, x)), evaluate(Jacobian(derivative, u))


def hover_lqr(
    settings: SynthesisSettings, state_weights, input_weights
) -> tuple[np.ndarray, np.ndarray]:
    """Drake's LQR on :func:`hover_linearization`: (K (3, 8) with u_fb = K e, S (8, 8))."""
    A, B = hover_linearization(settings)
    K_lqr, S = LinearQuadraticRegulator(A, B, np.diag(state_weights), np.diag(input_weights))
    return -np.asarray(K_lqr), S


def lqr_baseline(
    settings: SynthesisSettings,
    state_weights: tuple[float, ...] = (10, 10, 10, 1, 1, 1, 1, 1),
    input_weights: tuple[float, float, float] = (1.0, 1.0, 1.0),
) -> LqrBaseline:
    """LQR gain and cost-to-go, at the smallest level that passes the vertex conditions."""
    K, S = hover_lqr(settings, state_weights, input_weights)
    model = build_model(settings)
    levels = np.geomspace(1e-4, 1e3, 57) * float(np.trace(S))
    best = None
    for eta in levels:  # invariance gets easier as eta grows; the limits get harder
        check = check_conditions(S / eta, K, model)
        if check.holds:
            return LqrBaseline(S / eta, K, float(eta), check)
        if best is None or check.invariance > best[1].invariance:
            best = (eta, check)
    return LqrBaseline(S / best[0], K, math.nan, best[1])


def lqr_axes_baseline(
    settings: SynthesisSettings,
    state_weights: tuple[float, ...] = (10, 10, 10, 1, 1, 1, 1, 1),
    input_weights: tuple[float, float, float] = (1.0, 1.0, 1.0),
) -> float | None:
    """The LQR baseline under the per-axis model (``model: axes``): the position bound, m.

    Drake's LQR on the hover linearization is decoupled by axis (thrust: z; u_x: y, phi;
    u_y: x, theta); per block, its cost-to-go is scaled to the smallest level that passes
    :func:`drake_codesign.control.axis_blocks.recheck` (the same proof conditions the synthesis
    meets). Returns the largest position extent over the blocks, or None when some block
    has no passing level. In flat mode the blocks' inputs are the ratio rates, which at
    hover are the angle rates u_x/Ix, u_y/Iy: the LQR gains are scaled to them.
    """
    from drake_codesign.control.axis_blocks import axis_blocks, recheck

    K, S = hover_lqr(settings, state_weights, input_weights)
    if MODES[settings.mode].attitude_is_ratio:
        K = K / np.array([1.0, settings.Ix, settings.Iy])[:, None]
    bound = 0.0
    for block in axis_blocks(settings):
        index = list(block.indices)
        S_block, K_block = S[np.ix_(index, index)], K[block.output, index]
        levels = np.geomspace(1e-6, 1e3, 91) * float(np.trace(S_block))
        passing = [eta for eta in levels if recheck(block, S_block / eta, K_block) >= 0]
        if not passing:
            return None
        eta = passing[0]
        bound = max(bound, math.sqrt(eta * np.linalg.inv(S_block)[0, 0]))
    return bound
