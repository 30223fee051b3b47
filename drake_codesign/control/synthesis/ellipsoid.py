"""SOS synthesis of the tracking controller and its invariant set (paper Sec. V).

The bilinear problem (V and the controller/multipliers multiply each other) is solved as
in the paper by the alternating direction algorithm (Smith, Yin, Arcak, CDC 2019):

1. :func:`initial_step` -- a convex start: with Q = P^-1 and Y = K Q the conditions of
   :mod:`drake_codesign.control.synthesis.lmi` become jointly linear in (Q, Y) for one common
   multiplier lam, which is found by a 1-D search.
2. :func:`controller_step` -- V fixed: the controller K and one multiplier per vertex,
   maximizing the worst slack t of the vertex conditions.
3. :func:`lyapunov_step` -- K and the multipliers fixed: V, minimizing the objective
   (log-volume, the largest position bound or the largest bound of all errors) while
   every condition keeps a small margin.

Steps 2 and 3 alternate until the objective stops improving. Every candidate is
re-checked with :func:`drake_codesign.control.synthesis.lmi.check_conditions` (numpy, own
multipliers) before it replaces the last valid one, so a solver failure or an
inaccurate solution never reaches a certificate.

The degree-2 SOS conditions are passed to the solver as their Gram-matrix LMIs
(``AddLinearMatrixInequalityConstraint``); the vertex split replaces multipliers in the
disturbance and sector variables (:mod:`drake_codesign.control.synthesis.uncertain_model`), so the
programs stay small: 8 indeterminates, 9x9 Gram matrices, one per vertex.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from pydrake.solvers import MathematicalProgram, MathematicalProgramResult

from drake_codesign.control.synthesis import engine
from drake_codesign.control.synthesis.engine import (
    StepReport,
    SynthesisError,
    choose_solvers,
    peak_memory_mib,
)
from drake_codesign.control.synthesis.lmi import (
    ConditionCheck,
    check_conditions,
    refined_multipliers,
    vertex_matrices,
)
from drake_codesign.control.synthesis.settings import SynthesisSettings
from drake_codesign.control.synthesis.uncertain_model import UncertainLinearModel, build_model

_LOG = logging.getLogger(__name__)
_POSITION = (0, 1, 2)
_TIGHTEN = 1e-5  # relative tightening of the input/attitude limits inside the solver
_GAP_TOLERANCE = 1e-8  # Clarabel's default


@dataclass(frozen=True)
class SynthesisResult:
    """The best valid (P, K) found, with the record of every step.

    Attributes:
        settings: what was synthesized.
        model: the polytopic model the conditions were imposed on.
        P: (8, 8) V = e' P e, the certified set is {V <= 1}.
        K: (3, 8) feedback [k_t, k_x, k_y] = K e (added to the feed-forward).
        objective: the objective value of (P, K) (see :func:`objective_value`).
        check: the numeric re-check of (P, K).
        steps: every step, in order.
        solver: the solver(s) used.
        wall_time_s: total synthesis time, s.
    """

    settings: SynthesisSettings
    model: UncertainLinearModel
    P: np.ndarray
    K: np.ndarray
    objective: float
    check: ConditionCheck
    steps: tuple[StepReport, ...]
    solver: str
    wall_time_s: float


def objective_value(P: np.ndarray, objective: str) -> float:
    """The objective of V = e'Pe <= 1: log-volume (up to a constant) or the largest bound."""
    if objective == "volume":
        return float(-0.5 * np.linalg.slogdet(P)[1])
    bounds = np.sqrt(np.diag(np.linalg.inv(P)))
    return float(bounds[list(_POSITION)].max() if objective == "position" else bounds.max())


def _symmetric_basis(n: int) -> list[np.ndarray]:
    basis = []
    for i in range(n):
        for j in range(i, n):
            E = np.zeros((n, n))
            E[i, j] = E[j, i] = 1.0
            basis.append(E)
    return basis


def _add_affine_lmis(prog: MathematicalProgram, matrices_of, x, n_x: int) -> None:
    """Adds matrices_of(x) >= 0 for an affine map x -> (n, s, s) of decision variables x."""
    base = matrices_of(np.zeros(n_x))
    slopes = []
    for k in range(n_x):
        unit = np.zeros(n_x)
        unit[k] = 1.0
        slopes.append(matrices_of(unit) - base)
    slopes = np.array(slopes)  # (n_x, n, s, s)
    used = np.abs(slopes).reshape(n_x, base.shape[0], -1).max(axis=2) > 0  # (n_x, n)
    for i in range(base.shape[0]):
        active = np.flatnonzero(used[:, i])
        prog.AddLinearMatrixInequalityConstraint(
            [base[i]] + [slopes[k, i] for k in active], [x[k] for k in active]
        )


