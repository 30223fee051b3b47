"""Per-axis sound certificates of the 8-state modes (improved, flat): one SOS program per
axis block.

The blocks, the proof they carry and their numpy re-check are solver-free, in
:mod:`drake_codesign.control.axis_blocks` (:class:`AxisBlock`, :func:`axis_blocks`,
:func:`recheck`); the certified set is the product of one ellipsoid per block.

``max_pole_radius`` bounds the closed-loop poles of every block: x and y act through
the attitude loop, and all three are sampled by a 100 Hz controller in the Diagram.

Each block is one SOS program through :mod:`drake_codesign.control.synthesis.engine` (see
:func:`_solve_block`): the block's closed-loop dynamics are written with Drake symbolic
types in indeterminates z (e = Q z, Q = P^-1, Y = K Q, so the coefficients are affine in
the decision variables for a fixed S-procedure multiplier lam, searched on a grid and
refined), the invariance condition is a native SOS constraint (``engine.add_sos``), the
solvers are the engine's (Clarabel, then SCS, then CSDP) and every candidate passes the
engine's numpy SOS re-check and :func:`recheck` before it is kept.

Why per axis: one ellipsoid over three independently disturbed axes pays a factor of
about sqrt(3) in every extent, and the 8-dimensional polytopic model has 2^7 vertex
models; three 3-state problems are small enough that the synthesis takes a few seconds.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import numpy as np
from pydrake.solvers import MathematicalProgram
from pydrake.symbolic import Polynomial, Variables

from drake_codesign.control.axis_blocks import AxisBlock, axis_blocks, recheck
from drake_codesign.control.multiplier_search import refined_multipliers
from drake_codesign.control.synthesis import engine
from drake_codesign.control.synthesis.engine import StepReport, SynthesisError, describe_status
from drake_codesign.control.synthesis.settings import SynthesisSettings
from drake_codesign.errors import InconsistentLimitsError

_TIGHTEN = 1e-5  # relative tightening of the input/attitude limits inside the solver
_LAMBDA_GRID = tuple(np.geomspace(0.1, 60.0, 16))
# Clarabel's default gap tolerance: the blocks are tiny and their optimum sits on the
# boundary the numpy re-check tests, so they are solved tighter than the engine's 1e-7.
_GAP_TOLERANCE = 1e-8
_SHRINK = (1e-4, 1e-3)  # relative shrinks of a set that misses the re-check (_shrunk_to_pass)


@dataclass(frozen=True)
class AxisSolution:
    """The ellipsoid and gain of one block.

    Attributes:
        block: what was solved.
        P: (n, n) V_k = e_k' P e_k, the block's set is {V_k <= 1}.
        K: (n,) feedback gain of the block's controller output.
        multiplier: the common S-procedure multiplier of the solve.
        margin: numpy re-check: the worst vertex min-eigenvalue with its own best multiplier.
        status: the solver's status of the accepted solve.
        wall_time_s: time of the block's whole search, s.
        objective: ``"position"`` (the smallest position extent) or ``"volume"`` (the
            largest set within caps, :func:`solve_axis`).
    """

    block: AxisBlock
    P: np.ndarray
    K: np.ndarray
    multiplier: float
    margin: float
    status: str
    wall_time_s: float
    objective: str = "position"

    @property
    def extents(self) -> np.ndarray:
        """(n,) max |e_i| over the block's ellipsoid."""
        return np.sqrt(np.diag(np.linalg.inv(self.P)))


def pole_margin(block: AxisBlock, K: np.ndarray, radius: float | None) -> float:
    """r (1 + 1e-6) - max |eigenvalue of A + B K| over the gain vertices (numpy; >= 0: the
    closed-loop poles of every vertex lie in the disk |s| <= r, up to a relative 1e-6 for
    the solver's tolerance on the active constraint); inf without a radius."""
    if radius is None:
        return math.inf
    worst = max(
        float(np.abs(np.linalg.eigvals(A + B @ K[None, :])).max())
        for A, B in block.vertex_matrices()
    )
    return radius * (1.0 + 1e-6) - worst


