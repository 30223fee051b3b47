"""The paper's SOS program (Sec. V, eq. sosopt) on Drake's native SOS, as a proof.

Error e = [p - p_ref, v - v_ref, phi, theta] (paper mode), controller k(e) polynomial of
degree ``k_degree`` (thrust, u_x, u_y), V(e) of degree ``v_degree``, level eta = 1. The
error dynamics are written once with Drake symbolic polynomials
(:func:`error_dynamics`), with the trigonometric terms replaced by the polynomial model of
:mod:`drake_codesign.control.synthesis.trig_bounds`: its remainders join the planned acceleration
and the wind in one additive disturbance d, per axis in [d_lower, d_upper], and its tilt
gains c are intervals checked at their 8 vertices. The conditions, for every gain vertex::

    -dV/de . f(e, k(e), c, d) + lambda_c(e, d) (V - 1) - sum_l s_c,l(e, d) b_l(d)  SOS
    u_upper_j - k_j(e) - s3_j (1 - V)  SOS,   k_j(e) - u_lower_j - s4_j (1 - V)  SOS
    alpha^2 - phi^2 - s5 (1 - V)  SOS,  alpha^2 - theta^2 - s6 (1 - V)  SOS

with b_l = (d_upper_l - d_l)(d_l - d_lower_l) (the paper's d_l, S-procedure multipliers
s_c,l SOS), lambda_c free, s3..s6 >= 0. The angle conditions make the set certify the
range |phi|, |theta| <= alpha on which the remainder bounds are proven, so the result is
a proof for the true trigonometric dynamics. The bounds delta come from eq.
(delta_compute): exactly sqrt((P^-1)_ii) for a quadratic V, otherwise by the SOS program
``min tau s.t. tau - e_i^2 - s_i (1 - V) SOS`` (:func:`delta_step`).

V symmetric and k equivariant under the sign flips S_x (e1, e4, e8, d_x) and S_y
(e2, e5, e7, d_y) make every condition invariant, so its Gram matrix splits into
parity blocks (:mod:`drake_codesign.control.synthesis.engine`).

Alternation (Smith, Yin, Arcak 2019; one function per step): :func:`controller_step`
(V fixed: k and the multipliers, maximizing the common margin) and :func:`lyapunov_step`
(k and the multipliers fixed: V, minimizing the objective). Each step works in
coordinates scaled to the current set (e = D e~), which keeps the solver accurate, and
every candidate is re-checked (:func:`recheck`) before it replaces the last valid one.
"""

from __future__ import annotations

import itertools
import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
from pydrake.solvers import MathematicalProgram
from pydrake.symbolic import Expression, Monomial, Polynomial, Variable

from drake_codesign.control.synthesis.engine import (
    StepReport,
    SynthesisError,
    add_sos,
    add_sos_multiplier,
    choose_solvers,
    coefficient_map,
    monomials,
    new_free_polynomial,
    peak_memory_mib,
    problem_size,
    psd_multiplier,
    recheck_sos,
    solve,
)
from drake_codesign.control.synthesis.settings import SynthesisSettings
from drake_codesign.control.synthesis.trig_bounds import TrigModelBounds, trig_model_bounds

_LOG = logging.getLogger(__name__)
# Sign flips of the indeterminates [e1..e8, d_x, d_y, d_z] (indices).
FLIP_X = (0, 3, 7, 8)
FLIP_Y = (1, 4, 6, 9)
FLIPS = (FLIP_X, FLIP_Y)
E_FLIPS = ((0, 3, 7), (1, 4, 6))
# Parity class of each controller output: thrust even, u_x odd in S_y, u_y odd in S_x.
CONTROLLER_PARITY = {"thrust": (0, 0), "u_x": (0, 1), "u_y": (1, 0)}
OUTPUTS = ("thrust", "u_x", "u_y")
_SIDE_MARGIN = 1e-7  # Gram margin of the input/angle/delta conditions (scaled units)
_V_MARGIN = 1e-6  # Gram margin of the invariance conditions in the V step
_TIGHTEN = 1e-6  # relative tightening of input and angle limits inside the solver


