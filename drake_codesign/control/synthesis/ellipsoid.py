"""SOS synthesis of the tracking controller and its invariant set (paper Sec. V).

One ellipsoid V = e' P e <= 1 and a linear feedback u_fb = K e for the hover model of
:mod:`drake_codesign.control.synthesis.uncertain_model` (numerically checked only): the
convex start of the paper program
(:func:`drake_codesign.control.synthesis.paper_program.initial_candidate`), and
``model: hover``'s certificates.

The bilinear problem (V and the controller/multipliers multiply each other) is solved as
in the paper by the alternating direction algorithm (Smith, Yin, Arcak, CDC 2019):

1. :func:`initial_step` -- a convex start: with e = Q z, Q = P^-1 and Y = K Q the
   invariance condition is a polynomial in z with coefficients affine in (Q, Y) for one
   common multiplier lam, which is found by a 1-D search.
2. :func:`controller_step` -- V fixed: the controller K and one multiplier per vertex,
   maximizing the worst slack t of the vertex conditions.
3. :func:`lyapunov_step` -- K and the multipliers fixed: V, minimizing the objective
   (log-volume, the largest position bound or the largest bound of all errors) while
   every condition keeps a small margin.

Every invariance condition, ``-dV/dt - lam (V - 1)`` SOS at each vertex (one constant
multiplier per vertex; for quadratics the S-procedure is lossless), is a polynomial in
Drake indeterminates stated through :func:`drake_codesign.control.synthesis.engine.add_sos`
(``NewSosPolynomial``: 9x9 Gram matrices in the basis [1, e], 8 indeterminates, one per
vertex). The vertex split replaces multipliers in the disturbance variables, so the
programs stay small. What is not a polynomial condition in e stays a matrix
inequality (``AddPositiveSemidefiniteConstraint``): the ellipsoid in the slabs of the
input and attitude bounds (Schur complements) and the pole disk of A + B K.

Steps 2 and 3 alternate until the objective stops improving. Every candidate is
re-checked with :func:`drake_codesign.control.synthesis.vertex_check.check_conditions`
(numpy, own multipliers) before it replaces the last valid one, so a solver failure or an
inaccurate solution never reaches a certificate.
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

from drake_codesign.control.multiplier_search import refined_multipliers
from drake_codesign.control.synthesis import engine
from drake_codesign.control.synthesis.engine import (
    StepReport,
    SynthesisError,
    choose_solvers,
    peak_memory_mib,
)
from drake_codesign.control.synthesis.settings import SynthesisSettings
from drake_codesign.control.synthesis.uncertain_model import UncertainLinearModel, build_model
from drake_codesign.control.synthesis.vertex_check import ConditionCheck, check_conditions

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
    """The engine's solve (:func:`drake_codesign.control.synthesis.engine.solve`) at Clarabel's
    default gap tolerance, which this path has always used."""
    return engine.solve(prog, solvers, gap_tolerance=_GAP_TOLERANCE)


def _flows(closed: np.ndarray, x: np.ndarray, model: UncertainLinearModel) -> list[np.ndarray]:
    """de/dt = closed_i x + d_j at every vertex (i, j), model-major: (8,) symbolic each.

    Args:
        closed: (n_models, 8, 8) A_i + B_i K (x = e) or A_i Q + B_i Y (x = z, e = Q z).
        x: (8,) the indeterminates.
    """
    linear = [closed_i @ x for closed_i in closed]
    return [flow + d for flow in linear for d in model.disturbances]


def invariance_polynomials(
    x: np.ndarray, gradient: np.ndarray, V, flows: list[np.ndarray], multipliers
) -> list[Polynomial]:
    """Per vertex v: ``-gradient . f_v - lam_v (V - 1)``, a polynomial in x (degree 2).

    Args:
        x: (8,) indeterminates; gradient: (8,) dV/de at e(x) (2 P e, or 2 z for e = Q z);
        V: V(e(x)) (symbolic); flows: de/dt per vertex (:func:`_flows`);
        multipliers: lam_v per vertex (numbers or decision variables, >= 0).
    """
    indeterminates = Variables(x)
    return [
        Polynomial(-(gradient @ flow) - lam * (V - 1.0), indeterminates)
        for flow, lam in zip(flows, multipliers, strict=True)
    ]


def _add_invariance(prog: MathematicalProgram, x, gradient, V, flows, multipliers, margin):
    """Each of :func:`invariance_polynomials` SOS in x (basis [1, x]), through
    :func:`~drake_codesign.control.synthesis.engine.add_sos` with Gram margin ``margin``."""
    for v, p in enumerate(invariance_polynomials(x, gradient, V, flows, multipliers)):
        engine.add_sos(prog, p, list(x), 1, margin=margin, name=f"invariance{v}")


def _slab(W: np.ndarray, row: np.ndarray, bound_sq) -> np.ndarray:
    """[[W, row'], [row, bound_sq]] (n+1, n+1): >= 0 puts {e' W e <= 1} in the slab
    |row . e| <= sqrt(bound_sq) (Schur complement; W = P), or, with W = Q and row = Y_k
    (e = Q z), the same for K_k = Y_k Q^-1."""
    n = W.shape[0]
    M = np.empty((n + 1, n + 1), dtype=object)
    M[:n, :n] = W
    M[:n, n] = M[n, :n] = row
    M[n, n] = bound_sq
    return M


def _add_matrix_inequality(prog: MathematicalProgram, M: np.ndarray) -> None:
    """M >= 0 for a symmetric M affine in the decision variables: a genuine matrix
    inequality (an ellipsoid in a slab, a pole region), not a polynomial condition."""
    prog.AddPositiveSemidefiniteConstraint(M.astype(object))


def initial_step(
    model: UncertainLinearModel, settings: SynthesisSettings, lam: float, solvers: list
) -> tuple[np.ndarray, np.ndarray, float, str, str]:
    """Convex (Q, Y) program for one common multiplier lam.

    With e = Q z, Q = P^-1 and Y = K Q, V = e' P e = z' Q z and dV/dt = 2 z' de/dt with
    de/dt = (A Q + B Y) z + d: the invariance condition is a polynomial in the
    indeterminates z whose coefficients are affine in (Q, Y), stated SOS in z
    (:func:`_add_invariance`). The input and attitude bounds on {V <= 1} are the
    ellipsoid-in-slab inequalities [[c_k^2, Y_k], [Y_k', Q]] >= 0 and Q_ii <= alpha^2, the
    pole disk [[r Q, -(AQ + BY)'], [-(AQ + BY), r Q]] >= 0: matrix inequalities in (Q, Y)
    (they bound the set and the closed-loop matrix, not a polynomial in e), stated as PSD
    constraints.

    Returns (P, K, tau, status, solver); P, K are NaN when the solver failed. tau is the
    largest Q_ii over the objective's components (position, or all for delta/volume).
    """
    prog = MathematicalProgram()
    # Symbolic numpy arithmetic re-reads floating-point flags a solver may leave set.
    with np.errstate(invalid="ignore"):
        z = prog.NewIndeterminates(8, "z")
        Q = prog.NewSymmetricContinuousVariables(8, "Q")
        Y = prog.NewContinuousVariables(3, 8, "Y")
        tau = prog.NewContinuousVariables(1, "tau")[0]
        closed = model.A @ Q + model.B @ Y  # (n_models, 8, 8) of expressions
        flows = _flows(closed, z, model)
        _add_invariance(prog, z, 2.0 * z, z @ Q @ z, flows, [lam] * len(flows), settings.lmi_margin)
        c = model.feedback_limits * (1.0 - _TIGHTEN)
        for k in range(3):
            _add_matrix_inequality(prog, _slab(Q, Y[k], c[k] ** 2))
        if settings.max_pole_radius is not None:
            for M in _disk_matrices(Q, closed, settings.max_pole_radius):
                _add_matrix_inequality(prog, M)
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
    K = result.GetSolution(Y) @ P
    return (P + P.T) / 2.0, K, float(result.GetSolution(tau)), status, solver_name


def controller_step(
    P: np.ndarray, model: UncertainLinearModel, settings: SynthesisSettings, solvers: list
) -> tuple[np.ndarray, np.ndarray, float, str, str]:
    """V fixed: K and one multiplier per vertex maximizing the worst slack t.

    The invariance conditions are SOS in e with the Gram margin t (:func:`_add_invariance`);
    the input bounds [[P, K_k'], [K_k, c_k^2]] >= 0 and the pole disk are matrix
    inequalities (ellipsoid in a slab, a region for the eigenvalues of A + B K).

    Returns (K, multipliers (n_vertices,), t, status, solver); NaN on solver failure.
    """
    prog = MathematicalProgram()
    # Symbolic numpy arithmetic re-reads floating-point flags a solver may leave set.
    with np.errstate(invalid="ignore"):
        e = prog.NewIndeterminates(8, "e")
        K = prog.NewContinuousVariables(3, 8, "k")
        lam = prog.NewContinuousVariables(model.n_vertices, "lam")
        t = prog.NewContinuousVariables(1, "t")[0]
        closed = model.A + model.B @ K
        flows = _flows(closed, e, model)
        _add_invariance(prog, e, 2.0 * (P @ e), e @ P @ e, flows, lam, t)
        c = model.feedback_limits * (1.0 - _TIGHTEN)
        for k in range(3):
            _add_matrix_inequality(prog, _slab(P, K[k], c[k] ** 2))
        if settings.max_pole_radius is not None:
            for M in _disk_matrices(P, P @ closed, settings.max_pole_radius):
                _add_matrix_inequality(prog, M)
        prog.AddBoundingBoxConstraint(0.0, np.inf, lam)
        prog.AddBoundingBoxConstraint(-np.inf, 1e3, t)
        prog.AddLinearCost(-t)
    result, solver_name = _solve(prog, solvers)
    status = result.get_solution_result().name
    if not result.is_success():
        nan_K, nan_lam = np.full((3, 8), np.nan), np.full(model.n_vertices, np.nan)
        return nan_K, nan_lam, math.nan, status, solver_name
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
    """K and the multipliers fixed: the V minimizing the objective.

    The invariance conditions are SOS in e with the Gram margin ``settings.lmi_margin``;
    the input and attitude bounds, the objective's bounds |e_i| <= sqrt(tau)
    ([[P, u_i], [u_i', tau]] >= 0) and the pole disk are matrix inequalities in P.

    Returns (P, status, solver); P is NaN when the solver failed.
    """
    prog = MathematicalProgram()
    # Symbolic numpy arithmetic re-reads floating-point flags a solver may leave set.
    with np.errstate(invalid="ignore"):
        e = prog.NewIndeterminates(8, "e")
        P = prog.NewSymmetricContinuousVariables(8, "P")
        closed = model.A + model.B @ K
        flows = _flows(closed, e, model)
        _add_invariance(prog, e, 2.0 * (P @ e), e @ P @ e, flows, multipliers, settings.lmi_margin)
        c = model.feedback_limits * (1.0 - _TIGHTEN)
        alpha_sq = (model.angle_limit * (1.0 - _TIGHTEN)) ** 2
        unit = np.eye(8)
        for k in range(3):
            _add_matrix_inequality(prog, _slab(P, K[k], c[k] ** 2))
        for i in (6, 7):
            _add_matrix_inequality(prog, _slab(P, unit[i], alpha_sq))
        if settings.max_pole_radius is not None:
            for M in _disk_matrices(P, P @ closed, settings.max_pole_radius):
                _add_matrix_inequality(prog, M)
        if settings.objective == "volume":
            prog.AddMaximizeLogDeterminantCost(P)
        else:
            tau = prog.NewContinuousVariables(1, "tau")[0]
            components = _POSITION if settings.objective == "position" else range(8)
            for i in components:
                _add_matrix_inequality(prog, _slab(P, unit[i], tau))
            prog.AddLinearCost(tau)
    result, solver_name = _solve(prog, solvers)
    status = result.get_solution_result().name
    if not result.is_success():
        return np.full((8, 8), np.nan), status, solver_name
    P_value = result.GetSolution(P)
    return (P_value + P_value.T) / 2.0, status, solver_name


def _disk_matrices(W: np.ndarray, WA: np.ndarray, radius: float) -> np.ndarray:
    """[[r W, -WA'], [-WA, r W]] per vertex model, (n_models, 16, 16): >= 0 puts the poles
    of every A in |s| <= r (W = P and WA = P Acl, or W = Q and WA' = Acl Q).

    The two forms are congruent (diag(Q, Q)); the block order keeps both affine.
    """
    blocks = np.empty((WA.shape[0], 16, 16), dtype=object)
    blocks[:, :8, :8] = radius * W
    blocks[:, 8:, 8:] = radius * W
    blocks[:, :8, 8:] = -np.swapaxes(WA, 1, 2)
    blocks[:, 8:, :8] = -WA
    return blocks


ProgressCallback = Callable[[StepReport], None]


def synthesize(
    settings: SynthesisSettings,
    progress: ProgressCallback | None = None,
    lambda_grid: tuple[float, ...] = (0.1, 0.3, 1.0, 3.0, 6.0, 12.0, 25.0),
    refine: bool = True,
) -> SynthesisResult:
    """Initial step (a search over the common multiplier), then the alternation.

    Args:
        settings: limits, objective, solver.
        progress: called with each :class:`StepReport` as it completes.
        lambda_grid: the common multipliers tried by the initial step; the best is refined
            by two golden-section steps on log(lam).
        refine: try the two refined multipliers (False: the grid's best only).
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
    for lam in refined_multipliers(lambda_grid, values) if refine else ():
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
