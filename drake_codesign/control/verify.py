"""Independent numeric re-check of a certificate: sampling (and, per axis, numpy), no SOS solver.

What is checked, with the true trigonometric error dynamics of
:mod:`drake_codesign.control.dynamics` and the controller polynomials of the file:

* invariance: on points of the boundary {V = eta} (random directions, the axes, the
  eigenvectors of V's Hessian, then an adversarial hill-climb from the worst points and
  a local optimizer over direction, planned acceleration and jerk from the worst of those),
  dV/dt <= 0 for every vertex of the planned-acceleration box, of the jerk box (improved
  and flat modes: the feed-forward uses it) and of the wind box; these modes also sample the
  acceleration box inside (the dynamics are not affine in the reference there);
* input bounds: the unclipped controller stays inside [input_lower, input_upper] on the
  boundary and on random interior points, for the same reference samples;
* delta: every sampled point is inside the delta boxes; for a quadratic V the exact
  extents sqrt(eta (P^-1)_ii) are compared too;
* set shape: V must be a homogeneous quadratic or a max of them (every shipped and
  synthesizable certificate): then {V <= eta} is an ellipsoid or an intersection of
  ellipsoids, bounded (checked exactly) and star-shaped, so the first crossing along a ray
  is its boundary. Any other V fails this check: its set could be unbounded or in pieces
  that ray sampling cannot see.

An improved- or flat-mode per-axis certificate also gets its proof's vertex conditions
re-checked in numpy (:mod:`drake_codesign.control.verify_axes`).

Sampling can refute a certificate, not prove it; a proof is the synthesis' conditions
(``notes.soundness``); the per-axis re-check confirms or refutes the proof's vertex
conditions, not the bounds its blocks are built from. Exit codes of ``drake-codesign
verify``: 0 verified, 1 a check failed, 2 unreadable certificate.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from drake_codesign.control.certificate import CONTROLLER_OUTPUTS, Certificate
from drake_codesign.control.coordinates import (
    error_derivative,
    error_to_variables,
    evaluate_controller,
)
from drake_codesign.control.delta import GROUPS
from drake_codesign.control.modes import MODES
from drake_codesign.control.polynomial import SparsePolynomial, polynomial_parts
from drake_codesign.errors import InconsistentLimitsError, InputError
from drake_codesign.threads import one_blas_thread


@dataclass(frozen=True)
class VerifyOptions:
    """Sample counts of the re-check.

    Attributes:
        n_boundary: random boundary directions.
        n_interior: random interior points.
        n_reference_samples: improved and flat modes: random accelerations inside the box (besides
            its 8 vertices).
        n_adversarial: worst boundary points refined by hill-climbing.
        climb_steps: hill-climbing iterations per refined point.
        n_optimized: worst points then refined by a local optimizer (scipy L-BFGS-B).
        optimizer_iterations: its iteration limit per point.
        seed: of np.random.default_rng.
    """

    n_boundary: int = 3000
    n_interior: int = 2000
    n_reference_samples: int = 8
    n_adversarial: int = 48
    climb_steps: int = 150
    n_optimized: int = 12
    optimizer_iterations: int = 60
    seed: int = 0


@dataclass(frozen=True)
class CheckResult:
    """One check: its name, how many evaluations, the worst margin (>= 0: passed)."""

    name: str
    evaluations: int
    worst_margin: float
    detail: str

    @property
    def passed(self) -> bool:
        """The worst margin is non-negative."""
        return bool(self.worst_margin >= 0.0)


@dataclass(frozen=True)
class VerificationReport:
    """All checks of one certificate."""

    checks: tuple[CheckResult, ...]

    @property
    def passed(self) -> bool:
        """Every check passed."""
        return all(check.passed for check in self.checks)

    def lines(self) -> list[str]:
        """Human-readable summary, one line per check."""
        return [
            f"{'ok  ' if c.passed else 'FAIL'} {c.name}: {c.evaluations} evaluations, "
            f"worst margin {c.worst_margin:.3e} ({c.detail})"
            for c in self.checks
        ]


_BATCH_ROWS = 1 << 15
"""Rows (points x reference vertices) evaluated together by the vectorized checks."""


def _box_vertices(bound: float) -> np.ndarray:
    return np.array(list(itertools.product((-bound, bound), repeat=3)))


class _Problem:
    """The certificate's sets and dynamics in vectorized numpy form."""

    def __init__(self, certificate: Certificate, options: VerifyOptions, source: str):
        self.mode = MODES[certificate.mode]
        expected = self.mode.variables
        if tuple(certificate.variables) != expected:
            raise InputError(source, "variables", f"mode {certificate.mode} expects {expected}")
        self.parts = polynomial_parts(certificate.V)
        if any(np.any(part.exponents[:, 8:] != 0) for part in self.parts):
            raise InputError(source, "V", "V may depend on the error e1..e8 only")
        self.c = certificate
        self.a = certificate.assumptions
        rng = np.random.default_rng(options.seed)
        accelerations = _box_vertices(self.a.acceleration)
        if self.mode.feeds_forward:
            inside = rng.uniform(-1, 1, (options.n_reference_samples, 3)) * self.a.acceleration
            accelerations = np.vstack([accelerations, inside, np.zeros((1, 3))])
        self.accelerations = accelerations
        jerk = self.a.jerk or 0.0
        self.jerks = _box_vertices(jerk) if self.mode.feeds_forward else np.zeros((1, 3))
        self.winds = _box_vertices(self.a.wind)
        self.homogeneous_quadratic = all(
            bool(np.all(part.exponents.sum(axis=1) == 2)) for part in self.parts
        )
        self.lower = np.asarray(self.a.input_lower)
        self.upper = np.asarray(self.a.input_upper)

    def V(self, error: np.ndarray) -> np.ndarray:
        return np.asarray(self.c.V(self._pad(error)))

    def _pad(self, error: np.ndarray) -> np.ndarray:
        n = len(self.c.variables)
        return np.concatenate([error, np.zeros((*error.shape[:-1], n - 8))], axis=-1)

    def worst_derivative(
        self,
        error: np.ndarray,
        accelerations: np.ndarray | None = None,
        jerks: np.ndarray | None = None,
    ) -> np.ndarray:
        """max over the reference/wind vertices of dV/dt at each point: shape (n,).

        Args:
            error: (n, 8) points.
            accelerations: (n, 3) one planned acceleration per point instead of the sampled
                set (the jerk and wind vertices are still all tried).
            jerks: (n, 3) with ``accelerations``: one planned jerk per point as well.

        The vertex pairs are evaluated together, (k, n) rows at a time (k pairs per batch of
        at most ``_BATCH_ROWS`` rows); the maximum over them is exact, so only the rounding
        of the polynomial evaluation's BLAS reductions depends on the batch (~1e-14).
        """
        padded = self._pad(error)
        values = np.stack([np.asarray(part(padded)).reshape(-1) for part in self.parts])
        level = values.max(axis=0)
        # Where V is a max, the parts at the level are the active ones (all must decrease).
        active = values >= level - 1e-9 * np.maximum(np.abs(level), 1.0)
        gradients = [part.gradient(padded, first=8) for part in self.parts]
        gusts = [(gradient[:, 3:6] @ self.winds.T).max(axis=1) for gradient in gradients]
        worst = np.full(error.shape[0], -np.inf)
        if accelerations is None:
            references = self._reference_batches(error.shape[0])
        else:  # one acceleration per point; one jerk per point or every jerk vertex
            references = [
                (accelerations[None], self.jerks[:, None] if jerks is None else jerks[None])
            ]
        for a_k, j_k in references:
            k = max(len(a_k), len(j_k))
            a_kn = np.broadcast_to(a_k, (k, *error.shape[:-1], 3))
            j_kn = np.broadcast_to(j_k, (k, *error.shape[:-1], 3))
            error_kn = np.broadcast_to(error, (k, *error.shape))
            inputs = evaluate_controller(self.c, error_to_variables(self.c, error_kn, a_kn, j_kn))
            calm = error_derivative(
                self.c.mode, error_kn, inputs, a_kn, j_kn, np.zeros_like(a_kn), self.a
            )  # (k, n, 8)
            for is_active, gradient, gust in zip(active, gradients, gusts, strict=True):
                rate = np.einsum("ni,kni->kn", gradient, calm) + gust
                worst = np.maximum(worst, np.where(is_active, rate, -np.inf).max(axis=0))
        return worst

    def _reference_batches(self, n: int):
        """The (acceleration, jerk) vertex pairs of the sampled set in batches of about
        ``_BATCH_ROWS`` rows for ``n`` points: yields arrays (k, 1, 3), (k, 1, 3)."""
        pairs = np.array(
            list(itertools.product(range(len(self.accelerations)), range(len(self.jerks))))
        )
        step = max(1, _BATCH_ROWS // max(n, 1))
        for start in range(0, len(pairs), step):
            chosen = pairs[start : start + step]
            yield self.accelerations[chosen[:, 0], None], self.jerks[chosen[:, 1], None]

    def input_margin(self, error: np.ndarray) -> np.ndarray:
        """min over references of the distance of the inputs to the bounds: shape (n,)."""
        margin = np.full(error.shape[0], np.inf)
        for a_k, j_k in self._reference_batches(error.shape[0]):
            shape = (len(a_k), *error.shape[:-1], 3)
            error_kn = np.broadcast_to(error, (len(a_k), *error.shape))
            variables = error_to_variables(
                self.c, error_kn, np.broadcast_to(a_k, shape), np.broadcast_to(j_k, shape)
            )
            inputs = evaluate_controller(self.c, variables)
            distance = np.minimum(inputs - self.lower, self.upper - inputs).min(axis=-1)
            margin = np.minimum(margin, distance.min(axis=0))
        return margin

    def boundary_points(self, directions: np.ndarray) -> np.ndarray:
        """The points r u with V(r u) = eta (first crossing): shape (n, 8).

        Exact for a homogeneous quadratic V (r = sqrt(eta / V(u))), by bisection otherwise.
        """
        directions = directions / np.linalg.norm(directions, axis=1, keepdims=True)
        if self.homogeneous_quadratic:
            return directions * np.sqrt(self.c.eta / self.V(directions))[:, None]
        high = np.ones(len(directions))
        for _ in range(60):
            outside = self.V(high[:, None] * directions) > self.c.eta
            if outside.all():
                break
            high = np.where(outside, high, 2.0 * high)
        low = np.zeros(len(directions))
        for _ in range(80):
            middle = (low + high) / 2.0
            outside = self.V(middle[:, None] * directions) > self.c.eta
            high, low = np.where(outside, middle, high), np.where(outside, low, middle)
        return low[:, None] * directions


UNEVALUABLE = (ArithmeticError, np.linalg.LinAlgError, InconsistentLimitsError)
"""What :func:`verify_certificate` raises when a certificate's numbers break a check's
arithmetic (an overflow, a singular matrix, limits that leave its inputs no room): no check
then vouches for the file (``verify`` says NOT VERIFIED, ``run`` refuses the file)."""


def verify_certificate(
    certificate: Certificate,
    options: VerifyOptions | None = None,
    source: str = "certificate",
    progress: Callable[[str], None] | None = None,
) -> VerificationReport:
    """Runs every check of the module docstring; returns the report (never raises on failure).

    Args:
        progress: called with a short line as each stage starts (for stderr).
    """
    if MODES[certificate.mode].rigid_body:  # the 12-state rigid body under the rate law
        from drake_codesign.control.verify_rate import verify_flat_rate

        return verify_flat_rate(certificate, options, source, progress)
    options = options or VerifyOptions()
    say = progress or (lambda line: None)
    problem = _Problem(certificate, options, source)
    rng = np.random.default_rng(options.seed)
    directions = [rng.standard_normal((options.n_boundary, 8)), np.eye(8), -np.eye(8)]
    quadratic = problem.homogeneous_quadratic
    if quadratic:
        blocks = [support_block(quadratic_matrix(part)) for part in problem.parts]
        smallest = min(float(np.linalg.eigvalsh(block)[0]) for _, block in blocks)
        covered = set().union(*(set(support.tolist()) for support, _ in blocks))
        if smallest <= 0 or covered != set(range(8)):  # {V <= eta} is unbounded
            return VerificationReport(
                (CheckResult("V positive definite", 1, smallest, "unbounded set"),)
            )
        for support, block in blocks:
            eigenvectors = np.zeros((len(support), 8))
            eigenvectors[:, support] = np.linalg.eigh(block)[1].T
            directions += [eigenvectors, -eigenvectors]
            inverse = np.zeros((len(support), 8))
            inverse[:, support] = np.linalg.inv(block)
            directions.append(inverse)
        if len(blocks) > 1:
            hover = error_to_variables(certificate, np.zeros(8), np.zeros(3), np.zeros(3))
            gains = np.stack(
                [certificate.controller[name].gradient(hover) for name in CONTROLLER_OUTPUTS]
            )[:, :8]
            directions.append(_corner_directions(blocks, options.n_boundary, rng, gains))
    boundary = problem.boundary_points(np.vstack(directions))
    say(f"invariance: dV/dt at {len(boundary)} boundary points")
    derivative = problem.worst_derivative(boundary)
    say(f"invariance: hill-climbing from the {options.n_adversarial} worst points")
    boundary, derivative = _climb(problem, boundary, derivative, options, rng)
    say(f"invariance: local optimization from the {options.n_optimized} worst points")
    boundary, derivative = _optimize(problem, boundary, derivative, options, say)
    say("input bounds and delta box")

    inside = boundary[rng.integers(0, len(boundary), options.n_interior)]
    inside = inside * rng.uniform(0, 1, (options.n_interior, 1)) ** (1 / 8)
    points = np.vstack([boundary, inside])
    input_margin = problem.input_margin(points)

    bounds = np.zeros(8)
    for name, part in GROUPS.items():
        bounds[part] = getattr(certificate, f"delta_{name}")
    bounds = np.minimum(bounds, certificate.delta)
    extent = np.abs(points).max(axis=0)
    checks = [
        CheckResult(
            "invariance, sampled (dV/dt <= 0 on V = eta)",
            len(boundary) * len(problem.accelerations) * len(problem.jerks) * len(problem.winds),
            float(-derivative.max()),
            f"{len(boundary)} boundary points incl. {options.n_adversarial} hill-climbed and "
            f"{options.n_optimized} locally optimized, "
            f"{len(problem.accelerations)} accelerations x {len(problem.jerks)} jerks x "
            f"{len(problem.winds)} winds; worst dV/dt {derivative.max():.3e}",
        ),
        CheckResult(
            "input bounds on the set, sampled",
            len(points) * len(problem.accelerations) * len(problem.jerks),
            float(input_margin.min()),
            f"bounds {problem.lower.tolist()} .. {problem.upper.tolist()}",
        ),
        CheckResult(
            "delta box contains the sampled set",
            len(points),
            float((bounds - extent).min()),
            f"largest sampled |e| {np.round(extent, 4).tolist()}",
        ),
    ]
    if not quadratic:
        checks.append(
            CheckResult(
                "set shape (V a homogeneous quadratic, or a max of them)",
                len(problem.parts),
                -1.0,
                "V has terms of other degrees: sampling along rays finds only the first "
                "crossing of V = eta, so it cannot see an unbounded or second piece of "
                "{V <= eta}; verify vouches for no such set",
            )
        )
    else:
        exact = np.full(8, np.inf)
        for support, block in blocks:
            extents = np.sqrt(certificate.eta * np.diag(np.linalg.inv(block)))
            exact[support] = np.minimum(exact[support], extents)
        checks.append(
            CheckResult(
                "delta box contains the set (exact extents of every ellipsoid)",
                8,
                float((bounds - exact).min()),
                f"extents {np.round(exact, 4).tolist()}",
            )
        )
    from drake_codesign.control import verify_axes

    if verify_axes.applies(certificate):  # the per-axis proof's conditions, in numpy
        checks.append(verify_axes.axes_recheck(certificate, source))
    return VerificationReport(tuple(checks))


def positive_note(notes: dict, key: str, source: str, where: str = "notes") -> float:
    """``notes[key]`` as a finite positive number (a design bound the re-checks rebuild their
    blocks from); else InputError naming ``<where>.<key>`` (a NaN there made a re-check's
    eigenvalue solver fail with a traceback)."""
    value = notes.get(key)
    place = f"{where}.{key}"
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(source, place, f"expected a number, got {value!r}")
    if not (math.isfinite(value) and value > 0):
        raise InputError(source, place, f"expected a finite positive number, got {value}")
    return float(value)


def quadratic_matrix(part: SparsePolynomial) -> np.ndarray:
    """The (8, 8) symmetric P of a homogeneous quadratic e' P e."""
    P = np.zeros((8, 8))
    for row, coefficient in zip(part.exponents, part.coefficients, strict=True):
        index = np.flatnonzero(row[:8])
        if len(index) == 1:
            P[index[0], index[0]] += coefficient
        else:
            P[index[0], index[1]] += coefficient / 2.0
            P[index[1], index[0]] += coefficient / 2.0
    return P


def support_block(P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The variables a quadratic form depends on and its matrix restricted to them."""
    support = np.flatnonzero(np.abs(P).max(axis=1) > 0)
    return support, P[np.ix_(support, support)]


def _corner_directions(blocks, n: int, rng, gains: np.ndarray) -> np.ndarray:
    """Directions where several parts of a max reach the level together: (n, 8).

    The couplings between axes are worst where the other parts sit at the points that
    maximize what couples (an attitude error, a controller output), so each part
    contributes, at random, either a random point of its own boundary or one of its
    extremal points +-P_S^-1 c / sqrt(c' P_S^-1 c) for c a coordinate axis or a row of
    ``gains`` (the controller's linear part, (3, 8)) restricted to its variables; scaled
    by 1 (half of the points: every part on its boundary) or by a random factor in [0, 1].
    """
    points = np.zeros((n, 8))
    for support, block in blocks:
        inverse = np.linalg.inv(block)
        rows = np.vstack([np.eye(len(support)), gains[:, support]])
        rows = rows[np.abs(rows).max(axis=1) > 0]
        extremal = (rows @ inverse) / np.sqrt(np.einsum("ki,ij,kj->k", rows, inverse, rows))[
            :, None
        ]
        extremal = np.vstack([extremal, -extremal])
        u = rng.standard_normal((n, len(support)))
        u /= np.sqrt(np.einsum("ni,ij,nj->n", u, block, u))[:, None]
        use_extremal = rng.uniform(0, 1, n) < 0.5
        u[use_extremal] = extremal[rng.integers(0, len(extremal), use_extremal.sum())]
        scale = np.where(np.arange(n) < n // 2, 1.0, rng.uniform(0, 1, n))
        points[:, support] += scale[:, None] * u
    return points


def _climb(problem: _Problem, boundary, derivative, options: VerifyOptions, rng):
    """Hill-climbs dV/dt from the worst boundary points by random perturbations.

    The boundary direction and (improved and flat modes, where the dynamics are not affine
    in it) the planned acceleration inside its box are perturbed together; a move is kept
    when it increases dV/dt.
    """
    worst = np.argsort(derivative)[len(derivative) - options.n_adversarial :]
    points, values = boundary[worst].copy(), derivative[worst].copy()
    a_max = problem.a.acceleration
    climb_acceleration = problem.mode.feeds_forward
    accelerations = rng.choice(problem.accelerations, len(points))
    if climb_acceleration:
        values = np.maximum(values, problem.worst_derivative(points, accelerations))
    step = 0.1
    for _ in range(options.climb_steps):
        directions = points / np.linalg.norm(points, axis=1, keepdims=True)
        candidates = problem.boundary_points(
            directions + step * rng.standard_normal(directions.shape)
        )
        if climb_acceleration:
            trial_a = np.clip(
                accelerations + step * a_max * rng.standard_normal(accelerations.shape),
                -a_max,
                a_max,
            )
            candidate_values = np.maximum(
                problem.worst_derivative(candidates), problem.worst_derivative(candidates, trial_a)
            )
        else:
            trial_a = accelerations
            candidate_values = problem.worst_derivative(candidates)
        better = candidate_values > values
        points[better], values[better] = candidates[better], candidate_values[better]
        accelerations[better] = trial_a[better]
        step *= 0.95
    return np.vstack([boundary, points]), np.concatenate([derivative, values])


def _optimize(problem: _Problem, boundary, derivative, options: VerifyOptions, say=None):
    """Local maximization of dV/dt (L-BFGS-B, finite differences) from the worst points.

    Variables: the boundary direction (8) and, in improved and flat modes, the planned acceleration
    and jerk inside their boxes (the wind is maximized exactly over its vertices).
    """
    improved = problem.mode.feeds_forward
    a_max, j_max = problem.a.acceleration, problem.a.jerk or 0.0
    n_extra = 6 if improved else 0
    bounds = (
        [(None, None)] * 8 + [(-a_max, a_max)] * 3 * improved + [(-j_max, j_max)] * 3 * improved
    )

    def negative_rates(x: np.ndarray) -> np.ndarray:
        """-dV/dt at the rows of x (k, 8 + n_extra): shape (k,)."""
        points = problem.boundary_points(x[:, :8])
        if improved:
            return -problem.worst_derivative(points, x[:, 8:11], x[:, 11:14])
        return -problem.worst_derivative(points)

    def negative_rate(x: np.ndarray) -> float:
        return float(negative_rates(x[None])[0])

    # A zero bound (acceleration or jerk 0) fixes its variables: scipy's minimize then drops
    # them from the points it hands ``workers`` (``fun`` gets them back from its wrapper).
    fixed = np.array([low is not None and low == high for low, high in bounds])

    def batch_map(fun, xs) -> list[np.ndarray]:
        """scipy's ``workers``: the finite-difference points of one gradient, evaluated as
        one batch of ``negative_rates`` (what ``fun``, the wrapped ``negative_rate``, would
        give point by point; the points and their order are scipy's)."""
        rows = np.array(list(xs), dtype=float)
        if not len(rows):
            return []
        if rows.shape[1] < len(bounds):  # put the fixed variables (all 0) back
            full = np.zeros((len(rows), len(bounds)))
            full[:, ~fixed] = rows
            rows = full
        return [np.atleast_1d(value) for value in negative_rates(rows)]

    found_points, found_values = [], []
    worst = np.argsort(derivative)[len(derivative) - options.n_optimized :]
    # One BLAS thread while L-BFGS-B runs: scipy's L-BFGS-B solves its tiny triangular
    # systems with LAPACK dtrtrs, which the OpenBLAS bundled with scipy hands to its thread
    # pool even at these sizes, so every iteration waited for a pool thread. Nothing here
    # is large enough for a second thread to pay: 8 or 14 variables, small batches.
    with one_blas_thread():
        for count, index in enumerate(worst):
            if say is not None and count:
                say(f"invariance: local optimization, point {count + 1} of {len(worst)}")
            start = np.concatenate([boundary[index], np.zeros(n_extra)])
            result = minimize(
                negative_rate,
                start,
                method="L-BFGS-B",
                bounds=bounds,
                options={"maxiter": options.optimizer_iterations, "workers": batch_map},
            )
            found_points.append(problem.boundary_points(result.x[None, :8])[0])
            found_values.append(-result.fun)
    if not found_points:
        return boundary, derivative
    return (
        np.vstack([boundary, np.array(found_points)]),
        np.concatenate([derivative, np.array(found_values)]),
    )