def _solve(prog: MathematicalProgram, solvers: list) -> tuple[MathematicalProgramResult, str]:
    """The engine's solve (:func:`drake_codesign.control.synthesis.engine.solve`) at Clarabel's
    default gap tolerance, which this path has always used."""
    return engine.solve(prog, solvers, gap_tolerance=_GAP_TOLERANCE)


def _bound_lmi(n: int, index: int, bound_sq: float) -> np.ndarray:
    """[[P, e_i], [e_i', bound_sq]] with P = 0: the constant part of a Schur bound."""
    M = np.zeros((n + 1, n + 1))
    M[index, n] = M[n, index] = 1.0
    M[n, n] = bound_sq
    return M


def initial_step(
    model: UncertainLinearModel, settings: SynthesisSettings, lam: float, solvers: list
) -> tuple[np.ndarray, np.ndarray, float, str, str]:
    """Convex (Q, Y) program for one common multiplier lam.

    Returns (P, K, tau, status, solver); P, K are NaN when the solver failed. tau is the
    largest Q_ii over the objective's components (position, or all for delta/volume).
    """
    prog = MathematicalProgram()
    basis = _symmetric_basis(8)
    q = prog.NewContinuousVariables(len(basis), "q")
    y = prog.NewContinuousVariables(24, "y")
    tau = prog.NewContinuousVariables(1, "tau")[0]
    n_q = len(basis)

    def unpack(x):
        Q = np.tensordot(x[:n_q], basis, axes=1)
        return Q, x[n_q:].reshape(3, 8)

    def vertex_lmis(x):
        Q, Y = unpack(x)
        closed = model.A @ Q + model.B @ Y  # (n_models, 8, 8)
        top = -(closed + np.swapaxes(closed, 1, 2)) - lam * Q
        n_models, n_dist = top.shape[0], model.disturbances.shape[0]
        M = np.zeros((n_models, n_dist, 9, 9))
        M[:, :, :8, :8] = top[:, None]
        M[:, :, :8, 8] = -model.disturbances[None]
        M[:, :, 8, :8] = -model.disturbances[None]
        M[:, :, 8, 8] = lam
        M[:, :, range(9), range(9)] -= settings.lmi_margin
        return M.reshape(-1, 9, 9)

    def input_lmis(x):
        Q, Y = unpack(x)
        c = model.feedback_limits * (1.0 - _TIGHTEN)
        M = np.zeros((3, 9, 9))
        for k in range(3):
            M[k, 0, 0] = c[k] ** 2
            M[k, 0, 1:] = M[k, 1:, 0] = Y[k]
            M[k, 1:, 1:] = Q
        return M

    def pole_lmis(x):
        Q, Y = unpack(x)
        return _disk_matrices(Q, model.A @ Q + model.B @ Y, settings.max_pole_radius)

    x = np.concatenate([q, y])
    _add_affine_lmis(prog, vertex_lmis, x, len(x))
    _add_affine_lmis(prog, input_lmis, x, len(x))
    if settings.max_pole_radius is not None:
        _add_affine_lmis(prog, pole_lmis, x, len(x))
    index = {(i, j): k for k, (i, j) in enumerate((i, j) for i in range(8) for j in range(i, 8))}
    alpha_sq = (model.angle_limit * (1.0 - _TIGHTEN)) ** 2
    for i in (6, 7):
        prog.AddLinearConstraint(q[index[(i, i)]] <= alpha_sq)
    components = _POSITION if settings.objective == "position" else range(8)
    for i in components:
        prog.AddLinearConstraint(q[index[(i, i)]] <= tau)
    prog.AddLinearCost(tau)
    result, solver_name = _solve(prog, solvers)
    status = result.get_solution_result().name
    if not result.is_success():
        return np.full((8, 8), np.nan), np.full((3, 8), np.nan), math.nan, status, solver_name
    Q, Y = unpack(result.GetSolution(x))
    P = np.linalg.inv(Q)
    return (P + P.T) / 2.0, Y @ P, float(result.GetSolution(tau)), status, solver_name