def _closed_loop_dynamics(block: AxisBlock, A, B, Q, Y, z, d: np.ndarray) -> np.ndarray:
    """de/dt at e = Q z for one gain vertex, symbolic: (A Q + B Y) z + d, shape (n,).

    With P = Q^-1 and K = Y P the block's error e = Q z obeys de/dt = (A + B K) e + d, so
    the conditions below are polynomials in the indeterminates z whose coefficients are
    affine in the decision variables (Q, Y): convex for a fixed multiplier.
    """
    return (A @ Q + B @ Y) @ z + d


def _solve_block(
    block: AxisBlock,
    lam: float,
    settings: SynthesisSettings,
    solvers,
    caps: tuple[float, float] | None = None,
):
    """The convex (Q, Y) SOS program of one block for multiplier lam.

    Objective: the smallest position extent (min Q_00), or with ``caps`` = (position m,
    velocity m/s) the largest set (max log det Q, Drake's ``AddMaximizeLogDeterminantCost``)
    whose position and velocity extents stay below the caps (Q_00, Q_11 <= cap^2).

    Conditions, each stated through :func:`~drake_codesign.control.synthesis.engine.add_sos`
    (polynomials in Drake indeterminates, native SOS constraints):

    * invariance, per gain vertex: with V = z'Qz (= e'Pe) and f the closed-loop dynamics
      of :func:`_closed_loop_dynamics` at the disturbance vertex,
      ``-dV/dt - lam (V - 1) = -2 z'f - lam (z'Qz - 1)`` is SOS in z (basis [1, z]), with
      the engine's margin ``settings.lmi_margin``. The disturbance box is symmetric and
      the condition at -d is the one at d under z -> -z, so one vertex suffices;
    * pole radius r, per gain vertex: ``r z'Qz + 2 z'(AQ + BY) y + r y'Qy`` is SOS in
      (z, y) (a form: basis of degree 1);
    * the ellipsoid in the slab |K e| <= c: ``[[c^2, Y], [Y', Q]] >= 0``, a genuine matrix
      inequality (AddPositiveSemidefiniteConstraint), and |e_att| <= alpha: Q_aa <= alpha^2.

    Returns:
        (P, K, status, solver name, SOS re-check): P (n, n), K (n,), None when the solve
        failed; the re-check is the smallest eigenvalue over the invariance conditions'
        Gram matrices recomputed in numpy from the numeric solution
        (:func:`~drake_codesign.control.synthesis.engine.recheck_sos`; > 0: each is SOS). The pole
        condition has no margin (it is active at the optimum) and is re-checked on the
        closed-loop matrices instead (:func:`pole_margin`).
    """
    n = block.size
    prog = MathematicalProgram()
    # Symbolic numpy arithmetic re-reads floating-point flags a solver may leave set.
    with np.errstate(invalid="ignore"):
        z = prog.NewIndeterminates(n, "z")
        Q = prog.NewSymmetricContinuousVariables(n, "Q")
        Y = prog.NewContinuousVariables(1, n, "Y")
        tau = prog.NewContinuousVariables(1, "tau")[0] if caps is None else None
        d = block.disturbance_vector()
        V = z @ Q @ z
        invariance = []
        for A, B in block.vertex_matrices():
            f = _closed_loop_dynamics(block, A, B, Q, Y, z, d)
            p = Polynomial(-2.0 * (z @ f) - lam * (V - 1.0), Variables(z))
            invariance.append((p, engine.add_sos(prog, p, list(z), 1, margin=settings.lmi_margin,
                                                 name="invariance")))  # fmt: skip
            if settings.max_pole_radius is not None:
                r = settings.max_pole_radius
                y = prog.NewIndeterminates(n, "y")
                form = r * (z @ Q @ z) + 2.0 * (z @ (A @ Q + B @ Y) @ y) + r * (y @ Q @ y)
                p = Polynomial(form, Variables(np.concatenate([z, y])))
                engine.add_sos(prog, p, [*z, *y], 1, min_degree=1, name="poles")
        c = block.feedback_limit * (1.0 - _TIGHTEN)
        # Ellipsoid in the slab |K e| <= c: a genuine matrix inequality.
        prog.AddPositiveSemidefiniteConstraint(np.block([[np.array([[c * c]]), Y], [Y.T, Q]]))
        if block.angle_limit is not None:
            prog.AddLinearConstraint(Q[2, 2] <= (block.angle_limit * (1.0 - _TIGHTEN)) ** 2)
        if caps is None:
            prog.AddLinearConstraint(Q[0, 0] <= tau)
            prog.AddLinearCost(tau)
        else:
            for i, cap in enumerate(caps):
                prog.AddLinearConstraint(Q[i, i] <= (cap * (1.0 - _TIGHTEN)) ** 2)
            prog.AddMaximizeLogDeterminantCost(Q)
    result, used = engine.solve(prog, solvers, gap_tolerance=_GAP_TOLERANCE)
    status = result.get_solution_result().name
    if not result.is_success():
        return None, None, status, used, -math.inf
    with np.errstate(invalid="ignore"):
        sos_margin = min(
            engine.recheck_sos(engine.numeric_polynomial(result, p), constraint, result)
            for p, constraint in invariance
        )
    Q_value = result.GetSolution(Q)
    P = np.linalg.inv((Q_value + Q_value.T) / 2.0)
    P = (P + P.T) / 2.0
    return P, (result.GetSolution(Y) @ P).reshape(n), status, used, sos_margin


