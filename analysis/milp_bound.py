"""Global optimum of the planner's problem by MILP, beside the planner's local one.

For each case (a mission file, ``FILE@DT`` to plan it at sample period DT s) the table
gives the MILP's dual bound on the exact sampled robustness over the planner's
whole formulation (spline family, segment duration, kinematic limits, workspace,
sample period; :mod:`drake_codesign.planning.milp`), the exact robustness of the
best plan the MILP found (checked by the planner's evaluator and feasibility
check), and what ``plan --delta 0`` finds (``selection="sampled"``) with
``--starts`` random starts. A dual bound <= 0 means no plan of the formulation
satisfies the spec (numerically, up to HiGHS's tolerances); a MILP plan with a
positive robustness means a satisfying plan exists that the planner missed.

Example: ``python analysis/milp_bound.py --cases
analysis/stl_benchmarks/stlpy-multitarget.yaml@1 --time-limit 300``
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

from drake_codesign.mission import load_mission
from drake_codesign.planning import PlannerOptions, plan
from drake_codesign.planning.milp import robustness_bound
from drake_codesign.planning.problem import build_problem


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--cases", nargs="+", required=True, help="FILE[@DT]")
    parser.add_argument("--time-limit", type=float, default=300.0, help="HiGHS limit, s")
    parser.add_argument("--starts", type=int, default=None, help="planner.starts (default: file)")
    parser.add_argument("--no-plan", action="store_true", help="the MILP only")
    args = parser.parse_args()
    print(
        "bound: MILP dual bound on the exact sampled robustness (m); milp rho: its best plan, "
        "re-evaluated; plan rho: plan --delta 0"
    )
    print(
        f"{'case':<22}{'samples':>8}{'binaries':>9}{'bound':>9}{'milp rho':>10}{'optimal':>8}"
        f"{'milp s':>8}{'plan rho':>10}{'plan s':>8}"
    )
    for case in args.cases:
        path, _, period = case.partition("@")
        mission = load_mission(path)
        planner = mission.planner
        if period:
            planner = dataclasses.replace(planner, sample_period=float(period))
        if args.starts is not None:
            planner = dataclasses.replace(planner, starts=args.starts)
        mission = dataclasses.replace(mission, planner=planner)
        name = Path(path).stem.removeprefix("stlpy-") + (f"@{period}" if period else "")
        problem = build_problem(mission)
        bound = robustness_bound(problem, time_limit=args.time_limit)
        line = (
            f"{name:<22}{problem.trajectory_map.n_samples:>8d}{bound.binaries:>9d}"
            f"{bound.upper_bound:>9.4f}{bound.best:>10.4f}"
            f"{'yes' if bound.optimal else 'no':>8}{bound.seconds:>8.1f}"
        )
        if not bound.feasible and bound.x is not None:
            line += " (MILP plan infeasible!)"
        if not args.no_plan:
            started = time.perf_counter()
            result = plan(mission, 0.0, PlannerOptions(selection="sampled"), lambda line: None)
            line += f"{result.robustness:>10.4f}{time.perf_counter() - started:>8.1f}"
        print(line, flush=True)


if __name__ == "__main__":
    main()