def controller_step(
    P: np.ndarray, model: UncertainLinearModel, settings: SynthesisSettings, solvers: list
) -> tuple[np.ndarray, np.ndarray, float, str, str]:
    """V fixed: K and one multiplier per vertex maximizing the worst slack t.

    Returns (K, multipliers (n_vertices,), t, status, solver); NaN on solver failure.
    """
    prog = MathematicalProgram()
    n_v = model.n_vertices
    k = prog.NewContinuousVariables(24, "k")
    lam = prog.NewContinuousVariables(n_v, "lam")
    t = prog.NewContinuousVariables(1, "t")[0]
    x = np.concatenate([k, lam, [t]])

    def vertex_lmis(values):
        M = vertex_matrices(P, values[:24].reshape(3, 8), values[24 : 24 + n_v], model)
        M[:, range(9), range(9)] -= values[-1]
        return M

    c = model.feedback_limits * (1.0 - _TIGHTEN)

    def input_lmis(values):
        K = values[:24].reshape(3, 8)
        M = np.zeros((3, 9, 9))
        for i in range(3):
            M[i, :8, :8] = P
            M[i, 8, :8] = M[i, :8, 8] = K[i]
            M[i, 8, 8] = c[i] ** 2
        return M

    def pole_lmis(values):
        closed = model.A + model.B @ values[:24].reshape(3, 8)
        return _disk_matrices(P, P @ closed, settings.max_pole_radius)

    _add_affine_lmis(prog, vertex_lmis, x, len(x))
    _add_affine_lmis(prog, input_lmis, x[:24], 24)
    if settings.max_pole_radius is not None:
        _add_affine_lmis(prog, pole_lmis, x[:24], 24)
    prog.AddBoundingBoxConstraint(0.0, np.inf, lam)
    prog.AddBoundingBoxConstraint(-np.inf, 1e3, t)
    prog.AddLinearCost(-t)
    result, solver_name = _solve(prog, solvers)
    status = result.get_solution_result().name
    if not result.is_success():
        return np.full((3, 8), np.nan), np.full(n_v, np.nan), math.nan, status, solver_name
    return (
        result.GetSolution(k).reshape(3, 8),
        result.GetSolution(lam),
        float(result.GetSolution(t)),
        status,
        solver_name,
    )


def lyapunov_step(
    K: np.ndarray,
    multipliers: np.ndarray,
    model: UncertainLinearModel,
    settings: SynthesisSettings,
    solvers: list,
) -> tuple[np.ndarray, str, str]:
    """K and the multipliers fixed: the V minimizing the objective.

    Returns (P, status, solver); P is NaN when the solver failed.
    """
    prog = MathematicalProgram()
    P_var = prog.NewSymmetricContinuousVariables(8, "P")
    basis = _symmetric_basis(8)
    p = np.array([P_var[i, j] for i in range(8) for j in range(i, 8)])

    def unpack(values):
        return np.tensordot(values, basis, axes=1)

    def vertex_lmis(values):
        M = vertex_matrices(unpack(values), K, multipliers, model)
        M[:, range(9), range(9)] -= settings.lmi_margin
        return M

    c = model.feedback_limits * (1.0 - _TIGHTEN)
    alpha_sq = (model.angle_limit * (1.0 - _TIGHTEN)) ** 2

    def bound_lmis(values):
        P = unpack(values)
        rows = []
        for i in range(3):
            M = np.zeros((9, 9))
            M[:8, :8] = P
            M[8, :8] = M[:8, 8] = K[i]
            M[8, 8] = c[i] ** 2
            rows.append(M)
        for i in (6, 7):
            M = _bound_lmi(8, i, alpha_sq)
            M[:8, :8] = P
            rows.append(M)
        return np.array(rows)

    def pole_lmis(values):
        P = unpack(values)
        return _disk_matrices(P, P @ (model.A + model.B @ K), settings.max_pole_radius)

    _add_affine_lmis(prog, vertex_lmis, p, len(p))
    _add_affine_lmis(prog, bound_lmis, p, len(p))
    if settings.max_pole_radius is not None:
        _add_affine_lmis(prog, pole_lmis, p, len(p))
    if settings.objective == "volume":
        prog.AddMaximizeLogDeterminantCost(P_var)
    else:
        tau = prog.NewContinuousVariables(1, "tau")[0]
        components = _POSITION if settings.objective == "position" else range(8)
        for i in components:
            constant = _bound_lmi(8, i, 0.0)
            prog.AddLinearMatrixInequalityConstraint(
                [constant] + [_embed(E) for E in basis] + [_corner(8)], list(p) + [tau]
            )
        prog.AddLinearCost(tau)
    result, solver_name = _solve(prog, solvers)
    status = result.get_solution_result().name
    if not result.is_success():
        return np.full((8, 8), np.nan), status, solver_name
    P = result.GetSolution(P_var)
    return (P + P.T) / 2.0, status, solver_name


