"""Planner benchmark: drake-codesign (Drake + SNOPT + numpy gradients) vs CasADi + IPOPT.

For each case (Fly-by-Logic mission and UAV count) the table gives the median
wall time of several planning calls and the exact sampled robustness of the
plan, for our planner and for a baseline written with the paper's toolchain:
the same formulation (waypoint variables, the same continuous-time kinematic
rows and workspace bounds, the same smooth robustness, the same continuation
on C with the margin constraint in the last stage, the same screening of the
starts and iteration limits) built as a CasADi SX graph and solved by IPOPT
(MUMPS, L-BFGS Hessian, tol 1e-6, as Fly-by-Logic), from the same starting
points (``base``), and from the first start only (``1-start``: Fly-by-Logic's
single initial guess through the same continuation). Our planner adds the
margin constraint only when a last stage misses it; the baseline always has it
(Fly-by-Logic's formulation). All are measured in the same run, the runs of a
case interleaved; the baseline's time includes building its NLPs but not
computing the starts (which it gets from our planner), so the ratios are
conservative. ``speedup`` is base / ours; ``ours/1`` is ours / 1-start; ``ours cpu`` is
the CPU time of our planner (this process; median) and ``cpu/1`` its ratio to the
1-start baseline's CPU time, less sensitive than wall time to the load of a shared
machine (both run in this process; its CPU time counts all its threads).
``--single-only`` skips the multi-start baseline (its columns show ``-``).

Cases are ``MAP:UAVS`` (Fly-by-Logic map0 / map1) or a mission file, optionally
``FILE@DT`` to plan it at sample period DT s. ``--set stlpy`` adds our
translations of stlpy's benchmarks (analysis/stl_benchmarks/) at their own sample
period and at 1 s (where their segments are a whole number of seconds; the door
puzzle has a file of its own at 1 s), ranked as ``drake-codesign plan --delta 0``
ranks (by the spec's robustness at the samples; ``--selection``).

Example: ``python analysis/bench_planner.py --cases map0:2 map0:4 --repeats 5``;
``python analysis/bench_planner.py --cases --set stlpy --selection sampled --repeats 3``

``--splines`` prints another table instead: the two spline families (min-jerk,
min-snap at its default snap limit, and min-snap at every ``--snap-limits`` value)
on each case, same run: median planning time and its ratio to min-jerk's, the
sampled robustness and its continuous-time bound, the largest jerk step at a
waypoint (one-sided values 1e-9 s apart; 0 for min-snap) and the largest snap
inside a segment. ``--fly CASE ...`` also flies those cases' rows with ``run``'s
pipeline (the shipped certificate ``run`` picks) and gives the mixer clamps
summed over the UAVs, the largest attitude error against the certificate's
bound, the largest V/eta and the chain's verdict. Example:
``python analysis/bench_planner.py --splines --cases map0:2 map0:4 map1:4 --fly map1:4``

``--parallel`` prints another table instead: the screening of the starts serially and
on Dask (``plan --workers``), for ``--starts`` random starts (``planner.starts``) on each
case, same run, interleaved: median time, sampled robustness and its continuous-time
bound, their ratio, and whether the two plans are the same bit for bit. The Dask
column uses one LocalCluster of ``--workers`` single-threaded workers started before
the table (a warm client, as a notebook or a campaign holds); the time to start it,
which ``plan --workers`` pays on every call, is printed on its own line. Example:
``python analysis/bench_planner.py --parallel --cases map0:2 map1:4 --starts 1 4 8 16
--repeats 3``
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import statistics
import sys
import time
from pathlib import Path

import casadi as ca
import numpy as np

from drake_codesign.mission import (
    DEFAULT_MIN_SNAP_SNAP,
    fbl_multi_mission,
    fbl_reach_avoid,
    load_mission,
)
from drake_codesign.planning import PlannerOptions, plan
from drake_codesign.planning.continuous import continuous_lower_bound, signal_rates
from drake_codesign.planning.planner import initial_starts
from drake_codesign.planning.problem import RobustnessFunction, build_problem
from drake_codesign.stl import (
    Always,
    And,
    Compare,
    Distance,
    Eventually,
    Implies,
    In,
    Not,
    Or,
    Until,
)
from drake_codesign.stl.formula import SIGNALS
from drake_codesign.stl.windows import window_offsets

MISSIONS = {"map0": fbl_reach_avoid, "map1": fbl_multi_mission}

#: The baseline is skipped for an ``until`` spec sampled more often than this: its CasADi
#: graph of ``until`` grows with the square of the window (door puzzle at 0.05 s: 601
#: samples, more than 4 GB before IPOPT starts).
BASELINE_UNTIL_SAMPLES = 200

#: Our translations of stlpy's benchmarks (mission files).
STLPY = sorted((Path(__file__).resolve().parent / "stl_benchmarks").glob("stlpy-*.yaml"))


def _soft(values, smoothing, sign):
    """CasADi soft max (sign=+1) / soft min (sign=-1) of a list of SX scalars."""
    if len(values) == 1:
        return values[0]
    return sign * ca.logsumexp(sign * smoothing * ca.vertcat(*values)) / smoothing


def _casadi_robustness(phi, signals, regions, n, dt, smoothing):
    """Smooth robustness at t = 0 as an SX expression, node by node as stl.smooth does.

    ``signals[drone]`` is an SX matrix (n, 9) of sampled [p, v, a].
    """

    def values(node, count):
        if isinstance(node, In):
            box, p = regions[node.region], signals[node.drone]
            return [
                _soft(
                    [p[k, a] - box.lower[a] for a in range(3)]
                    + [box.upper[a] - p[k, a] for a in range(3)],
                    smoothing,
                    -1.0,
                )
                for k in range(count)
            ]
        if isinstance(node, Distance):
            pa, pb = signals[node.a], signals[node.b]
            sign = 1.0 if node.op in (">=", ">") else -1.0
            out = []
            for k in range(count):
                gaps = [pa[k, a] - pb[k, a] for a in range(3)]
                out.append(sign * (_soft(gaps + [-g for g in gaps], smoothing, 1.0) - node.c))
            return out
        if isinstance(node, Compare):
            column = SIGNALS.index(node.signal)
            sign = 1.0 if node.op in (">=", ">") else -1.0
            return [sign * (signals[node.drone][k, column] - node.c) for k in range(count)]
        if isinstance(node, Not):
            return [-v for v in values(node.phi, count)]
        if isinstance(node, Implies):
            left, right = values(node.left, count), values(node.right, count)
            return [_soft([-a, b], smoothing, 1.0) for a, b in zip(left, right, strict=True)]
        if isinstance(node, And | Or):
            sign = -1.0 if isinstance(node, And) else 1.0
            children = [values(child, count) for child in node.operands]
            return [_soft([c[k] for c in children], smoothing, sign) for k in range(count)]
        if isinstance(node, Always | Eventually):
            lo, hi = window_offsets(node.a, node.b, dt)
            sign = -1.0 if isinstance(node, Always) else 1.0
            child = values(node.phi, min(count + hi, n))
            out = []
            for k in range(count):
                indices = [k + lo] + [k + j for j in range(lo + 1, hi + 1) if k + j <= n - 1]
                out.append(_soft([child[min(i, n - 1)] for i in indices], smoothing, sign))
            return out
        if isinstance(node, Until):
            lo, hi = window_offsets(node.a, node.b, dt)
            lo, hi = min(lo, n - 1), min(hi, n - 1)
            child = min(count + hi, n)
            left, right = values(node.left, child), values(node.right, child)
            out = []
            for k in range(count):
                ends = [k + lo] + [k + j for j in range(lo + 1, hi + 1) if k + j <= n - 1]
                terms = [
                    _soft([right[min(e, n - 1)]] + left[k : e + 1], smoothing, -1.0) for e in ends
                ]
                out.append(_soft(terms, smoothing, 1.0))
            return out
        raise NotImplementedError(f"baseline does not handle {type(node).__name__}")

    return values(phi, 1)[0]


def _baseline(problem, starts, options, margin):
    """CasADi + IPOPT, same formulation, starts, schedule and ranking as ``options``.

    Every start gets ``options.screening_iterations`` on the screening stages, the
    ``options.finalists`` best by smooth robustness ``options.finalist_iterations``
    more on the last screening stage and then the last stage, which always carries
    the margin constraint (Fly-by-Logic's formulation). With one start (the
    single-start baseline) the screening stages run ``screening_iterations +
    finalist_iterations`` at once. Returns (exact, continuous) robustness, m.
    """
    mission = problem.mission
    tm = problem.trajectory_map
    n_drones, n_segments, _ = problem.variable_shape
    x = ca.SX.sym("x", n_drones * n_segments * 3)
    free = ca.reshape(x, 3, n_drones * n_segments)  # column (d, k) = waypoint k+1 of drone d
    matrices = [ca.DM(m) for m in (tm.position, tm.velocity, tm.acceleration)]
    rows = ca.DM(problem.rows.matrix)
    signals, linear, lbg, ubg = {}, [], [], []
    for d, name in enumerate(mission.drone_names):
        columns = []
        for axis in range(3):
            z = ca.vertcat(
                problem.start_positions[d, axis],
                free[axis, d * n_segments : (d + 1) * n_segments].T,
                problem.start_velocities[d, axis],
            )
            columns.append(z)
            linear.append(rows @ z)
            lbg.append(problem.rows.lower)
            ubg.append(problem.rows.upper)
        signals[name] = ca.horzcat(*[m @ z for m in matrices for z in columns])
    lbx = np.tile(problem.workspace_lower, n_drones * n_segments)
    ubx = np.tile(problem.workspace_upper, n_drones * n_segments)
    schedule = options.smoothing_schedule
    nlps = []
    for i, factor in enumerate(schedule):
        smoothing = factor * mission.planner.smoothing
        rob = _casadi_robustness(
            mission.spec, signals, mission.regions, tm.n_samples, problem.sample_period, smoothing
        )
        g, low, high = linear.copy(), list(lbg), list(ubg)
        if i == len(schedule) - 1:
            required = RobustnessFunction(problem, smoothing).epsilon_over + margin
            g.append(rob)
            low.append([required])
            high.append([np.inf])
        nlps.append(({"x": x, "f": -rob, "g": ca.vertcat(*g)}, np.concatenate(low),
                     np.concatenate(high)))  # fmt: skip
    built = {}

    def solve(stage, guess, iterations):  # IPOPT's options are fixed per nlpsol: one per limit
        if (stage, iterations) not in built:
            settings = {
                "ipopt.hessian_approximation": "limited-memory",
                "ipopt.tol": options.tolerance,
                "ipopt.max_iter": iterations,
                "ipopt.print_level": 0,
                "ipopt.sb": "yes",
                "ipopt.linear_solver": "mumps",
                "print_time": False,
            }
            built[stage, iterations] = ca.nlpsol(f"fbl{stage}_{iterations}", "ipopt",
                                                 nlps[stage][0], settings)  # fmt: skip
        _, low, high = nlps[stage]
        solution = built[stage, iterations](x0=guess, lbx=lbx, ubx=ubx, lbg=low, ubg=high)
        return np.array(solution["x"]).ravel(), -float(solution["f"])

    def figures(plan):  # (rank key, exact, continuous lower bound), ranked as our planner does
        exact = problem.exact_robustness(plan)
        continuous = continuous_lower_bound(
            mission.spec,
            mission.drone_names,
            mission.regions,
            tm,
            problem.waypoints(plan),
            problem.start_velocities,
            problem.sample_period,
            options.continuous_density,
        ).lower_bound
        if options.selection == "sampled":
            return (exact > margin, continuous > margin, exact), exact, continuous
        return (min(exact, continuous),), exact, continuous

    single = len(starts) == 1
    screen = options.screening_iterations + (options.finalist_iterations if single else 0)
    screened, best = [], ((-np.inf,), -np.inf, -np.inf)
    for start in starts:
        guess, smooth = start.waypoints.reshape(-1), -np.inf
        for stage in range(len(schedule) - 1):
            guess, smooth = solve(stage, guess, screen)
            best = max(best, figures(guess))
        screened.append((smooth, guess))
    screened.sort(key=lambda run: run[0], reverse=True)
    last = len(schedule) - 1
    for _, guess in screened[: options.finalists] if last else screened:
        if last and not single and options.finalist_iterations > 0:
            guess, _ = solve(last - 1, guess, options.finalist_iterations)
            best = max(best, figures(guess))
        guess, _ = solve(last, guess, options.max_iterations)
        best = max(best, figures(guess))
    return best[1], best[2]


def _nodes(phi):
    """Every node of the formula ``phi``."""
    yield phi
    for child in phi.children():
        yield from _nodes(child)


def case_mission(case: str):
    """The mission of a case: ``MAP:UAVS`` or ``FILE[@DT]`` (DT: sample period, s)."""
    if ":" in case and case.split(":")[0] in MISSIONS:
        map_name, count = case.split(":")
        return MISSIONS[map_name](int(count))
    path, _, period = case.partition("@")
    mission = load_mission(path)
    if period:
        if not whole_periods(mission.planner.segment_duration, float(period)):
            print(
                f"error: {case}: segment_duration {mission.planner.segment_duration:g} s is "
                f"not a whole number of {period} s sample periods",
                file=sys.stderr,
            )
            raise SystemExit(2)
        planner = dataclasses.replace(mission.planner, sample_period=float(period))
        mission = dataclasses.replace(mission, planner=planner)
    return mission


def whole_periods(segment_duration: float, period: float) -> bool:
    """``segment_duration`` (s) is a whole number of sample periods ``period`` (s), as a
    mission file requires."""
    count = segment_duration / period
    return abs(count - round(count)) <= 1e-9 * count


def one_second_variants() -> list[str]:
    """``FILE@1`` for every stlpy translation not sampled at 1 s whose segments allow it."""
    variants = []
    for path in STLPY:
        planner = load_mission(str(path)).planner
        if planner.sample_period != 1.0 and whole_periods(planner.segment_duration, 1.0):
            variants.append(f"{path}@1")
    return variants


def case_name(case: str) -> str:
    """A short label: ``map0:2`` or the mission file's stem (``@DT`` kept)."""
    if ":" in case and case.split(":")[0] in MISSIONS:
        return case
    path, at, period = case.partition("@")
    return Path(path).stem.removeprefix("stlpy-") + at + period


