"""The SOS engine: Drake's native sum-of-squares constraints, solver fallback, numpy re-check.

Every synthesis condition is a polynomial p in Drake indeterminates that must be a sum
of squares. :func:`add_sos` states it with ``NewSosPolynomial`` (one Gram block per
symmetry class, see below) and ``AddEqualityConstraintBetweenPolynomials``; nothing is
written as a hand-assembled Gram LMI. After a solve, :func:`recheck_sos` recomputes p
from the numeric solution (the caller rebuilds it from the numeric V, k and multipliers),
subtracts the solver's Gram matrices, absorbs the residual into the Gram entries whose
monomial products give it, and returns the smallest eigenvalue (numpy): > 0 means p is
a sum of squares up to floating-point rounding of that recomputation.

Symmetry: a sign flip of a set of indeterminates (``flips``: tuples of indices) under
which p is invariant splits its Gram matrix into blocks by the parity of the monomials
(an averaged Gram matrix of an invariant SOS polynomial has no entries between monomials
of different parity), so one SOS of a 78-monomial basis becomes blocks of 30, 16, 16, 16.

The solver is chosen once (:func:`choose_solvers`: Clarabel, then SCS, then CSDP; MOSEK
is never used: no licence) and a failed solve retries with the next one.
"""

from __future__ import annotations

import itertools
import logging
import resource
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from pydrake.solvers import (
    ClarabelSolver,
    CsdpSolver,
    MathematicalProgram,
    MathematicalProgramResult,
    ScsSolver,
    SolutionResult,
    SolverOptions,
)
from pydrake.symbolic import Expression, Monomial, Polynomial, Variable

_LOG = logging.getLogger(__name__)
_SOLVER_CLASSES = {"Clarabel": ClarabelSolver, "SCS": ScsSolver, "CSDP": CsdpSolver}
_DEFINITE_FAILURES = (SolutionResult.kInfeasibleConstraints, SolutionResult.kDualInfeasible)
_SCS_TIME_LIMIT_S = 60.0


class SynthesisError(RuntimeError):
    """No valid certificate was found; the message names the step and the solver status."""


@dataclass(frozen=True)
class StepReport:
    """One solver call of a synthesis (every synthesis records its steps with it).

    Attributes:
        step: ``initial``, ``controller`` or ``lyapunov``.
        iteration: alternation index (0 for the initial step).
        objective: the step's objective value (slack t for the controller step); NaN when
            the solver failed.
        status: the solver's SolutionResult name.
        solver: the solver that produced it.
        accepted: the candidate passed the numeric re-check and improved the certificate.
        wall_time_s: wall time of the step, s.
        peak_memory_mib: the process's peak resident memory after the step, MiB.
    """

    step: str
    iteration: int
    objective: float
    status: str
    solver: str
    accepted: bool
    wall_time_s: float
    peak_memory_mib: float


def step_notes(steps: Sequence[StepReport]) -> list[dict]:
    """The steps as a certificate's ``notes.steps`` (JSON: NaN objective as null, s to ms)."""
    return [
        {
            "step": r.step,
            "iteration": r.iteration,
            "objective": r.objective if np.isfinite(r.objective) else None,
            "status": r.status,
            "solver": r.solver,
            "accepted": r.accepted,
            "wall_time_s": round(r.wall_time_s, 3),
        }
        for r in steps
    ]