@dataclass(frozen=True)
class PaperProblem:
    """The data of the program.

    Attributes:
        settings: what is synthesized (mode paper).
        trig: the proven bounds of the trigonometric model on |phi|, |theta| <= alpha.
        d_lower, d_upper: (3,) bounds of the disturbance d = -a_ref + w + g r, m/s^2.
        gain_vertices: (8, 3) vertices of the tilt-gain box [c_x, c_y, c_z].
        e: the 8 error indeterminates; d: the 3 disturbance indeterminates.
    """

    settings: SynthesisSettings
    trig: TrigModelBounds
    d_lower: np.ndarray
    d_upper: np.ndarray
    gain_vertices: np.ndarray
    e: tuple[Variable, ...]
    d: tuple[Variable, ...]

    @property
    def x(self) -> tuple[Variable, ...]:
        """All indeterminates [e, d]."""
        return self.e + self.d


def paper_problem(settings: SynthesisSettings) -> PaperProblem:
    """The program's data for ``settings`` (angle range ``settings.angle_limit``)."""
    trig = trig_model_bounds(settings.angle_limit)
    base = settings.acceleration + settings.wind
    d_lower = -base + settings.g * np.asarray(trig.remainder_lower)
    d_upper = base + settings.g * np.asarray(trig.remainder_upper)
    vertices = np.array(
        list(itertools.product(*zip(trig.gain_lower, trig.gain_upper, strict=True)))
    )
    e = tuple(Variable(f"e{i + 1}") for i in range(8))
    d = tuple(Variable(name) for name in ("d_x", "d_y", "d_z"))
    return PaperProblem(settings, trig, d_lower, d_upper, vertices, e, d)


@dataclass(frozen=True)
class Scaling:
    """e = D_e e~, d = D_d d~ (the coordinates of one step)."""

    D_e: np.ndarray
    D_d: np.ndarray


def scale(p: Polynomial, variables, factors) -> Polynomial:
    """p(D z) as a polynomial in z: each monomial's coefficient times prod D_i^alpha_i."""
    index = {v.get_id(): i for i, v in enumerate(variables)}
    terms = {}
    for m, c in p.monomial_to_coefficient_map().items():
        factor = 1.0
        for v, power in m.get_powers().items():
            factor *= float(factors[index[v.get_id()]]) ** power
        terms[m] = c * factor
    return Polynomial(terms)


def error_dynamics(
    problem: PaperProblem, k: dict[str, Polynomial], gains: np.ndarray, s: Scaling
) -> list[Polynomial]:
    """de~/dt in scaled coordinates: 8 polynomials in [e~, d~] (the module's model).

    Args:
        k: thrust (N), u_x, u_y (N m) as polynomials in e~ (i.e. k(D_e e~)).
        gains: (3,) one vertex [c_x, c_y, c_z] of the tilt-gain box.
    """
    st = problem.settings
    e = [Polynomial(Expression(v), list(problem.e)) for v in problem.e]
    d = [Polynomial(Expression(v), list(problem.d)) for v in problem.d]
    D, Dd = s.D_e, s.D_d
    phi, theta = D[6] * e[6], D[7] * e[7]
    q = (k["thrust"] - st.mass * st.g) * (1.0 / st.mass)
    g = st.g
    a_x = g * (theta - theta * theta * theta * (1 / 6) - phi * phi * theta * 0.5)
    a_x += q * theta * gains[0] + Dd[0] * d[0]
    a_y = -g * (phi - phi * phi * phi * (1 / 6)) - q * phi * gains[1] + Dd[1] * d[1]
    a_z = -g * 0.5 * (phi * phi + theta * theta) + q * gains[2] + Dd[2] * d[2]
    physical = [D[3] * e[3], D[4] * e[4], D[5] * e[5], a_x, a_y, a_z]
    physical += [k["u_x"] * (1.0 / st.Ix), k["u_y"] * (1.0 / st.Iy)]
    return [physical[i] * (1.0 / D[i]) for i in range(8)]


def _lie_derivative(V: Polynomial, problem: PaperProblem, f: list[Polynomial]) -> Polynomial:
    total = Polynomial()
    for v, fi in zip(problem.e, f, strict=True):
        total += V.Differentiate(v) * fi
    return total


