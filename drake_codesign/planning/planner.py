"""The Fly-by-Logic planner on Drake's MathematicalProgram.

Decision variables are the free waypoints ``p_1 .. p_K`` of every UAV
(n_drones x K x 3); ``p_0`` and ``v_0`` are the mission's starts. The program is::

    maximize    smooth_rob_C(x)
    subject to  kinematic rows (continuous-time |v|, |a|, |j| limits, linear)
                workspace bounds on the waypoints
                smooth_rob_C(x) >= epsilon_over(C) + margin     (final stage only)

Since ``exact >= smooth - epsilon_over``, the last constraint makes the exact
sampled robustness at least ``margin``; the planner also computes the exact
value and compares it with the margin itself.

The smooth robustness and its gradient are numpy
(:class:`~drake_codesign.planning.problem.RobustnessFunction`); Drake gets them
through one cost and one constraint whose AutoDiff outputs are assembled in one
vectorized step. SNOPT is the default solver (measured on map0 with 2 and 4
UAVs: 2-9x fewer evaluations and 3-12x less time than IPOPT with an L-BFGS
Hessian, at equal robustness); IPOPT is the fallback.

Local optima: every start of :mod:`.initial_guess` is solved through a
continuation on the smoothing C (the mission's C, whose landscape is smoother,
then a larger C, whose soft min/max are closer to the exact ones). All stages
but the last screen every start; the most promising ones (smooth robustness) run
the last stage. How stages and starts are ranked is :attr:`PlannerOptions.selection`:

- ``"certified"`` (the default; ``run``'s guarantee chain needs it): by the smaller
  of the exact sampled robustness and its certified continuous-time lower bound,
  so a plan that cuts corners between samples does not win;
- ``"sampled"`` (``drake-codesign plan``: the spec's robustness as DESIGN.md
  defines it, at the sample period): plans whose sampled robustness exceeds the
  margin first, among them those whose continuous-time bound exceeds it too,
  then by the sampled robustness. With a coarse sample period (1 s) the bound
  can be far below the sampled value; a plan satisfying the spec at its samples
  is then still returned.

If the winner's smaller figure misses the margin, C is doubled further from it
(``epsilon_over`` shrinks as 1/C).

Parallel starts: the screening stages of the starts are independent, so with a
Dask client (``plan(..., client=...)``) or :attr:`PlannerOptions.workers` /
:attr:`PlannerOptions.scheduler` they run as one Dask task per start
(:mod:`.parallel`); the finalists continue here. Every task solves the same
program from the same point as the serial screening, so the plan is the same.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from pydrake.solvers import IpoptSolver, SnoptSolver, SolverOptions

from drake_codesign.errors import InputError
from drake_codesign.mission import Mission
from drake_codesign.planning.continuous import (
    ContinuousBound,
    aligned_grid_spacing,
    continuous_lower_bound,
)
from drake_codesign.planning.initial_guess import Start, starting_points
from drake_codesign.planning.memory import check_plan_memory
from drake_codesign.planning.minjerk import spline_trajectory
from drake_codesign.planning.problem import PlanningProblem, RobustnessFunction, build_problem
from drake_codesign.planning.program import WaypointProgram
from drake_codesign.planning.result import PlanResult, StartOutcome
from drake_codesign.threads import one_blas_thread

log = logging.getLogger(__name__)

#: Solver names accepted by :class:`PlannerOptions`.
SOLVERS = ("snopt", "ipopt")

#: Largest program (free waypoint coordinates) for which SNOPT keeps a dense (n, n)
#: quasi-Newton Hessian; above it, L-BFGS ("Hessian limited memory", SNOPT's own choice
#: above 75). The dense updates and the QP solves on it run in SNOPT's Fortran, which
#: Drake builds without optimization: at 72 variables (map0, 4 UAVs) they were 0.55
#: of the 1.1 ms an evaluation costs inside ``Solve``, and L-BFGS cut the plan's CPU
#: time 0.425 -> 0.347 s (485 -> 492 evaluations, the same robustness to 1e-6 m); at
#: 54 (3 UAVs) and 36 (2 UAVs) L-BFGS needed 498 / 422 evaluations instead of 341 / 339
#: and was 14% / 8% slower.
DENSE_HESSIAN_MAX_VARIABLES = 54

#: Rankings accepted by :attr:`PlannerOptions.selection`.
SELECTIONS = ("certified", "sampled")

#: Relative shrink of the kinematic bounds, so solver tolerances cannot exceed the limits.
LIMIT_TIGHTENING = 1e-6


@dataclass(frozen=True)
class PlannerOptions:
    """Settings of :func:`plan`.

    Attributes:
        solver: ``"snopt"`` or ``"ipopt"``; the other one is the fallback when the
            first is unavailable or returns no usable point.
        smoothing_schedule: continuation stages, as multiples of the mission's C.
        max_smoothing_factor: when the winner misses the margin, C is doubled up to
            this multiple of the mission's C.
        n_random_starts: perturbed tours tried besides the tours and hovering; None
            for the mission's ``planner.starts``.
        finalists: how many starts (highest smooth robustness after the screening
            stages, all but the last of the schedule) go on to the last stage.
        seed: seed of ``np.random.default_rng`` for the perturbations.
        start_noise: standard deviation of a perturbation, as a fraction of each
            axis' own workspace extent.
        routes_per_tour: routes of distinct homotopy classes per tour (each a start).
        max_iterations: major iterations (SNOPT) / iterations (IPOPT) per stage. 200:
            on map0 the last stage reaches 300 at 8 and 16 UAVs only, where its smooth
            robustness gains < 1e-5 m after 200 (measured: the same sampled robustness
            and bound at 2, 4 and 16 UAVs, bound 0.0580 instead of 0.0581 m at 8, with
            15-22% fewer evaluations; the stlpy set at 1 s and 0.05 s unchanged).
        screening_iterations: the same for the screening stages, a cheap screen
            (enough to rank the starts).
        screening_cuts: successive halving of the screen: after each of these
            iteration counts (< ``screening_iterations``) only the better half
            (smooth robustness, rounded up) of the starts still screened goes on, from
            where it stopped (a new solve); () screens every start for all
            ``screening_iterations`` at once. Off by default: a cut at 10 (15, 20)
            of 30 lost the best start on map0 with 2 and 8 UAVs and map1 with 4
            (measured, docs/RESEARCH.md), for 20% less time at 4-16 UAVs.
        finalist_iterations: a finalist that the screen left unconverged continues
            its last screening stage from there for up to this many iterations more,
            before the last stage. 70 (100 in all with the screen's 30; was 170):
            measured on map0 with 2-16 UAVs and the stlpy set at 1 s and 0.05 s, the
            same sampled robustness and bound (to 1e-4 m) with 17-24% fewer
            evaluations on map0 (stlpy: the same or fewer, but stepping stones at
            0.05 s, 16% more), but for 8 UAVs (bound 0.0581 instead of 0.0580 m) and
            16 (sampled 0.0188 instead of 0.0192, bound 0.0029 instead of 0.0018):
            where the last stage reaches its limit, the plan depends on the budget.
        tolerance: optimality tolerance of the solver.
        continuous_density: dense samples per sample period for the continuous bound.
        selection: how stages and starts are ranked, ``"certified"`` or ``"sampled"``
            (see the module docstring).
        margin_on_demand: the last stage is first solved without the margin
            constraint, and again with it (from there) only when its smooth
            robustness misses the bound and its exact figures miss the margin
            (see :func:`_margin_solves`); False: always with it (Fly-by-Logic's
            formulation; the same plans on map0, at twice the last stage's time).
        workers: screen the starts on a new local Dask cluster of this many
            single-threaded worker processes (created for the screening, closed
            after it); None: serially in this process, unless ``scheduler`` is set
            or :func:`plan` is given a client.
        scheduler: screen the starts on the Dask scheduler at this address
            (``tcp://host:port``) instead.
    """

    solver: str = "snopt"
    smoothing_schedule: tuple[float, ...] = (1.0, 4.0)
    max_smoothing_factor: float = 8.0
    n_random_starts: int | None = None
    finalists: int = 1
    seed: int = 0
    start_noise: float = 0.1
    routes_per_tour: int = 2
    max_iterations: int = 200
    screening_iterations: int = 30
    screening_cuts: tuple[int, ...] = ()
    finalist_iterations: int = 70
    tolerance: float = 1e-6
    continuous_density: int = 10
    selection: str = "certified"
    margin_on_demand: bool = True
    workers: int | None = None
    scheduler: str | None = None

    def __post_init__(self) -> None:
        if self.solver not in SOLVERS:
            raise ValueError(f"solver must be one of {SOLVERS}, got {self.solver!r}")
        if self.selection not in SELECTIONS:
            raise ValueError(f"selection must be one of {SELECTIONS}, got {self.selection!r}")
        if not self.smoothing_schedule or min(self.smoothing_schedule) <= 0:
            raise ValueError("smoothing_schedule needs positive multiples of the mission's C")
        if any(isinstance(c, bool) or c < 1 for c in self.screening_cuts):
            raise ValueError(f"screening_cuts must be positive, got {self.screening_cuts}")
        if self.workers is not None and self.scheduler is not None:
            raise ValueError("give workers or scheduler, not both")
        if self.workers is not None and (isinstance(self.workers, bool) or self.workers < 1):
            raise ValueError(f"workers must be at least 1, got {self.workers}")

    @property
    def parallel(self) -> bool:
        """The starts are screened on Dask (``workers`` or ``scheduler`` is set)."""
        return self.workers is not None or self.scheduler is not None


@dataclass(frozen=True)
class StageResult:
    """One solve of the program from a starting point.

    Attributes:
        x: the free waypoints found (flat), m.
        robustness: their exact sampled robustness, m.
        continuous: the certified lower bound of their continuous-time robustness, m.
        smooth: their smooth robustness, m, at smoothing C (1/m) with error bound
            ``epsilon`` (smooth - exact <= epsilon), m.
        evaluations: robustness-gradient evaluations the solve used.
        solver: ``snopt`` or ``ipopt``.  status: the solver's result code.
    """

    x: np.ndarray
    robustness: float
    continuous: float
    smooth: float
    smoothing: float
    epsilon: float
    evaluations: int
    solver: str
    status: str

    @property
    def score(self) -> float:
        """The smaller of the two robustness figures (what ``"certified"`` ranks by), m."""
        return min(self.robustness, self.continuous)

    def rank(self, selection: str, margin: float) -> tuple[float, ...]:
        """Sort key of this stage (larger is better) under ``selection`` and ``margin`` (m)."""
        if selection == "sampled":
            return (
                float(self.robustness > margin),
                float(self.continuous > margin),
                self.robustness,
            )
        return (self.score,)


def _better(
    stage: StageResult | None, than: StageResult | None, options: PlannerOptions, margin: float
) -> bool:
    """``stage`` ranks above ``than`` (None ranks below everything)."""
    if stage is None:
        return False
    return than is None or stage.rank(options.selection, margin) > than.rank(
        options.selection, margin
    )


def initial_starts(problem: PlanningProblem, options: PlannerOptions) -> list[Start]:
    """The starting points of :mod:`.initial_guess` for ``problem``.

    Raises:
        InputError: no waypoints meet the kinematic limits inside the workspace.
    """
    mission = problem.mission
    tm = problem.trajectory_map
    lower, upper = problem.workspace_lower, problem.workspace_upper
    try:
        return starting_points(
            mission.spec,
            mission.drone_names,
            mission.regions,
            problem.start_positions,
            problem.start_velocities,
            tm.segment_duration * np.arange(1, tm.n_segments + 1),
            problem.rows,
            lower,
            upper,
            mission.limits.velocity,
            tm.segment_duration,
            mission.planner.starts if options.n_random_starts is None else options.n_random_starts,
            np.random.default_rng(options.seed),
            options.start_noise * (upper - lower),
            routes_per_tour=options.routes_per_tour,
            score=lambda waypoints: problem.exact_robustness(waypoints.ravel()),
            shape=tm.shape,
        )
    except ValueError as error:
        raise InputError(mission.source, "limits", str(error)) from None


def _solver(
    name: str, options: PlannerOptions, iterations: int, variables: int
) -> tuple[SnoptSolver | IpoptSolver, SolverOptions]:
    """The solver ``name`` with the options of :class:`PlannerOptions`, ``iterations`` at
    most, for a program of ``variables`` decision variables (SNOPT's Hessian, see
    :data:`DENSE_HESSIAN_MAX_VARIABLES`)."""
    solver_options = SolverOptions()
    if name == "snopt":
        solver = SnoptSolver()
        sid = solver.solver_id()
        solver_options.SetOption(sid, "Major iterations limit", iterations)
        solver_options.SetOption(sid, "Major optimality tolerance", options.tolerance)
        solver_options.SetOption(sid, "Major feasibility tolerance", 1e-8)
        solver_options.SetOption(sid, "Minor feasibility tolerance", 1e-9)
        # no finite-difference check of our analytic gradient at the start of every
        # solve (SNOPT's default "cheap test": evaluations that do not move the iterates)
        solver_options.SetOption(sid, "Verify level", -1)
        # no iteration log is written (no print file), but SNOPT formats its lines at
        # the default levels anyway: 3% of a solve at 4 UAVs, the same iterates
        solver_options.SetOption(sid, "Major print level", 0)
        solver_options.SetOption(sid, "Minor print level", 0)
        if variables > DENSE_HESSIAN_MAX_VARIABLES:
            solver_options.SetOption(sid, "Hessian limited memory", 0)
    else:
        solver = IpoptSolver()
        sid = solver.solver_id()
        solver_options.SetOption(sid, "max_iter", iterations)
        solver_options.SetOption(sid, "tol", options.tolerance)
        solver_options.SetOption(sid, "hessian_approximation", "limited-memory")
        solver_options.SetOption(sid, "print_level", 0)
        solver_options.SetOption(sid, "bound_relax_factor", 0.0)
    return solver, solver_options


def _continuous_bound(
    problem: PlanningProblem, x: np.ndarray, options: PlannerOptions
) -> ContinuousBound:
    mission = problem.mission
    return continuous_lower_bound(
        mission.spec,
        mission.drone_names,
        mission.regions,
        problem.trajectory_map,
        problem.waypoints(x),
        problem.start_velocities,
        problem.sample_period,
        options.continuous_density,
    )


def solve_stage(
    problem: PlanningProblem,
    function: RobustnessFunction,
    x0: np.ndarray,
    required_smooth: float | None,
    options: PlannerOptions,
    iterations: int | None = None,
    program: WaypointProgram | None = None,
) -> StageResult | None:
    """Maximizes the smooth robustness from ``x0`` (flat free waypoints).

    Args:
        problem: the planning problem.
        function: the smooth robustness at this stage's C.
        x0: the starting point.
        required_smooth: lower bound on the smooth robustness (the margin
            constraint), or None for none.
        options: solver settings; ``options.solver`` first, the other as fallback.
        iterations: iteration limit; None for ``options.max_iterations``.
        program: the problem's program, reused across solves; None builds one.

    Returns:
        the first feasible solution, or None when no solver returned one.

    Raises:
        ValueError: the spec's interval ends fit no grid for the continuous bound
            (:func:`plan` checks this first).
    """
    program = program or WaypointProgram(problem, LIMIT_TIGHTENING)
    order = [options.solver] + [s for s in SOLVERS if s != options.solver]
    for name in order:
        solver, solver_options = _solver(
            name, options, iterations or options.max_iterations, x0.size
        )
        if not (solver.available() and solver.enabled()):
            continue
        before = function.evaluations
        result, x = program.solve(solver, solver_options, function, x0, required_smooth)
        status = str(result.get_solution_result()).removeprefix("SolutionResult.")
        if problem.is_feasible(x):
            return StageResult(
                x=x,
                robustness=problem.exact_robustness(x),
                continuous=_continuous_bound(problem, x, options).lower_bound,
                smooth=function.value_and_gradient(x)[0],
                smoothing=function.smoothing,
                epsilon=function.epsilon_over,
                evaluations=function.evaluations - before,
                solver=name,
                status=status,
            )
        # A start that one solver cannot bring to a feasible point is routine in a
        # multi-start (the next solver, or the next start, takes over): not a warning.
        log.debug("%s returned no feasible point from this start (status %s)", name, status)
    return None


def solve_from_start(
    problem: PlanningProblem,
    name: str,
    x0: np.ndarray,
    functions: list[RobustnessFunction],
    margin: float,
    options: PlannerOptions,
    iterations: int | None = None,
    constrain_last: bool = True,
    program: WaypointProgram | None = None,
) -> tuple[StartOutcome, StageResult | None, np.ndarray]:
    """Runs the continuation stages ``functions`` from ``x0`` (flat free waypoints).

    Each stage starts where the previous one ended; with ``constrain_last`` the last
    stage carries the margin constraint (with ``options.margin_on_demand``: only in
    a second solve, when the first one misses it); ``iterations`` limits each stage
    (None: ``options.max_iterations``); ``program`` is the problem's program (None:
    one is built). Returns the outcome, the best stage by :meth:`StageResult.rank`
    (None when no stage was solved) and the last point.
    """
    program = program or WaypointProgram(problem, LIMIT_TIGHTENING)
    x = x0
    best: StageResult | None = None
    evaluations, status = 0, "not solved"
    for i, function in enumerate(functions):
        last = i == len(functions) - 1
        required = function.epsilon_over + margin if last and constrain_last else None
        for stage in _margin_solves(
            problem, function, x, required, margin, options, iterations, program
        ):
            evaluations += stage.evaluations
            x, status = stage.x, stage.status
            if _better(stage, best, options, margin):
                best = stage
    robustness = best.robustness if best else problem.exact_robustness(x0)
    return StartOutcome(name, robustness, evaluations, status), best, x


def _margin_solves(
    problem: PlanningProblem,
    function: RobustnessFunction,
    x0: np.ndarray,
    required: float | None,
    margin: float,
    options: PlannerOptions,
    iterations: int | None,
    program: WaypointProgram,
):
    """The solved stages of one continuation stage: one, or two with the margin on demand.

    With ``options.margin_on_demand`` and a ``required`` smooth robustness, the stage
    is solved without the constraint first; only a solution whose smooth robustness
    is below ``required`` and whose exact figures miss ``margin`` (m: its sampled
    robustness or their continuous-time bound is at most it) is solved again with
    it, from that solution. The constraint is a sufficient condition for the exact
    sampled robustness to exceed the margin: a solution whose exact figures both
    exceed it already has what the constraint would buy (map0 with 16 UAVs: the
    second solve took a third of the plan's time, for the same plan).
    """
    first = required if required is not None and not options.margin_on_demand else None
    stage = solve_stage(problem, function, x0, first, options, iterations, program)
    if stage is not None:
        yield stage
    if required is None or first is not None:
        return
    if stage is None or (stage.smooth < required and stage.score <= margin):
        x = x0 if stage is None else stage.x
        again = solve_stage(problem, function, x, required, options, iterations, program)
        if again is not None:
            yield again


#: One screened start: its outcome, its best stage (None if unsolved) and its last point.
Screened = tuple[StartOutcome, "StageResult | None", np.ndarray]


def screen_starts(
    problem: PlanningProblem,
    starts: list[Start],
    functions: list[RobustnessFunction],
    margin: float,
    options: PlannerOptions,
    program: WaypointProgram | None = None,
    iterations: int | None = None,
) -> list[Screened]:
    """Runs the screening stages ``functions`` from every start, in this process.

    Each start gets ``iterations`` (None: ``options.screening_iterations``) per stage,
    without the margin constraint; ``program`` is the problem's program (None: one is
    built).
    """
    program = program or WaypointProgram(problem, LIMIT_TIGHTENING)
    return [
        solve_from_start(
            problem,
            s.name,
            s.waypoints.ravel(),
            functions,
            margin,
            options,
            iterations or options.screening_iterations,
            constrain_last=False,
            program=program,
        )
        for s in starts
    ]


def screening_rounds(options: PlannerOptions) -> list[int]:
    """Iterations of each round of the screen: ``options.screening_iterations`` split at
    ``options.screening_cuts`` (those inside it)."""
    total = options.screening_iterations
    cuts = sorted({c for c in options.screening_cuts if c < total})
    bounds = [0, *cuts, total]
    return [b - a for a, b in zip(bounds, bounds[1:], strict=False)]


#: One round of the screen: the starts (their points so far), iterations per stage.
ScreenRound = Callable[[list[Start], int], list[Screened]]


def screen_in_rounds(
    starts: list[Start],
    screen_round: ScreenRound,
    rounds: list[int],
    options: PlannerOptions,
    margin: float,
) -> tuple[list[Screened], list[int]]:
    """Successive halving: every start runs ``rounds[0]`` iterations; before each further
    round only the better half (rounded up) of the starts of the round before goes on,
    from its last point (a start the solver finished is not solved again).

    Returns:
        the screened starts in the order of ``starts`` (outcomes over all their rounds,
        best stage, last point) and the start indices best first: the last round's
        starts by their last smooth robustness, then those cut later before those cut
        earlier. With one round: every start screened at once, ranked by smooth
        robustness (ties in start order).
    """
    runs: list[Screened] = list(screen_round(starts, rounds[0]))
    latest = [stage for _, stage, _ in runs]
    alive, cut = list(range(len(starts))), []
    for iterations in rounds[1:]:
        ranked = sorted(alive, key=lambda i: _screen_score(latest[i]), reverse=True)
        keep = set(ranked[: (len(ranked) + 1) // 2])
        cut = ranked[len(keep) :] + cut
        alive = [i for i in alive if i in keep]
        todo = [i for i in alive if runs[i][0].status != "kSolutionFound"]
        batch = [Start(starts[i].name, runs[i][2].reshape(starts[i].waypoints.shape)) for i in todo]
        for i, (more, more_stage, x) in zip(todo, screen_round(batch, iterations), strict=True):
            outcome, stage = _merged(runs[i][0], runs[i][1], more, more_stage, options, margin)
            runs[i], latest[i] = (outcome, stage, x), more_stage
    ranked = sorted(alive, key=lambda i: _screen_score(latest[i]), reverse=True)
    return runs, ranked + cut


def _merged(
    outcome: StartOutcome,
    stage: StageResult | None,
    more: StartOutcome,
    more_stage: StageResult | None,
    options: PlannerOptions,
    margin: float,
) -> tuple[StartOutcome, StageResult | None]:
    """A start's outcome and best stage after a further solve (``more``) from its point."""
    outcome = StartOutcome(
        outcome.name,
        max(outcome.robustness, more.robustness),
        outcome.evaluations + more.evaluations,
        more.status,
    )
    return outcome, more_stage if _better(more_stage, stage, options, margin) else stage


def _screen_score(stage: StageResult | None) -> float:
    """How promising a screened start is: its smooth robustness (-inf if unsolved)."""
    return -math.inf if stage is None else stage.smooth


def plan(
    mission: Mission,
    margin: float = 0.0,
    options: PlannerOptions | None = None,
    progress: Callable[[str], None] | None = None,
    client=None,
) -> PlanResult:
    """Plans splines (the mission's ``planner.spline`` family) of every UAV that maximize
    the STL robustness.

    Args:
        mission: the mission.
        margin: the robustness the plan must exceed (``stl.required_margin`` of
            the controller's deltas), m; >= 0.
        options: planner settings; None for the defaults.
        progress: called with one line per start and refinement (default: log at INFO).
        client: a ``distributed.Client`` to screen the starts on (one task per start);
            None: as ``options.workers`` / ``options.scheduler`` say (default: serially).

    Returns:
        the best plan found, also when it misses the margin (see ``margin_met``).

    Raises:
        InputError: a start outside the workspace or too fast, a spec that looks
            past the plan's horizon, limits that admit no waypoints, or a bad margin;
            no scheduler at ``options.scheduler``, or a Dask worker without drake-codesign.
    """
    options = options or PlannerOptions()
    report = progress or log.info
    if not (math.isfinite(margin) and margin >= 0.0):
        raise InputError("margin", "", f"must be a finite number >= 0, got {margin}")
    # One BLAS thread for the whole plan: the only products large enough for OpenBLAS to
    # split (the dense samples of the continuous-time bound, (n, K + 2) @ (K + 2, 3 n_drones))
    # are too thin for a second thread to pay; handing them to its pool cost CPU time.
    with one_blas_thread():
        return _plan(mission, margin, options, report, client)


def _plan(
    mission: Mission,
    margin: float,
    options: PlannerOptions,
    report: Callable[[str], None],
    client,
) -> PlanResult:
    """:func:`plan` once its arguments are checked."""
    started = time.perf_counter()
    check_plan_memory(mission, options.continuous_density)  # before any map is allocated
    problem = build_problem(mission)
    try:
        aligned_grid_spacing(mission.spec, problem.sample_period, options.continuous_density)
    except ValueError as error:
        raise InputError(mission.source, "spec", f"no continuous-time bound: {error}") from None
    starts = initial_starts(problem, options)
    base_c = float(mission.planner.smoothing)
    functions = [RobustnessFunction(problem, f * base_c) for f in options.smoothing_schedule]
    program = WaypointProgram(problem, LIMIT_TIGHTENING)
    screening = functions[:-1]
    if screening and (client is not None or options.parallel) and len(starts) > 1:
        from drake_codesign.planning.parallel import screen_on_dask  # the Dask side

        runs, order, where = screen_on_dask(client, problem, starts, screening, margin, options)
    elif screening:

        def screen_round(batch: list[Start], iterations: int) -> list[Screened]:
            return screen_starts(problem, batch, screening, margin, options, program, iterations)

        rounds = screening_rounds(options)
        runs, order = screen_in_rounds(starts, screen_round, rounds, options, margin)
        where = "serial"
    else:
        runs = screen_starts(problem, starts, screening, margin, options, program)
        order, where = list(range(len(runs))), "serial"
    best, best_start, outcomes = _solve_starts(
        problem, runs, order, functions, margin, options, report, program
    )
    best, refinement_evaluations = _refine(problem, best, margin, options, report, program)
    evaluations = refinement_evaluations + sum(o.evaluations for o in outcomes)
    return _result(
        problem, best, best_start, margin, outcomes, evaluations, started, options, where
    )


def _solve_starts(
    problem: PlanningProblem,
    runs: list[Screened],
    order: list[int],
    functions: list[RobustnessFunction],
    margin: float,
    options: PlannerOptions,
    report: Callable[[str], None],
    program: WaypointProgram,
) -> tuple[StageResult, str, list[StartOutcome]]:
    """Runs the last stage on the finalists (the first ``options.finalists`` of ``order``,
    the screen's ranking) of the screened starts ``runs`` (in start order); returns the
    winner.

    Raises:
        InputError: no solver returned a feasible point from any start.
    """
    screening, final = functions[:-1], functions[-1:]
    finalists = set(order[: options.finalists]) if screening else set(order)
    outcomes: list[StartOutcome] = []
    best: StageResult | None = None
    best_start = ""
    for i, (outcome, stage, x) in enumerate(runs):
        if i in finalists:
            outcome, stage = _finish(
                problem, outcome, stage, x, screening, final, margin, options, program
            )
        outcomes.append(outcome)
        report(
            f"start {outcome.name}: exact robustness {outcome.robustness:.4f} "
            f"({outcome.evaluations} evaluations, {outcome.status}"
            f"{'' if i in finalists else ', screened out'})"
        )
        if _better(stage, best, options, margin):
            best, best_start = stage, outcome.name
    if best is None:
        raise InputError(problem.mission.source, "", "no solver returned a feasible plan")
    return best, best_start, outcomes


def _finish(
    problem: PlanningProblem,
    outcome: StartOutcome,
    stage: StageResult | None,
    x: np.ndarray,
    screening: list[RobustnessFunction],
    final: list[RobustnessFunction],
    margin: float,
    options: PlannerOptions,
    program: WaypointProgram,
) -> tuple[StartOutcome, StageResult | None]:
    """A finalist: its last screening stage continued (if unconverged), then the last stage.

    Returns its outcome over all its stages and its best stage.
    """
    runs = []
    if screening and outcome.status != "kSolutionFound" and options.finalist_iterations > 0:
        runs.append(
            solve_from_start(
                problem,
                outcome.name,
                x,
                screening[-1:],
                margin,
                options,
                options.finalist_iterations,
                constrain_last=False,
                program=program,
            )
        )
        x = runs[-1][2]
    runs.append(solve_from_start(problem, outcome.name, x, final, margin, options, program=program))
    for more, more_stage, _ in runs:
        outcome, stage = _merged(outcome, stage, more, more_stage, options, margin)
    return outcome, stage


def _refine(
    problem: PlanningProblem,
    best: StageResult,
    margin: float,
    options: PlannerOptions,
    report: Callable[[str], None],
    program: WaypointProgram,
) -> tuple[StageResult, int]:
    """Doubles C from the winner while it misses the margin; returns it and the evaluations."""
    base_c = float(problem.mission.planner.smoothing)
    factor, evaluations = options.smoothing_schedule[-1], 0
    while best.score <= margin and 2 * factor <= options.max_smoothing_factor * (1 + 1e-12):
        factor *= 2
        function = RobustnessFunction(problem, factor * base_c)
        stage = solve_stage(
            problem, function, best.x, function.epsilon_over + margin, options, program=program
        )
        if stage is None:
            break
        evaluations += stage.evaluations
        report(
            f"smoothing {function.smoothing:g}: exact robustness {stage.robustness:.4f} "
            f"(continuous >= {stage.continuous:.4f})"
        )
        if _better(stage, best, options, margin):
            best = stage
    return best, evaluations


def _result(
    problem: PlanningProblem,
    best: StageResult,
    start: str,
    margin: float,
    outcomes: list[StartOutcome],
    evaluations: int,
    started: float,
    options: PlannerOptions,
    screening: str,
) -> PlanResult:
    """Assembles the :class:`PlanResult` of the winning stage."""
    mission = problem.mission
    tm = problem.trajectory_map
    waypoints = problem.waypoints(best.x)
    bound = _continuous_bound(problem, best.x, options)
    return PlanResult(
        drone_names=tuple(mission.drone_names),
        waypoints=waypoints,
        start_velocities=problem.start_velocities,
        segment_duration=tm.segment_duration,
        sample_period=problem.sample_period,
        sample_times=tm.sample_times,
        states=problem.states(best.x),
        trajectories={
            name: spline_trajectory(
                waypoints[d], problem.start_velocities[d], tm.segment_duration, tm.shape
            )
            for d, name in enumerate(mission.drone_names)
        },
        robustness=best.robustness,
        robustness_continuous=bound.lower_bound,
        continuous_bound=bound,
        smooth_robustness=best.smooth,
        epsilon=best.epsilon,
        smoothing=best.smoothing,
        margin=float(margin),
        solver=best.solver,
        iterations=evaluations,
        solve_time_s=time.perf_counter() - started,
        start=start,
        starts=tuple(outcomes),
        selection=options.selection,
        spline=tm.shape.name,
        screening=screening,
    )
