"""The planner's screening of its starts on Dask: one task per start and round.

A ``MathematicalProgram`` does not pickle, so a task gets what describes the
problem -- the :class:`~drake_codesign.planning.problem.PlanningProblem` (plain
arrays and the mission; scattered to the workers once per call), the screening
stages' smoothing C, the start, the margin and the
:class:`~drake_codesign.planning.planner.PlannerOptions` -- and builds its own
:class:`~drake_codesign.planning.program.WaypointProgram` and
:class:`~drake_codesign.planning.problem.RobustnessFunction` (about 10 ms on Fly-by-Logic's
map1 with 4 UAVs). It then runs exactly the serial screening
(:func:`~drake_codesign.planning.planner.screen_starts`) on its one start, for one
round of the successive halving (the rounds and the cuts between them are those of
the serial screen, :func:`~drake_codesign.planning.planner.screen_in_rounds`): the
same program, the same starting point and the same solver options, so the
screened points are the serial ones (the tests compare them bit for bit on a
small mission) and the finalists, which continue in the calling process, are
the same.

The client is the caller's, or one of :func:`drake_codesign.cluster.dask_client`
(a LocalCluster of ``options.workers`` single-threaded processes, or the
scheduler at ``options.scheduler``) opened for the screening and closed after it.
"""

from __future__ import annotations

import uuid

from drake_codesign.cluster import dask_client, one_reason
from drake_codesign.errors import InputError
from drake_codesign.planning.initial_guess import Start
from drake_codesign.planning.planner import (
    LIMIT_TIGHTENING,
    PlannerOptions,
    Screened,
    screen_in_rounds,
    screen_starts,
    screening_rounds,
)
from drake_codesign.planning.problem import PlanningProblem, RobustnessFunction
from drake_codesign.planning.program import WaypointProgram


def screen_task(
    problem: PlanningProblem,
    smoothings: tuple[float, ...],
    start: Start,
    margin: float,
    options: PlannerOptions,
    iterations: int | None = None,
) -> Screened:
    """Dask task: the screening stages (smoothing C, 1/m, in order) from one start,
    ``iterations`` per stage (None: ``options.screening_iterations``).

    Returns:
        the start's outcome, its best stage (None when no solver returned a feasible
        point) and its last point (flat free waypoints, m), as the serial screening does.
    """
    program = WaypointProgram(problem, LIMIT_TIGHTENING)
    functions = [RobustnessFunction(problem, c) for c in smoothings]
    return screen_starts(problem, [start], functions, margin, options, program, iterations)[0]


def warm_up() -> bool:
    """Imports the planner on a worker (Drake and SNOPT included) before its first task."""
    import drake_codesign.planning.planner  # noqa: F401

    return True


def screen_on_dask(
    client,
    problem: PlanningProblem,
    starts: list[Start],
    functions: list[RobustnessFunction],
    margin: float,
    options: PlannerOptions,
) -> tuple[list[Screened], list[int], str]:
    """Screens every start as its own Dask task on ``client`` (None: a client of
    ``options.workers`` / ``options.scheduler``, for this call), round by round of the
    successive halving (:func:`~drake_codesign.planning.planner.screen_in_rounds`).

    Returns:
        the screened starts in the order of ``starts``, their ranking (indices, best
        first), and where they ran (``"dask, N workers"``).

    Raises:
        InputError: ``--workers`` < 1, no scheduler at ``--scheduler``, or a worker
            that cannot import drake-codesign.
    """
    smoothings = tuple(f.smoothing for f in functions)
    with dask_client(client, options.workers, options.scheduler) as dask:
        workers = _warm_up(dask)
        shared = dask.scatter(problem)

        def screen_round(batch: list[Start], iterations: int) -> list[Screened]:
            tag, futures = uuid.uuid4().hex[:8], []  # a tag per round: its keys are new
            for i, start in enumerate(batch):
                key = f"planner-screen-{tag}-{i}"
                args = (shared, smoothings, start, margin, options, iterations)
                futures.append(dask.submit(screen_task, *args, key=key, pure=False))
            try:
                return dask.gather(futures)
            finally:
                for future in futures:
                    future.cancel()

        try:
            rounds = screening_rounds(options)
            runs, order = screen_in_rounds(starts, screen_round, rounds, options, margin)
        finally:
            shared.cancel()
    return runs, order, f"dask, {workers} workers"


def _warm_up(client) -> int:
    """Every worker imports the planner; returns the number of workers.

    Raises:
        InputError: a worker cannot import drake-codesign (a cluster without it),
            or the cluster has no worker.
    """
    try:
        warmed = client.run(warm_up)
    except Exception as error:  # whatever the worker raised, as one line
        raise InputError(
            "--scheduler", "", f"a worker cannot run drake-codesign: {one_reason(error)}"
        ) from None
    if not warmed:
        raise InputError("--scheduler", "", "the Dask cluster has no workers to plan on")
    return len(warmed)