def _box_polynomials(problem: PaperProblem, s: Scaling) -> list[Polynomial]:
    """b_l = (hi - d~_l)(d~_l - lo) >= 0 on the scaled disturbance box."""
    result = []
    for i, v in enumerate(problem.d):
        lo, hi = problem.d_lower[i] / s.D_d[i], problem.d_upper[i] / s.D_d[i]
        dv = Polynomial(Expression(v), list(problem.d))
        result.append((hi - dv) * (dv - lo))
    return result


@dataclass
class Multipliers:
    """Numeric S-procedure multipliers of one solution (scaled coordinates of ``scaling``).

    Attributes:
        lam: per gain vertex, lambda_c(e~, d~).
        box: per gain vertex, the three s_c,l(e~, d~) (SOS).
        inputs: {(output, "upper"/"lower"): s >= 0}.
        angles: (s5, s6) >= 0.
    """

    lam: list[Polynomial]
    box: list[list[Polynomial]]
    inputs: dict[tuple[str, str], float]
    angles: tuple[float, float]


@dataclass
class Candidate:
    """A (V, k) pair with its multipliers, in original coordinates for V and k.

    Attributes:
        V: polynomial in e (level 1).  k: thrust, u_x, u_y polynomials in e.
        multipliers: in the coordinates of ``scaling``.
        scaling: the step's scaling.
        margin: the smallest Gram eigenvalue over every condition (re-check, > 0: valid).
    """

    V: Polynomial
    k: dict[str, Polynomial]
    multipliers: Multipliers
    scaling: Scaling
    margin: float


def _v_basis(problem: PaperProblem, variables) -> list[Monomial]:
    degree = problem.settings.v_degree
    return monomials(variables, degree, 2, E_FLIPS, (0, 0))


def _k_basis(problem: PaperProblem, name: str) -> list[Monomial]:
    """The controller's monomials: degree 1..k_degree (the thrust's constant is m g, so
    that zero error on a hover reference gives the hover inputs)."""
    return monomials(problem.e, problem.settings.k_degree, 1, E_FLIPS, CONTROLLER_PARITY[name])


def _degrees(problem: PaperProblem) -> tuple[int, int, int]:
    """(half degree of the invariance SOS, degree of lambda, half degree of s_c,l)."""
    st = problem.settings
    dynamics = max(3, st.k_degree + 1)
    condition = st.v_degree - 1 + dynamics
    condition += condition % 2
    lam_degree = max(condition - st.v_degree, 0)
    return condition // 2, lam_degree, max((condition - 2) // 2, 0)


def _limits(problem: PaperProblem):
    st = problem.settings
    lower = np.asarray(st.input_lower) * (1.0 - _TIGHTEN * np.sign(st.input_lower))
    upper = np.asarray(st.input_upper) * (1.0 - _TIGHTEN * np.sign(st.input_upper))
    return lower, upper, (st.angle_limit * (1.0 - _TIGHTEN)) ** 2


def _conditions(problem, V, k, lam, box, mult_of, s: Scaling) -> list[tuple]:
    """Every condition as (kind, name, polynomial, variables, half degree, flips).

    Works for numeric and decision-variable V, k and multipliers alike, so the step that
    states a condition and the re-check that recomputes it use the same code.

    Args:
        V, k: in scaled coordinates.  lam, box: per gain vertex, lambda_c and [s_c,l].
        mult_of: (output, "upper"/"lower") or ("angle", i) -> multiplier (number or
            constant polynomial of a decision variable).
    """
    st = problem.settings
    half, _, _ = _degrees(problem)
    side_half = math.ceil(max(st.v_degree, st.k_degree) / 2)
    rows = []
    for c, gains in enumerate(problem.gain_vertices):
        p = _invariance(problem, V, k, lam[c], box[c], gains, s)
        rows.append(("invariance", f"invariance at gain vertex {c}", p, problem.x, half, FLIPS))
    lower, upper, alpha_sq = _limits(problem)
    one_minus_V = 1.0 - V
    e = problem.e
    for j, name in enumerate(OUTPUTS):
        flips = {"thrust": E_FLIPS, "u_x": (E_FLIPS[0],), "u_y": (E_FLIPS[1],)}[name]
        up = upper[j] - k[name] - mult_of((name, "upper")) * one_minus_V
        down = k[name] - lower[j] - mult_of((name, "lower")) * one_minus_V
        rows.append(("side", f"{name} <= {upper[j]:g}", up, e, side_half, flips))
        rows.append(("side", f"{name} >= {lower[j]:g}", down, e, side_half, flips))
    for i, index in enumerate((6, 7)):
        ev = Polynomial(Expression(e[index]), list(e))
        angle = alpha_sq - (s.D_e[index] ** 2) * ev * ev - mult_of(("angle", i)) * one_minus_V
        rows.append(("side", f"|e{index + 1}| <= alpha", angle, e, side_half, E_FLIPS))
    return rows