def shrunk_to_pass(recheck_of, block, P: np.ndarray, K: np.ndarray):
    """(P', its re-check margin, f) with P' = f P: P itself (f = 1), or the first of
    (1 + eps) P, eps in _SHRINK, that passes ``recheck_of(block, P', K)`` when P fails
    (then P, its margin and 1: nothing passes).

    The solver meets the ellipsoid-in-slab inequality only to its feasibility tolerance,
    which inverting an ill-conditioned Q can magnify to a 1e-5 violation of |K e| <= c;
    the slightly smaller set (1 + eps) P has reach sqrt(K P^-1 K') / sqrt(1 + eps) and
    smaller extents. Whatever is returned, the numpy re-check of every condition decides;
    f is recorded in the certificate (``notes.axes.<block>.near_miss_shrink``).
    """
    margin = -1.0
    for eps in (0.0, *_SHRINK):
        candidate = P * (1.0 + eps)
        try:
            margin = recheck_of(block, candidate, K)
        except np.linalg.LinAlgError:
            margin = -1.0
        if margin >= 0:
            return candidate, margin, 1.0 + eps
    return P, margin, 1.0


def _shrunk_to_pass(block: AxisBlock, P: np.ndarray, K: np.ndarray):
    """:func:`shrunk_to_pass` with :func:`recheck`."""
    return shrunk_to_pass(recheck, block, P, K)


def position_extent(P: np.ndarray) -> float:
    """max |e_position| over {e'Pe <= 1} (m): the default score of a candidate."""
    return float(math.sqrt(np.linalg.inv(P)[0, 0]))


def inverse_size(P: np.ndarray) -> float:
    """det(P)^(1/2n): the inverse of the geometric mean of the ellipsoid's semi-axes (smaller:
    a larger set); the score of a block solved for the largest set."""
    return float(np.linalg.det(P) ** (0.5 / P.shape[0]))


def search_multipliers(
    block, grid, solve, shrink, max_pole_radius, progress, score=position_extent
) -> dict | None:
    """The best candidate of one block over the multiplier ``grid``, then refined around the
    best (:func:`~drake_codesign.control.multiplier_search.refined_multipliers`).

    Args:
        block: the block (an :class:`AxisBlock` or a rate block: what ``shrink`` and
            :func:`pole_margin` take).
        grid: the multipliers tried first.
        solve: lam -> (P, K, status, solver, passes): the block's program at ``lam`` (P None
            when it gave no point); ``passes`` the solver-side re-check (True when none).
        shrink: (block, P, K) -> (P, margin, factor), the near-miss shrink and the numpy
            re-check (:func:`shrunk_to_pass`).
        max_pole_radius: the closed-loop pole bound (None: none).
        progress: called as progress(lam, score or NaN, status, accepted, seconds, solver).
        score: P -> the value the search minimizes (default: the position extent, m).
    A candidate is kept when its re-check margin is >= 0, it passes, and its poles are in
    range; the kept one with the smallest score wins. Returns a dict (P, K, lam, margin,
    status, extent: its score, shrink: the factor the near-miss shrink applied to P), or
    None when no candidate is kept.
    """
    best: dict = {}

    def attempt(lam: float) -> float:
        start = time.perf_counter()
        P, K, status, used, passes = solve(lam)
        ok, accepted, extent = False, False, math.nan
        if P is not None and np.all(np.isfinite(P)) and np.all(np.isfinite(K)):
            P, margin, factor = shrink(block, P, K)
            ok = margin >= 0 and passes and pole_margin(block, K, max_pole_radius) >= 0
            if ok:
                extent = score(P)
            if ok and (not best or extent < best["extent"]):
                best.update(P=P, K=K, lam=lam, margin=margin, status=status, extent=extent,
                            shrink=factor)  # fmt: skip
                accepted = True
            if not ok:
                status = "rejected"
        if progress is not None:
            progress(lam, extent, status, accepted, time.perf_counter() - start, used)
        return extent if ok else math.inf

    values = [attempt(lam) for lam in grid]
    for lam in refined_multipliers(grid, values):
        attempt(lam)
    return best or None