#: Built-in mission files that are generated cases (``case_name`` shows both).
ALIASES = {"map0:2": "fbl-reach-avoid", "map1:4": "fbl-multi-mission"}

#: One-sided offset (s) at a waypoint for the jerk step.
STEP_OFFSET = 1e-9


def with_spline(mission, spline: str, snap: float | None):
    """``mission`` planned with the family ``spline`` and the snap limit ``snap`` (m/s^4)."""
    planner = dataclasses.replace(mission.planner, spline=spline)
    limits = dataclasses.replace(mission.limits, snap=snap)
    return dataclasses.replace(mission, planner=planner, limits=limits)


def jerk_step_and_snap(mission, result) -> tuple[float, float]:
    """Largest |jerk(t+) - jerk(t-)| at a waypoint (m/s^3) and largest |snap| in a segment
    of the plan ``result`` of ``mission``."""
    steps = []
    for trajectory in result.trajectories.values():
        breaks = np.asarray(trajectory.get_segment_times())[1:-1]
        jerk = trajectory.derivative(3)
        after = jerk.vector_values(breaks + STEP_OFFSET)
        before = jerk.vector_values(breaks - STEP_OFFSET)
        steps.append(np.max(np.abs(after - before)) if breaks.size else 0.0)
    problem = build_problem(mission)
    rates = signal_rates(problem.trajectory_map, result.waypoints, result.start_velocities)
    return float(max(steps)), rates.snap