def _invariance(problem, V, k, lam, box_mult, gains, s: Scaling) -> Polynomial:
    f = error_dynamics(problem, k, gains, s)
    p = -_lie_derivative(V, problem, f) + lam * (V - 1.0)
    for multiplier, b in zip(box_mult, _box_polynomials(problem, s), strict=True):
        p -= multiplier * b
    return p


def _scaled(problem, V, k, s: Scaling):
    V_s = scale(V, problem.e, s.D_e)
    k_s = {name: scale(k[name], problem.e, s.D_e) for name in OUTPUTS}
    return V_s, k_s


def scaling_for(problem: PaperProblem, V: Polynomial) -> Scaling:
    """D_e = the extents of {V <= 1} (from its quadratic part), D_d = the box half-widths."""
    P = quadratic_part(V, problem.e)
    try:
        extents = np.sqrt(np.diag(np.linalg.inv(P)))
    except np.linalg.LinAlgError:
        extents = np.ones(8)
    if not np.all(np.isfinite(extents)) or np.any(extents <= 0):
        extents = np.ones(8)
    D_d = np.maximum(np.abs(problem.d_lower), np.abs(problem.d_upper))
    return Scaling(extents, D_d)


def quadratic_part(V: Polynomial, variables) -> np.ndarray:
    """The symmetric P of the degree-2 terms of V: (n, n)."""
    n = len(variables)
    index = {v.get_id(): i for i, v in enumerate(variables)}
    P = np.zeros((n, n))
    for m, c in coefficient_map(V).items():
        powers = m.get_powers()
        if sum(powers.values()) != 2:
            continue
        i, j = [index[v.get_id()] for v, p in powers.items() for _ in range(p)]
        P[i, j] += c / (1.0 if i == j else 2.0)
        if i != j:
            P[j, i] += c / 2.0
    return P


def _state(prog, rows, margins):
    """add_sos for every row; margins: kind -> margin (number or decision variable)."""
    return [
        add_sos(prog, p, variables, half, flips, margins[kind], name)
        for kind, name, p, variables, half, flips in rows
    ]


def _recheck(rows, constraints, result) -> float:
    """The smallest re-check eigenvalue over the numeric conditions ``rows``."""
    return min(
        recheck_sos(p, constraint, result)
        for (_, _, p, _, _, _), constraint in zip(rows, constraints, strict=True)
    )