def _disk_matrices(W: np.ndarray, WA: np.ndarray, radius: float) -> np.ndarray:
    """[[r W, -WA'], [-WA, r W]] per vertex model, (n_models, 16, 16): >= 0 puts the poles
    of every A in |s| <= r (W = P and WA = P Acl, or W = Q and WA' = Acl Q).

    The two forms are congruent (diag(Q, Q)); the block order keeps both affine.
    """
    blocks = np.zeros((WA.shape[0], 16, 16))
    blocks[:, :8, :8] = radius * W
    blocks[:, 8:, 8:] = radius * W
    blocks[:, :8, 8:] = -np.swapaxes(WA, 1, 2)
    blocks[:, 8:, :8] = -WA
    return blocks


def _embed(E: np.ndarray) -> np.ndarray:
    M = np.zeros((9, 9))
    M[:8, :8] = E
    return M


def _corner(n: int) -> np.ndarray:
    M = np.zeros((n + 1, n + 1))
    M[n, n] = 1.0
    return M


ProgressCallback = Callable[[StepReport], None]


def synthesize(
    settings: SynthesisSettings,
    progress: ProgressCallback | None = None,
    lambda_grid: tuple[float, ...] = (0.1, 0.3, 1.0, 3.0, 6.0, 12.0, 25.0),
) -> SynthesisResult:
    """Initial step (a search over the common multiplier), then the alternation.

    Args:
        settings: limits, objective, solver.
        progress: called with each :class:`StepReport` as it completes.
        lambda_grid: the common multipliers tried by the initial step; the best is refined
            by two golden-section steps on log(lam).
    Raises:
        SynthesisError: no candidate passed the re-check (message: each step's status).
    """
    start = time.perf_counter()
    model = build_model(settings)
    solvers = choose_solvers(settings.solver)
    steps: list[StepReport] = []
    used_solvers: set[str] = set()
    best: dict = {}

    def record(step, iteration, objective, status, solver, accepted, began):
        report = StepReport(
            step,
            iteration,
            objective,
            status,
            solver,
            accepted,
            time.perf_counter() - began,
            peak_memory_mib(),
        )
        steps.append(report)
        used_solvers.add(solver)
        if progress is not None:
            progress(report)

    def offer(P, K) -> tuple[bool, float]:
        """Accepts (P, K) when valid and better than the best so far."""
        if not (np.all(np.isfinite(P)) and np.all(np.isfinite(K))):
            return False, math.nan
        try:
            check = check_conditions(P, K, model)
        except np.linalg.LinAlgError:
            return False, math.nan
        value = objective_value(P, settings.objective)
        if check.holds and (not best or value < best["objective"]):
            best.update(P=P, K=K, objective=value, check=check)
            return True, value
        return False, value

    def initial(lam: float) -> float:
        # No fallback here: at extreme multipliers numerical trouble is expected and the
        # search simply moves on (the fallback would only cost time).
        began = time.perf_counter()
        P, K, _, status, solver = initial_step(model, settings, lam, solvers[:1])
        accepted, value = offer(P, K)
        record("initial", 0, value, f"{status} (lam={lam:.3g})", solver, accepted, began)
        return value if math.isfinite(value) else math.inf

    values = [initial(lam) for lam in lambda_grid]
    for lam in refined_multipliers(lambda_grid, values):
        initial(lam)
    if not best:
        raise SynthesisError(
            "initial step: no valid certificate (" + "; ".join(f"{s.status}" for s in steps) + ")"
        )

    for iteration in range(1, settings.iterations + 1):
        began = time.perf_counter()
        K, multipliers, slack, status, solver = controller_step(best["P"], model, settings, solvers)
        accepted, _ = offer(best["P"], K) if np.all(np.isfinite(K)) else (False, math.nan)
        record("controller", iteration, slack, status, solver, accepted, began)
        if not np.all(np.isfinite(K)):
            _LOG.warning(
                "controller step %d failed (%s); keeping the last certificate", iteration, status
            )
            break
        previous = best["objective"]
        began = time.perf_counter()
        P, status, solver = lyapunov_step(K, multipliers, model, settings, solvers)
        accepted, value = offer(P, K)
        record("lyapunov", iteration, value, status, solver, accepted, began)
        if not accepted or previous - best["objective"] < settings.tolerance * abs(previous):
            break

    return SynthesisResult(
        settings=settings,
        model=model,
        P=best["P"],
        K=best["K"],
        objective=best["objective"],
        check=best["check"],
        steps=tuple(steps),
        solver="+".join(sorted(used_solvers)),
        wall_time_s=time.perf_counter() - start,
    )