def fly(mission, wind: float) -> str:
    """Flies ``mission`` as ``run`` does; the clamp, attitude, V and verdict columns."""
    from drake_codesign.pipeline import RunOptions, mission_certificate, run_codesign

    name, certificate = mission_certificate(mission, wind)
    flown = run_codesign(mission, certificate, name, RunOptions(wind=wind))
    clamps = sum(d.mixer_clamps for d in flown.drones.values())
    attitude = max(d.attitude_error for d in flown.drones.values())
    ratio = max(d.max_V_ratio for d in flown.drones.values())
    verdict = "PASS" if flown.chain_holds else "FAIL"
    return (
        f"{clamps:>8d}{attitude:>8.4f}/{certificate.delta_attitude:<6.3f}{ratio:>8.3f}"
        f"{verdict:>6}  {name}"
    )


def spline_rows(args, options: PlannerOptions) -> None:
    """The ``--splines`` table (see the module docstring)."""
    families = [("min-jerk", None), ("min-snap", DEFAULT_MIN_SNAP_SNAP)]
    families += [("min-snap", s) for s in args.snap_limits if s != DEFAULT_MIN_SNAP_SNAP]
    print(f"planner options: {options}")
    print(
        "rho: exact sampled robustness (m); cont: certified continuous-time lower bound (m); "
        "jerk step: max |j(t+) - j(t-)| at a waypoint (m/s^3); snap: max |snap| inside a "
        f"segment (m/s^4); medians of {args.repeats} runs, ratio: time / min-jerk's"
    )
    header = (
        f"{'case':<28}{'spline':<10}{'snap<=':>7}{'plan s':>9}{'ratio':>7}{'rho':>9}"
        f"{'cont':>9}{'jerk step':>10}{'snap':>8}"
    )
    if args.fly:
        header += f"{'clamps':>8}{'att/bound':>14}{'V/eta':>8}{'chain':>6}  certificate"
    print(header)
    for case in args.cases:
        base = case_mission(case)
        label = case_name(case) + (f" ({ALIASES[case]})" if case in ALIASES else "")
        reference_s = None
        for spline, snap in families:
            mission = with_spline(base, spline, snap)
            times, result = [], None
            for _ in range(args.repeats):
                started = time.perf_counter()
                result = plan(mission, 0.0, options, progress=lambda line: None)
                times.append(time.perf_counter() - started)
            seconds = statistics.median(times)
            reference_s = seconds if reference_s is None else reference_s
            step, snap_seen = jerk_step_and_snap(mission, result)
            limit = "-" if snap is None else f"{snap:g}"
            line = (
                f"{label:<28}{spline:<10}{limit:>7}{seconds:>9.2f}{seconds / reference_s:>7.2f}"
                f"{result.robustness:>9.4f}{result.robustness_continuous:>9.4f}"
                f"{step:>10.3f}{snap_seen:>8.1f}"
            )
            if case in args.fly:
                line += fly(mission, args.wind)
            print(line, flush=True)