def controller_step(
    problem: PaperProblem, V: Polynomial, k_start, solvers, build_only: bool = False
) -> tuple[Candidate | None, str, str, dict]:
    """V fixed: k, lambda_c, s_c,l, s3..s6 maximizing the common invariance margin t.

    Returns (candidate with its re-check margin, or None on solver failure; status;
    solver; problem size). ``build_only``: state the program and return its size only.
    """
    s = scaling_for(problem, V)
    V_s, _ = _scaled(problem, V, k_start, s)
    prog = MathematicalProgram()
    prog.AddIndeterminates(list(problem.x))
    k_s = {n: new_free_polynomial(prog, _k_basis(problem, n), f"k_{n}") for n in OUTPUTS}
    k_s["thrust"] += problem.settings.mass * problem.settings.g
    t = prog.NewContinuousVariables(1, "t")[0]
    prog.AddBoundingBoxConstraint(-1.0, 1.0, t)
    _, lam_degree, s_half = _degrees(problem)
    lam_basis = monomials(problem.x, lam_degree, 0, FLIPS, (0, 0))
    lam, box, box_blocks = [], [], []
    for c in range(len(problem.gain_vertices)):
        lam.append(new_free_polynomial(prog, lam_basis, f"lam{c}"))
        pairs = [add_sos_multiplier(prog, problem.x, s_half, FLIPS, f"s{c}_{i}") for i in range(3)]
        box.append([pair[0] for pair in pairs])
        box_blocks.append([pair[1] for pair in pairs])
    side_vars: dict = {}

    def mult_of(key):
        if key not in side_vars:
            side_vars[key] = prog.NewContinuousVariables(1, "s")[0]
            prog.AddBoundingBoxConstraint(0.0, np.inf, side_vars[key])
        return Polynomial({Monomial(): Expression(side_vars[key])})

    rows = _conditions(problem, V_s, k_s, lam, box, mult_of, s)
    constraints = _state(prog, rows, {"invariance": t, "side": _SIDE_MARGIN})
    prog.AddLinearCost(-t)
    size = problem_size(prog)
    if build_only:
        return None, "not solved", "", size
    result, solver = solve(prog, solvers, 1e-7)
    status = result.get_solution_result().name
    if not result.is_success():
        return None, status, solver, size
    k_num = {name: result.GetSolution(k_s[name]) for name in OUTPUTS}
    side = {key: max(float(result.GetSolution(v)), 0.0) for key, v in side_vars.items()}
    multipliers = Multipliers(
        lam=[result.GetSolution(p) for p in lam],
        box=[[psd_multiplier(result, blocks) for blocks in vertex] for vertex in box_blocks],
        inputs={key: value for key, value in side.items() if key[0] != "angle"},
        angles=(side[("angle", 0)], side[("angle", 1)]),
    )
    numeric = _conditions(
        problem, V_s, k_num, multipliers.lam, multipliers.box, _numeric_multipliers(multipliers), s
    )
    margin = _recheck(numeric, constraints, result)
    k_orig = {name: scale(k_num[name], problem.e, 1.0 / s.D_e) for name in OUTPUTS}
    return Candidate(V, k_orig, multipliers, s, margin), status, solver, size


def _numeric_multipliers(m: Multipliers):
    return lambda key: m.angles[key[1]] if key[0] == "angle" else m.inputs[key]


def lyapunov_step(
    problem: PaperProblem, candidate: Candidate, solvers
) -> tuple[Candidate | None, str, str, dict]:
    """k and the multipliers fixed: V minimizing the objective (positions or all errors).

    The containment |e_i| <= sqrt(tau) of the quadratic V is the Schur complement LMI
    [[P, u_i], [u_i', tau]] >= 0 (a genuine matrix inequality: an ellipsoid in a slab,
    exact), added with ``AddPositiveSemidefiniteConstraint``.
    """
    st = problem.settings
    if st.v_degree != 2:
        raise SynthesisError("the V step is implemented for V of degree 2 only")
    s = candidate.scaling
    m = candidate.multipliers
    _, k_s = _scaled(problem, candidate.V, candidate.k, s)
    prog = MathematicalProgram()
    prog.AddIndeterminates(list(problem.x))
    V_s = new_free_polynomial(prog, _v_basis(problem, problem.e), "V")
    rows = _conditions(problem, V_s, k_s, m.lam, m.box, _numeric_multipliers(m), s)
    constraints = _state(prog, rows, {"invariance": _V_MARGIN, "side": _SIDE_MARGIN})
    tau = prog.NewContinuousVariables(1, "tau")[0]
    P = _quadratic_matrix_of(V_s, problem.e)
    for i in range(3) if st.objective == "position" else range(8):
        # bound_i^2 = D_i^2 (P~^-1)_ii <= tau  <=>  [[P~, u_i], [u_i', tau / D_i^2]] >= 0
        M = np.full((9, 9), Expression(0.0), dtype=object)
        M[:8, :8] = P
        M[i, 8] = M[8, i] = Expression(1.0)
        M[8, 8] = Expression(tau) * (1.0 / s.D_e[i] ** 2)
        _add_psd(prog, M)
    prog.AddLinearCost(tau)
    size = problem_size(prog)
    result, solver = solve(prog, solvers, 1e-8)
    status = result.get_solution_result().name
    if not result.is_success():
        return None, status, solver, size
    V_num = result.GetSolution(V_s)
    numeric = _conditions(problem, V_num, k_s, m.lam, m.box, _numeric_multipliers(m), s)
    margin = _recheck(numeric, constraints, result)
    V_new = scale(V_num, problem.e, 1.0 / s.D_e)
    return Candidate(V_new, candidate.k, m, s, margin), status, solver, size