def solve_axis(
    block: AxisBlock,
    settings: SynthesisSettings,
    solvers: list,
    progress=None,
    caps: tuple[float, float] | None = None,
) -> AxisSolution | None:
    """The smallest position extent of one block over a multiplier grid, refined; with
    ``caps`` (position m, velocity m/s) the largest set (smallest :func:`inverse_size`)
    whose extents stay within them (:func:`_solve_block`).

    Args:
        solvers: the engine's solvers in fallback order
            (:func:`~drake_codesign.control.synthesis.engine.choose_solvers`).
        progress: called as progress(lam, score or NaN, status, accepted, seconds, solver).
    Returns None when no multiplier gives a candidate that passes both numpy re-checks:
    the engine's SOS re-check of every stated condition and :func:`recheck` of (P, K)
    (with ``caps``: and the extents within them, :func:`recheck_within`).
    """
    began = time.perf_counter()

    def solve(lam: float):
        P, K, status, used, sos_margin = _solve_block(block, lam, settings, solvers, caps)
        return P, K, status, used, sos_margin > 0

    if caps is None:
        shrink, score = _shrunk_to_pass, position_extent
    else:

        def shrink(block, P, K):
            return shrunk_to_pass(lambda b, p, k: recheck_within(b, p, k, caps), block, P, K)

        score = inverse_size
    best = search_multipliers(
        block, _LAMBDA_GRID, solve, shrink, settings.max_pole_radius, progress, score
    )
    if not best:
        return None
    return AxisSolution(
        block,
        best["P"],
        best["K"],
        best["lam"],
        best["margin"],
        best["status"],
        time.perf_counter() - began,
        "position" if caps is None else "volume",
    )


def recheck_within(block: AxisBlock, P: np.ndarray, K: np.ndarray, caps) -> float:
    """:func:`recheck`, and each of the first ``len(caps)`` extents of {e'Pe <= 1} below its
    cap (the margin cap_i - extent_i); numpy alone, >= 0: all hold."""
    extents = np.sqrt(np.diag(np.linalg.inv(P)))[: len(caps)]
    return min(recheck(block, P, K), float(np.min(np.asarray(caps) - extents)))


def z_caps(solutions) -> tuple[float, float]:
    """(position m, velocity m/s): the largest position and velocity extents of the x/y block
    ``solutions``, the caps of a z block solved for the largest set (settings
    ``z_objective: volume``): within them the z block raises neither delta_position nor
    delta_velocity."""
    extents = np.array([solution.extents[:2] for solution in solutions])
    return float(extents[:, 0].max()), float(extents[:, 1].max())


@dataclass(frozen=True)
class AxesSynthesisResult:
    """The three block solutions of a per-axis synthesis.

    Attributes:
        settings: what was synthesized.
        blocks: (x, y, z) solutions.
        K: (3, 8) the assembled feedback [k_t, k_x, k_y] = K e.
        steps: one report per solver call.
        solver: the solver used.
        wall_time_s: total time, s.
    """

    settings: SynthesisSettings
    blocks: tuple[AxisSolution, AxisSolution, AxisSolution]
    K: np.ndarray
    steps: tuple[StepReport, ...]
    solver: str
    wall_time_s: float

    def error_bounds(self) -> np.ndarray:
        """(8,) max |e_i| over the product set (each component lies in exactly one block)."""
        bounds = np.zeros(8)
        for solution in self.blocks:
            bounds[list(solution.block.indices)] = solution.extents
        return bounds