def parallel_rows(args, options: PlannerOptions) -> None:
    """The ``--parallel`` table (see the module docstring)."""
    from drake_codesign.cluster import dask_client, quiet_dask_logs
    from drake_codesign.planning.parallel import warm_up

    quiet_dask_logs()
    print(f"planner options: {options}")
    print(
        "rho: exact sampled robustness (m); cont: certified continuous-time lower bound (m); "
        f"medians of {args.repeats} runs; ratio: dask / serial time; same: identical waypoints"
    )
    started = time.perf_counter()
    with dask_client(None, args.workers) as client:
        client.run(warm_up)
        print(
            f"LocalCluster of {args.workers} workers started and warm in "
            f"{time.perf_counter() - started:.1f} s (paid by every `plan --workers` call)"
        )
        print(
            f"{'case':<12}{'starts':>7}{'screened':>9}{'serial s':>10}{'rho':>9}{'cont':>9}"
            f"{'dask s':>9}{'rho':>9}{'cont':>9}{'ratio':>7}{'same':>6}"
        )
        for case in args.cases:
            for n in args.starts:
                mission = case_mission(case)
                mission = dataclasses.replace(
                    mission, planner=dataclasses.replace(mission.planner, starts=n)
                )
                measured = {"serial": [], "dask": []}
                plans = {}
                for _ in range(args.repeats):  # interleaved
                    for key, given in (("serial", None), ("dask", client)):
                        began = time.perf_counter()
                        result = plan(mission, 0.0, options, lambda line: None, client=given)
                        measured[key].append(time.perf_counter() - began)
                        plans[key] = result
                serial_s = statistics.median(measured["serial"])
                dask_s = statistics.median(measured["dask"])
                a, b = plans["serial"], plans["dask"]
                same = np.array_equal(a.waypoints, b.waypoints)
                print(
                    f"{case_name(case):<12}{n:>7d}{len(a.starts):>9d}{serial_s:>10.2f}"
                    f"{a.robustness:>9.4f}{a.robustness_continuous:>9.4f}{dask_s:>9.2f}"
                    f"{b.robustness:>9.4f}{b.robustness_continuous:>9.4f}"
                    f"{dask_s / serial_s:>7.2f}{'yes' if same else 'NO':>6}",
                    flush=True,
                )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument(
        "--cases",
        nargs="*",
        default=["map0:2", "map0:4"],
        help="MAP:UAVS (MAP in map0 map1) or FILE[@DT]",
    )
    parser.add_argument("--set", choices=["stlpy"], help="add a benchmark set (both periods)")
    parser.add_argument(
        "--selection",
        choices=["certified", "sampled"],
        default="certified",
        help="ranking of plans (sampled: as `plan`; certified: as `run`)",
    )
    parser.add_argument("--repeats", type=int, default=5, help="runs per case (median reported)")
    parser.add_argument("--no-baseline", action="store_true", help="time our planner only")
    parser.add_argument(
        "--single-only",
        action="store_true",
        help="only the single-start baseline (the multi-start one costs as much again)",
    )
    parser.add_argument(
        "--splines", action="store_true", help="compare the spline families (no baseline)"
    )
    parser.add_argument(
        "--snap-limits", nargs="*", type=float, default=[], help="more min-snap rows, m/s^4"
    )
    parser.add_argument("--fly", nargs="*", default=[], help="cases to fly (with --splines)")
    parser.add_argument("--wind", type=float, default=0.0, help="wind of --fly, m/s^2")
    parser.add_argument(
        "--parallel", action="store_true", help="serial vs Dask screening of the starts"
    )
    parser.add_argument(
        "--starts", nargs="*", type=int, default=[4, 8, 16], help="random starts (--parallel)"
    )
    parser.add_argument("--workers", type=int, default=2, help="Dask workers (--parallel)")
    args = parser.parse_args()
    options = PlannerOptions(selection=args.selection)
    if args.splines:
        spline_rows(args, options)
        return
    if args.parallel:
        parallel_rows(args, options)
        return

    cases = list(args.cases)
    if args.set == "stlpy":
        cases += one_second_variants() + [str(path) for path in STLPY]
    header = (
        f"{'case':<20}{'ours s':>9}{'rho':>9}{'cont':>9}"
        f"{'base s':>9}{'rho':>9}{'cont':>9}{'speedup':>9}"
        f"{'1-start s':>10}{'rho':>9}{'cont':>9}{'ours/1':>8}{'ours cpu':>10}{'cpu/1':>8}"
    )
    print(f"planner options: {options}")
    print("rho: exact sampled robustness (m); cont: certified continuous-time lower bound (m)")
    print("base: CasADi+IPOPT from the same starts; 1-start: from the first start only")
    print("ours cpu: CPU time of this process (s, median); cpu/1: ours / 1-start in CPU time")
    print(header)
    for case in cases:
        mission = case_mission(case)
        problem = build_problem(mission)
        starts = initial_starts(problem, options)
        too_big = any(isinstance(n, Until) for n in _nodes(mission.spec)) and (
            problem.trajectory_map.n_samples > BASELINE_UNTIL_SAMPLES
        )
        runs = {"ours": functools.partial(_ours, mission, options)}
        if not (args.no_baseline or too_big):
            if not args.single_only:
                runs["base"] = functools.partial(_baseline, problem, starts, options, 0.0)
            runs["single"] = functools.partial(_baseline, problem, starts[:1], options, 0.0)
        # interleaved, so that the load of the machine weighs on every column alike
        measured = {key: ([], [], [], []) for key in runs}
        for _ in range(args.repeats):
            for key, run in runs.items():
                started, cpu_started = time.perf_counter(), time.process_time()
                rho, cont = run()
                measured[key][0].append(time.perf_counter() - started)
                measured[key][1].append(rho)
                measured[key][2].append(cont)
                measured[key][3].append(time.process_time() - cpu_started)
        medians = {key: [statistics.median(v) for v in values] for key, values in measured.items()}
        ours_s, rho, cont, ours_cpu = medians["ours"]
        line = f"{case_name(case):<20}{ours_s:>9.3f}{rho:>9.4f}{cont:>9.4f}"
        if too_big and not args.no_baseline:
            samples = problem.trajectory_map.n_samples
            line += f"   (baseline skipped: until over {samples} samples)"
        if "base" in medians:
            base_s, base_rho, base_cont, _ = medians["base"]
            line += f"{base_s:>9.3f}{base_rho:>9.4f}{base_cont:>9.4f}{base_s / ours_s:>8.1f}x"
        elif "single" in medians:
            line += f"{'-':>9}{'-':>9}{'-':>9}{'-':>9}"
        if "single" in medians:
            single_s, single_rho, single_cont, single_cpu = medians["single"]
            line += (
                f"{single_s:>10.3f}{single_rho:>9.4f}{single_cont:>9.4f}{ours_s / single_s:>8.2f}"
                f"{ours_cpu:>10.3f}{ours_cpu / single_cpu:>8.2f}"
            )
        else:
            line += f"   (ours cpu {ours_cpu:.3f} s)"
        print(line, flush=True)


def _ours(mission, options):
    """Our planner on ``mission``; returns (exact, continuous) robustness, m."""
    result = plan(mission, 0.0, options, progress=lambda line: None)
    return result.robustness, result.robustness_continuous


if __name__ == "__main__":
    main()