def _quadratic_matrix_of(V: Polynomial, variables) -> np.ndarray:
    """The symmetric matrix (of decision-variable expressions) of a quadratic form V."""
    index = {v.get_id(): i for i, v in enumerate(variables)}
    n = len(variables)
    P = np.full((n, n), Expression(0.0), dtype=object)
    for m, c in V.monomial_to_coefficient_map().items():
        i, j = [index[v.get_id()] for v, p in m.get_powers().items() for _ in range(p)]
        if i == j:
            P[i, i] = P[i, i] + c
        else:
            P[i, j] = P[i, j] + 0.5 * c
            P[j, i] = P[j, i] + 0.5 * c
    return P


def _add_psd(prog: MathematicalProgram, M: np.ndarray) -> None:
    """M (affine in decision variables) >= 0, via a new PSD matrix equal to it."""
    n = M.shape[0]
    X = prog.NewSymmetricContinuousVariables(n, "X")
    prog.AddPositiveSemidefiniteConstraint(X)
    for i in range(n):
        for j in range(i, n):
            prog.AddLinearEqualityConstraint(Expression(X[i, j]) - M[i, j] == 0)


def error_extents(problem: PaperProblem, V: Polynomial) -> np.ndarray:
    """Per-component bounds of {V <= 1}: exact sqrt((P^-1)_ii) for quadratic V, (8,)."""
    P = quadratic_part(V, problem.e)
    return np.sqrt(np.diag(np.linalg.inv(P))) * (1.0 + 1e-7)


def objective_value(problem: PaperProblem, V: Polynomial) -> float:
    """The largest bound over the objective's components."""
    extents = error_extents(problem, V)
    return float(extents[:3].max() if problem.settings.objective == "position" else extents.max())


@dataclass(frozen=True)
class PaperSynthesisResult:
    """The best valid candidate and the record of every step.

    Attributes:
        settings, problem: what was synthesized.
        V, k: the certificate's polynomials in e (Drake).
        extents: (8,) the bounds of {V <= 1}.
        margin: the re-check's smallest Gram eigenvalue (> 0).
        steps: every step.  solver: the solver(s) used.  wall_time_s: total time, s.
        sizes: problem size of the first controller and V step.
    """

    settings: SynthesisSettings
    problem: PaperProblem
    V: Polynomial
    k: dict[str, Polynomial]
    extents: np.ndarray
    margin: float
    steps: tuple[StepReport, ...]
    solver: str
    wall_time_s: float
    sizes: dict