def peak_memory_mib() -> float:
    """The process's peak resident memory so far, MiB."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def choose_solvers(name: str) -> list:
    """The solvers to try in order: ``auto`` is Clarabel, then SCS, then CSDP."""
    names = ["Clarabel", "SCS", "CSDP"] if name == "auto" else [name]
    if any(n not in _SOLVER_CLASSES for n in names):
        raise SynthesisError(f"unknown solver {name!r}; expected auto, Clarabel, SCS or CSDP")
    available = [s for s in (_SOLVER_CLASSES[n]() for n in names) if s.available() and s.enabled()]
    if not available:
        raise SynthesisError(f"no usable SDP solver among {names}")
    return available


#: Drake's solution-result names in plain words, for progress lines and error messages.
_STATUS_WORDS = {
    "kSolutionFound": "solved",
    "kInfeasibleConstraints": "infeasible (the solver proved no solution exists)",
    "kUnbounded": "unbounded",
    "kDualInfeasible": "infeasible dual (the program is unbounded or ill-posed)",
    "kInfeasibleOrUnbounded": "infeasible or unbounded",
    "kIterationLimit": "stopped at its iteration limit",
    "kSolverSpecificError": "solver error (numerical trouble)",
    "kInvalidInput": "invalid input",
}


def describe_status(status: str) -> str:
    """A solver status (a ``SolutionResult`` name such as ``kInfeasibleConstraints``, or a
    word of our own such as ``rejected``) in plain words."""
    return _STATUS_WORDS.get(status, status)


def solve(
    prog: MathematicalProgram, solvers: list, gap_tolerance: float = 1e-7
) -> tuple[MathematicalProgramResult, str]:
    """Solves with the first solver; on failure (not a proven infeasibility) the next.

    Returns the result and the name of the solver that produced it.
    """
    result, used = None, ""
    for solver in solvers:
        options = SolverOptions()
        if solver.solver_id() == ClarabelSolver.id():
            options.SetOption(solver.solver_id(), "tol_gap_abs", gap_tolerance)
            options.SetOption(solver.solver_id(), "tol_gap_rel", gap_tolerance)
            options.SetOption(solver.solver_id(), "max_iter", 300)
        if solver.solver_id() == ScsSolver.id():
            options.SetOption(solver.solver_id(), "time_limit_secs", _SCS_TIME_LIMIT_S)
        result = solver.Solve(prog, None, options)
        used = solver.solver_id().name()
        if result.is_success() or result.get_solution_result() in _DEFINITE_FAILURES:
            return result, used
        _LOG.info(
            "  %s did not solve it (%s); trying the next solver",
            used,
            describe_status(result.get_solution_result().name),
        )
    return result, used


def monomials(
    variables: Sequence[Variable],
    max_degree: int,
    min_degree: int = 0,
    flips: Sequence[Sequence[int]] = (),
    parity: tuple[int, ...] | None = None,
) -> list[Monomial]:
    """All monomials of degree min_degree..max_degree, optionally of one parity class.

    Args:
        variables: the indeterminates.
        flips: sign flips (tuples of indices into ``variables``).
        parity: keep only monomials whose exponent sum over each flip has this parity
            (one 0/1 entry per flip); None: all.
    """
    result = []
    n = len(variables)
    for degree in range(min_degree, max_degree + 1):
        for combo in itertools.combinations_with_replacement(range(n), degree):
            powers = np.bincount(np.array(combo, dtype=int), minlength=n)
            if parity is not None and monomial_parity(powers, flips) != parity:
                continue
            result.append(Monomial({variables[i]: int(powers[i]) for i in range(n) if powers[i]}))
    return result


def monomial_parity(powers: np.ndarray, flips: Sequence[Sequence[int]]) -> tuple[int, ...]:
    """The parity (0 even, 1 odd) of an exponent vector under each sign flip."""
    return tuple(int(sum(powers[i] for i in flip) % 2) for flip in flips)


def new_free_polynomial(
    prog: MathematicalProgram, basis: Sequence[Monomial], name: str
) -> Polynomial:
    """sum_i c_i m_i with new decision variables c (one per monomial of ``basis``)."""
    coefficients = prog.NewContinuousVariables(len(basis), name)
    return Polynomial({m: Expression(c) for m, c in zip(basis, coefficients, strict=True)})


@dataclass
class SosConstraint:
    """One SOS condition as given to the solver.

    Attributes:
        name: what it states (for messages).
        blocks: (basis monomials, Gram matrix of decision variables) per parity block.
        margin: the Gram matrices of p are required to be >= margin I (p - margin sum m^2
            is SOS); the re-check requires the smallest eigenvalue of p's Gram > 0.
    """

    name: str
    blocks: list[tuple[list[Monomial], np.ndarray]]
    margin: float | Variable


def add_sos(
    prog: MathematicalProgram,
    p: Polynomial,
    variables: Sequence[Variable],
    half_degree: int,
    flips: Sequence[Sequence[int]] = (),
    margin: float | Variable = 0.0,
    name: str = "sos",
    min_degree: int = 0,
) -> SosConstraint:
    """States ``p - margin * sum(m^2) = sum of per-parity-block SOS`` for p invariant under
    ``flips``; the basis is every monomial of degree min_degree..half_degree in
    ``variables`` (min_degree = half_degree for a form: a quadratic form is SOS iff PSD).
    """
    classes = sorted(set(itertools.product((0, 1), repeat=len(flips))))
    total = Polynomial()
    blocks = []
    for parity in classes:
        basis = monomials(variables, half_degree, min_degree, flips, parity)
        if not basis:
            continue
        sigma, gram = prog.NewSosPolynomial(np.array(basis), gram_name=f"{name}{parity}")
        total += sigma
        blocks.append((basis, gram))
        if not _is_zero(margin):
            total += Polynomial({m * m: Expression(margin) for m in basis})
    prog.AddEqualityConstraintBetweenPolynomials(p, total)
    return SosConstraint(name, blocks, margin)


def add_sos_multiplier(
    prog: MathematicalProgram,
    variables: Sequence[Variable],
    half_degree: int,
    flips: Sequence[Sequence[int]] = (),
    name: str = "s",
) -> tuple[Polynomial, list[tuple[list[Monomial], np.ndarray]]]:
    """A new SOS polynomial, invariant under ``flips`` (one Gram block per parity class)."""
    total = Polynomial()
    blocks = []
    for parity in sorted(set(itertools.product((0, 1), repeat=len(flips)))):
        basis = monomials(variables, half_degree, 0, flips, parity)
        if not basis:
            continue
        sigma, gram = prog.NewSosPolynomial(np.array(basis), gram_name=f"{name}{parity}")
        total += sigma
        blocks.append((basis, gram))
    return total, blocks


def _is_zero(value) -> bool:
    return isinstance(value, float | int) and value == 0


def numeric_polynomial(result: MathematicalProgramResult, p: Polynomial) -> Polynomial:
    """p with the decision variables in its coefficients replaced by their solution."""
    return result.GetSolution(p)


def psd_multiplier(
    result: MathematicalProgramResult, blocks: list[tuple[list[Monomial], np.ndarray]]
) -> Polynomial:
    """The numeric SOS multiplier of ``blocks``, each Gram projected onto the PSD cone.

    The projection (eigenvalues clipped at 0) makes the multiplier SOS exactly; the small
    change it makes is carried into the conditions it enters, which are re-checked.
    """
    total = Polynomial()
    for basis, gram in blocks:
        G = result.GetSolution(gram)
        values, vectors = np.linalg.eigh((G + G.T) / 2.0)
        G = (vectors * np.clip(values, 0.0, None)) @ vectors.T
        total += _gram_polynomial(basis, G)
    return total


def _gram_polynomial(basis: list[Monomial], G: np.ndarray) -> Polynomial:
    terms: dict[Monomial, float] = {}
    for i, j in itertools.product(range(len(basis)), repeat=2):
        if G[i, j] != 0.0:
            m = basis[i] * basis[j]
            terms[m] = terms.get(m, 0.0) + float(G[i, j])
    return Polynomial({m: Expression(c) for m, c in terms.items()})


def coefficient_map(p: Polynomial) -> dict[Monomial, float]:
    """The numeric coefficients of p (all decision variables must be substituted)."""
    return {m: float(c.Evaluate()) for m, c in p.monomial_to_coefficient_map().items()}


def recheck_sos(
    p: Polynomial, constraint: SosConstraint, result: MathematicalProgramResult
) -> float:
    """Smallest eigenvalue of a Gram matrix of the numeric p (numpy); > 0: p is SOS.

    Args:
        p: the condition rebuilt from the numeric solution (no decision variables).
        constraint: the blocks and margin given to the solver.
        result: the solve, for the Gram matrices.
    Returns:
        min over blocks of lambda_min(G + margin I + R), with R the residual
        p - sum m' (G + margin I) m spread over Gram entries; -inf when a residual
        monomial has no Gram entry (p is then not representable in the basis).
    """
    margin = constraint.margin
    margin = float(result.GetSolution(margin)) if isinstance(margin, Variable) else float(margin)
    grams = []
    slots: dict[Monomial, tuple[int, int, int]] = {}
    residual = coefficient_map(p)
    for b, (basis, gram) in enumerate(constraint.blocks):
        G = result.GetSolution(gram)
        G = (G + G.T) / 2.0 + margin * np.eye(len(basis))
        grams.append(G)
        for i, j in itertools.product(range(len(basis)), repeat=2):
            m = basis[i] * basis[j]
            residual[m] = residual.get(m, 0.0) - G[i, j]
            if m not in slots or (i == j and slots[m][1] != slots[m][2]):
                slots[m] = (b, i, j)
    scale = max((float(np.abs(G).max()) for G in grams), default=1.0)
    for m, r in residual.items():
        if m not in slots:
            if abs(r) > 1e-12 * max(scale, 1.0):
                return -np.inf
            continue
        b, i, j = slots[m]
        if i == j:
            grams[b][i, i] += r
        else:
            grams[b][i, j] += r / 2.0
            grams[b][j, i] += r / 2.0
    return min(float(np.linalg.eigvalsh(G)[0]) for G in grams)


def problem_size(prog: MathematicalProgram) -> dict[str, object]:
    """Decision variables and PSD block sizes of a program (for the benchmark tables)."""
    sizes: dict[int, int] = {}
    for binding in prog.positive_semidefinite_constraints():
        n = binding.evaluator().matrix_rows()
        sizes[n] = sizes.get(n, 0) + 1
    for binding in prog.linear_matrix_inequality_constraints():
        n = binding.evaluator().matrix_rows()
        sizes[n] = sizes.get(n, 0) + 1
    return {
        "decision_variables": prog.num_vars(),
        "psd_blocks": dict(sorted(sizes.items(), reverse=True)),
    }
