"""SOS synthesis of the tracking controller and its invariant set (paper Sec. V).

The bilinear problem (V and the controller/multipliers multiply each other) is solved as
in the paper by the alternating direction algorithm (Smith, Yin, Arcak, CDC 2019):

1. :func:`initial_step` -- a convex start: with Q = P^-1 and Y = K Q the conditions of
   :mod:`drake_codesign.control.lmi` become jointly linear in (Q, Y) for one common
   multiplier lam, which is found by a 1-D search.
2. :func:`controller_step` -- V fixed: the controller K and one multiplier per vertex,
   maximizing the worst slack t of the vertex conditions.
3. :func:`lyapunov_step` -- K and the multipliers fixed: V, minimizing the objective
   (log-volume, the largest position bound or the largest bound of all errors) while
   every condition keeps a small margin.

Steps 2 and 3 alternate until the objective stops improving. Every candidate is
re-checked with :func:`drake_codesign.control.lmi.check_conditions` (numpy, own
multipliers) before it replaces the last valid one, so a solver failure or an
inaccurate solution never reaches a certificate.

Every vertex condition is a degree-2 polynomial in Drake indeterminates stated as a
native SOS constraint through :mod:`drake_codesign.control.engine` (``add_sos``; the
solvers are the engine's, Clarabel, then SCS, then CSDP); only the ellipsoid-in-slab
bounds are written as matrix inequalities (Schur complements), which they genuinely are.
The vertex split replaces multipliers in the disturbance and sector variables
(:mod:`drake_codesign.control.uncertain_model`), so the programs stay small: 8
indeterminates, one 9-monomial SOS per vertex.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from pydrake.solvers import MathematicalProgram, MathematicalProgramResult
from pydrake.symbolic import Polynomial, Variables

from drake_codesign.control import engine
from drake_codesign.control.engine import (
    StepReport,
    SynthesisError,
    choose_solvers,
    peak_memory_mib,
)
from drake_codesign.control.lmi import ConditionCheck, check_conditions, refined_multipliers
from drake_codesign.control.settings import SynthesisSettings
from drake_codesign.control.uncertain_model import UncertainLinearModel, build_model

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


def _solve(prog: MathematicalProgram, solvers: list) -> tuple[MathematicalProgramResult, str]:
    """The engine's solve (:func:`drake_codesign.control.engine.solve`) at Clarabel's
    default gap tolerance, which this path has always used."""
    return engine.solve(prog, solvers, gap_tolerance=_GAP_TOLERANCE)


def _invariance(x, S, g, W, lam) -> Polynomial:
    """-dV/dt - lam (V - 1) with V = x'Wx and dV/dt = 2 x'(S x + g), in indeterminates x.

    In P-coordinates x = e, W = P, S = P Acl, g = P d; in Q-coordinates e = Q x,
    W = Q, S = A Q + B Y, g = d (congruent: the same condition).
    """
    with np.errstate(invalid="ignore"):
        expression = -2.0 * (x @ S @ x + x @ g) - lam * (x @ W @ x - 1.0)
    return Polynomial(expression, Variables(x))


def _add_poles(prog: MathematicalProgram, x, W, S, radius: float) -> None:
    """The closed-loop poles in |s| <= r: the form r x'Wx - 2 y'S x + r y'Wy is SOS in
    (x, y) (W = P, S = P Acl or W = Q, S = Acl Q): an engine SOS of a quadratic form."""
    y = prog.NewIndeterminates(len(x), "y")
    with np.errstate(invalid="ignore"):
        form = radius * (x @ W @ x) - 2.0 * (y @ S @ x) + radius * (y @ W @ y)
    engine.add_sos(prog, Polynomial(form, Variables(np.concatenate([x, y]))), [*x, *y], 1,
                   min_degree=1, name="poles")  # fmt: skip


def _schur(W, row, bound_sq) -> np.ndarray:
    """[[W, row'], [row, bound_sq]] (9, 9): >= 0 iff row W^-1 row' <= bound_sq (W > 0),
    i.e. |row x| <= sqrt(bound_sq) on {x' W x <= 1} (or on {z' W z <= 1} with row = Y_k,
    W = Q); a genuine matrix inequality."""
    row = np.asarray(row).reshape(1, -1)
    return np.block([[W, row.T], [row, np.array([[bound_sq]])]])


def initial_step(
    model: UncertainLinearModel, settings: SynthesisSettings, lam: float, solvers: list
) -> tuple[np.ndarray, np.ndarray, float, str, str]:
    """Convex (Q, Y) program for one common multiplier lam, through the engine.

    Every vertex condition is the SOS polynomial :func:`_invariance` in Q-coordinates
    (indeterminates z, e = Q z; basis [1, z]; margin ``settings.lmi_margin``); the input
    bounds [[c_k^2, Y_k], [Y_k', Q]] >= 0 and Q_ii <= alpha^2 for e7, e8.

    Returns (P, K, tau, status, solver); P, K are NaN when the solver failed. tau is the
    largest Q_ii over the objective's components (position, or all for delta/volume).
    """
    prog = MathematicalProgram()
    z = prog.NewIndeterminates(8, "z")
    with np.errstate(invalid="ignore"):
        Q = prog.NewSymmetricContinuousVariables(8, "Q")
        Y = prog.NewContinuousVariables(3, 8, "Y")
        tau = prog.NewContinuousVariables(1, "tau")[0]
        for A, B in zip(model.A, model.B, strict=True):
            S = A @ Q + B @ Y
            for d in model.disturbances:
                engine.add_sos(prog, _invariance(z, S, d, Q, lam), list(z), 1,
                               margin=settings.lmi_margin, name="invariance")  # fmt: skip
            if settings.max_pole_radius is not None:
                _add_poles(prog, z, Q, S, settings.max_pole_radius)
        c = model.feedback_limits * (1.0 - _TIGHTEN)
        for k in range(3):
            prog.AddPositiveSemidefiniteConstraint(_schur(Q, Y[k], c[k] ** 2))
        alpha_sq = (model.angle_limit * (1.0 - _TIGHTEN)) ** 2
        for i in (6, 7):
            prog.AddLinearConstraint(Q[i, i] <= alpha_sq)
        components = _POSITION if settings.objective == "position" else range(8)
        for i in components:
            prog.AddLinearConstraint(Q[i, i] <= tau)
        prog.AddLinearCost(tau)
    result, solver_name = _solve(prog, solvers)
    status = result.get_solution_result().name
    if not result.is_success():
        return np.full((8, 8), np.nan), np.full((3, 8), np.nan), math.nan, status, solver_name
    Q_value = result.GetSolution(Q)
    P = np.linalg.inv((Q_value + Q_value.T) / 2.0)
    P = (P + P.T) / 2.0
    return P, result.GetSolution(Y) @ P, float(result.GetSolution(tau)), status, solver_name


def controller_step(
    P: np.ndarray, model: UncertainLinearModel, settings: SynthesisSettings, solvers: list
) -> tuple[np.ndarray, np.ndarray, float, str, str]:
    """V fixed: K and one multiplier per vertex maximizing the worst slack t.

    Each vertex condition is :func:`_invariance` in P-coordinates (indeterminates e) with
    the engine's margin t, a decision variable: ``-dV/dt - lam_v (V - 1) - t (1 + |e|^2)``
    is SOS. Returns (K, multipliers (n_vertices,), t, status, solver); NaN on failure.
    """
    prog = MathematicalProgram()
    e = prog.NewIndeterminates(8, "e")
    n_v = model.n_vertices
    with np.errstate(invalid="ignore"):
        K = prog.NewContinuousVariables(3, 8, "K")
        lam = prog.NewContinuousVariables(n_v, "lam")
        t = prog.NewContinuousVariables(1, "t")[0]
        vertex = 0
        for A, B in zip(model.A, model.B, strict=True):
            S = P @ (A + B @ K)
            for d in model.disturbances:
                engine.add_sos(prog, _invariance(e, S, P @ d, P, lam[vertex]), list(e), 1,
                               margin=t, name="invariance")  # fmt: skip
                vertex += 1
            if settings.max_pole_radius is not None:
                _add_poles(prog, e, P, S, settings.max_pole_radius)
        c = model.feedback_limits * (1.0 - _TIGHTEN)
        for k in range(3):
            prog.AddPositiveSemidefiniteConstraint(_schur(P, K[k], c[k] ** 2))
    prog.AddBoundingBoxConstraint(0.0, np.inf, lam)
    prog.AddBoundingBoxConstraint(-np.inf, 1e3, t)
    prog.AddLinearCost(-t)
    result, solver_name = _solve(prog, solvers)
    status = result.get_solution_result().name
    if not result.is_success():
        return np.full((3, 8), np.nan), np.full(n_v, np.nan), math.nan, status, solver_name
    return (
        result.GetSolution(K),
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
    """K and the multipliers fixed: the V minimizing the objective, through the engine.

    Vertex conditions as in :func:`controller_step` with margin ``settings.lmi_margin``;
    the input and attitude bounds and the objective's bounds are Schur complements
    (genuine matrix inequalities). Returns (P, status, solver); P is NaN on failure.
    """
    prog = MathematicalProgram()
    e = prog.NewIndeterminates(8, "e")
    c = model.feedback_limits * (1.0 - _TIGHTEN)
    alpha_sq = (model.angle_limit * (1.0 - _TIGHTEN)) ** 2
    unit = np.eye(8)
    with np.errstate(invalid="ignore"):
        P = prog.NewSymmetricContinuousVariables(8, "P")
        vertex = 0
        for A, B in zip(model.A, model.B, strict=True):
            S = P @ (A + B @ K)
            for d in model.disturbances:
                engine.add_sos(prog, _invariance(e, S, P @ d, P, multipliers[vertex]), list(e),
                               1, margin=settings.lmi_margin, name="invariance")  # fmt: skip
                vertex += 1
            if settings.max_pole_radius is not None:
                _add_poles(prog, e, P, S, settings.max_pole_radius)
        for k in range(3):
            prog.AddPositiveSemidefiniteConstraint(_schur(P, K[k], c[k] ** 2))
        for i in (6, 7):
            prog.AddPositiveSemidefiniteConstraint(_schur(P, unit[i], alpha_sq))
        if settings.objective == "volume":
            prog.AddMaximizeLogDeterminantCost(P)
        else:
            tau = prog.NewContinuousVariables(1, "tau")[0]
            components = _POSITION if settings.objective == "position" else range(8)
            for i in components:
                prog.AddPositiveSemidefiniteConstraint(_schur(P, unit[i], tau))
            prog.AddLinearCost(tau)
    result, solver_name = _solve(prog, solvers)
    status = result.get_solution_result().name
    if not result.is_success():
        return np.full((8, 8), np.nan), status, solver_name
    P_value = result.GetSolution(P)
    return (P_value + P_value.T) / 2.0, status, solver_name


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