def synthesize_axes(settings: SynthesisSettings, progress=None) -> AxesSynthesisResult:
    """Solves the x, y and z blocks of ``settings`` (``model: axes``), in that order; with
    ``z_objective: volume`` the z block takes the largest set within the x/y blocks'
    position and velocity extents (:func:`z_caps`) instead of its smallest position extent.

    Raises:
        InconsistentLimitsError: the limits leave no room for a controller.
        SynthesisError: a block has no valid certificate (message: block, statuses).
    """
    start = time.perf_counter()
    solved: list[AxisSolution] = []  # x, y before z (axis_blocks' order)

    def solve(block: AxisBlock, solvers, report) -> AxisSolution | None:
        largest = settings.z_objective == "volume" and block.name == "z"
        caps = z_caps(solved) if largest else None
        solution = solve_axis(block, settings, solvers, report, caps)
        if solution is not None:
            solved.append(solution)
        return solution

    solutions, K, steps, used_solvers = solve_blocks(
        axis_blocks(settings),
        solve,
        settings,
        8,
        lambda block: f"disturbance {block.disturbance:.3g} m/s^2",
        progress,
    )
    return AxesSynthesisResult(
        settings,
        tuple(solutions),
        K,
        tuple(steps),
        "+".join(sorted(used_solvers)),
        time.perf_counter() - start,
    )


def search_axes(
    settings: SynthesisSettings,
    angle_limits: tuple[float, ...],
    thrust_deviations: tuple[float, ...],
) -> tuple[SynthesisSettings, AxesSynthesisResult] | None:
    """The (angle_limit, thrust_deviation) of a grid with the smallest position bound.

    Both are design choices of the per-axis model (the bounds the set must keep, which
    in turn size the coupling terms), so a small grid search picks them.

    Returns:
        (the best settings, its result), or None when no grid point is feasible.
    """
    best = None
    for alpha in angle_limits:
        for kappa in thrust_deviations:
            candidate = replace(settings, angle_limit=alpha, thrust_deviation=kappa)
            try:
                result = synthesize_axes(candidate)
            except (SynthesisError, InconsistentLimitsError):
                continue
            bound = float(result.error_bounds()[:3].max())
            if best is None or bound < best[0]:
                best = (bound, candidate, result)
    return None if best is None else (best[1], best[2])


def solve_blocks(blocks, solve, settings: SynthesisSettings, n_variables: int, detail, progress):
    """Solves each per-axis block with ``solve(block, solvers, report)`` (None: no valid
    certificate) and assembles the feedback.

    ``report(lam, extent, status, accepted, seconds, solver)`` records one solver call as a
    :class:`StepReport` (and passes it to ``progress``); ``detail(block)`` is the block's
    part of the error message.

    Returns:
        (solutions, K (3, n_variables), steps, the names of the solvers used).

    Raises:
        SynthesisError: a block has no valid certificate (message: block, detail, statuses).
    """
    solvers = engine.choose_solvers(settings.solver)
    used_solvers: set[str] = set()
    steps: list[StepReport] = []
    solutions = []
    for block in blocks:
        statuses: list[str] = []

        def report(lam, extent, status, accepted, seconds, used, block=block, statuses=statuses):
            statuses.append(status)
            used_solvers.add(used)
            step = StepReport(
                f"axis-{block.name}",
                0,
                extent,
                f"{status} (lam={lam:.3g})",
                used,
                accepted,
                seconds,
                engine.peak_memory_mib(),
            )
            steps.append(step)
            if progress is not None:
                progress(step)

        solution = solve(block, solvers, report)
        if solution is None:
            raise SynthesisError(
                f"axis {block.name}: no valid certificate ({detail(block)}; solver: "
                f"{', '.join(describe_status(s) for s in sorted(set(statuses)))})"
            )
        solutions.append(solution)
    K = np.zeros((3, n_variables))
    for solution in solutions:
        K[solution.block.output, list(solution.block.indices)] = solution.K
    return solutions, K, steps, used_solvers