def initial_candidate(problem: PaperProblem) -> tuple[Polynomial, dict[str, Polynomial]]:
    """A start: the linear controller and ellipsoid of the hover-model synthesis
    (:mod:`drake_codesign.control.synthesis.ellipsoid`: its conditions SOS through the engine).

    The start takes the best multiplier of that synthesis' grid without the golden-section
    refinement: the refined multiplier (lam 9.21 at the paper preset) gives a hover set of
    twice the volume from which the program ends at delta 0.2856 (delta_position 0.041 m)
    instead of 0.2819 (0.063 m), worse for the preset's delta objective (measured
    2026-12-22). The hand-written Gram LMIs this start had before rejected that point only
    because Clarabel solved it inaccurately (re-check margin -6.7e-4), which is how the
    shipped certificate came from lam 6.

    Its parity-breaking entries (numerical noise) are dropped so that V is symmetric and k
    equivariant; the controller step then re-derives k for the true-dynamics conditions.
    """
    from drake_codesign.control.synthesis.ellipsoid import synthesize  # the convex start only

    st = problem.settings
    hover = replace(st, model="hover", allowance=0.25, objective="volume", iterations=2)
    start = synthesize(hover, refine=False)
    # 0: even, 1: odd in S_x, 2: odd in S_y (by error index)
    classes = [0 if i in (2, 5) else 1 if i in (0, 3, 7) else 2 for i in range(8)]
    P = np.array(
        [[start.P[i, j] if classes[i] == classes[j] else 0.0 for j in range(8)] for i in range(8)]
    )
    e = problem.e
    V = Polynomial(
        {
            Monomial(e[i]) * Monomial(e[j]): Expression(P[i, j] * (1.0 if i == j else 2.0))
            for i in range(8)
            for j in range(i, 8)
            if P[i, j] != 0.0
        }
    )
    wanted = {"thrust": 0, "u_x": 2, "u_y": 1}
    k = {}
    for row, name in enumerate(OUTPUTS):
        terms = {
            Monomial(e[i]): Expression(start.K[row, i])
            for i in range(8)
            if classes[i] == wanted[name]
        }
        if name == "thrust":
            terms[Monomial()] = Expression(st.mass * st.g)
        k[name] = Polynomial(terms)
    return V, k


ProgressCallback = Callable[[StepReport], None]


def synthesize_paper(
    settings: SynthesisSettings, progress: ProgressCallback | None = None
) -> PaperSynthesisResult:
    """The alternation of the module docstring; raises SynthesisError without a valid start."""
    began_all = time.perf_counter()
    problem = paper_problem(settings)
    solvers = choose_solvers(settings.solver)
    steps: list[StepReport] = []
    used: set[str] = set()
    sizes: dict = {}

    def record(step, iteration, objective, status, solver, accepted, began):
        report = StepReport(
            step, iteration, objective, status, solver, accepted,
            time.perf_counter() - began, peak_memory_mib(),
        )  # fmt: skip
        steps.append(report)
        used.add(solver)
        if progress is not None:
            progress(report)

    began = time.perf_counter()
    V, k = initial_candidate(problem)
    record("initial", 0, objective_value(problem, V), "hover-model start", "Clarabel", False, began)
    best: Candidate | None = None
    best_value = math.inf
    for iteration in range(1, settings.iterations + 1):
        began = time.perf_counter()
        candidate, status, solver, size = controller_step(problem, V, k, solvers)
        sizes.setdefault("controller_step", size)
        accepted = False
        if candidate is not None:
            value = objective_value(problem, candidate.V)
            accepted = candidate.margin > 0 and value <= best_value
            if accepted:
                best, best_value = candidate, value
        record("controller", iteration, best_value, status, solver, accepted, began)
        if candidate is None or candidate.margin <= 0:
            if best is None:
                raise SynthesisError(
                    f"controller step {iteration}: no valid controller ({status}, {solver}, "
                    f"re-check margin {getattr(candidate, 'margin', math.nan):.3g})"
                )
            break
        began = time.perf_counter()
        next_candidate, status, solver, size = lyapunov_step(problem, candidate, solvers)
        sizes.setdefault("lyapunov_step", size)
        accepted = False
        value = math.nan
        if next_candidate is not None:
            value = objective_value(problem, next_candidate.V)
            accepted = next_candidate.margin > 0 and value < best_value
        record("lyapunov", iteration, value, status, solver, accepted, began)
        if not accepted:
            break
        previous = best_value
        best, best_value = next_candidate, value
        V, k = next_candidate.V, next_candidate.k
        if previous - value < settings.tolerance * previous:
            break
    if best is None:
        raise SynthesisError("no valid certificate")
    return PaperSynthesisResult(
        settings=settings,
        problem=problem,
        V=best.V,
        k=best.k,
        extents=error_extents(problem, best.V),
        margin=best.margin,
        steps=tuple(steps),
        solver="+".join(sorted(used)),
        wall_time_s=time.perf_counter() - began_all,
        sizes=sizes,
    )
