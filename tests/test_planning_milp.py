"""The MILP of the planner's problem: its encoding equals the exact robustness at fixed
plans (every operator), and its optimum bounds the planner's result and is attained."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from drake_codesign.mission import parse_mission
from drake_codesign.planning import PlannerOptions, plan
from drake_codesign.planning.milp import robustness_bound
from drake_codesign.planning.planner import initial_starts
from drake_codesign.planning.problem import build_problem

#: Two UAVs, every operator the encoder handles, sampled at 0.5 s.
EVERY_OPERATOR = """\
name: every-operator
drones:
  a: {start: [-1.0, -1.0, 1.0]}
  b: {start: [1.0, -1.0, 1.0]}
regions:
  goal:  {lower: [0.5, 0.5, 0.5], upper: [1.5, 1.5, 1.5]}
  other: {lower: [-1.5, 0.5, 0.5], upper: [-0.5, 1.5, 1.5]}
  wall:  {lower: [-0.25, -0.5, 0], upper: [0.25, 0.5, 2]}
  key:   {lower: [-1.5, -0.25, 0.5], upper: [-0.75, 0.25, 1.5]}
workspace: {lower: [-2, -2, 0.5], upper: [2, 2, 1.5]}
limits: {velocity: 1.0, acceleration: 1.0, jerk: 5.0}
planner: {segment_duration: 1.0, sample_period: 0.5, smoothing: 20, starts: 3}
horizon: 5.0
spec: >
  always[0,5] (not (a in wall) and not (b in wall) and dist(a, b) >= 0.3)
  and eventually[1,5] (a in goal or a in other)
  and (not (b in goal) until[0,5] (b in key or b.z >= 1.4))
  and ((a in key) -> eventually[0,2] (a.vx <= 0.5))
  and always[0,1] (dist(a, b) <= 3.5 or b.vy >= 0.1)
  and (b.y <= 0.5 until[1,4] b.y >= 0.2)
  and not (a.x >= -0.5 until[0,3] a.y >= 0.5)
"""


@pytest.fixture(scope="module")
def problem():
    return build_problem(parse_mission(EVERY_OPERATOR, source="every-operator"))


def test_the_encoding_is_the_exact_robustness_at_fixed_plans(problem):
    rng = np.random.default_rng(0)
    plans = [s.waypoints for s in initial_starts(problem, PlannerOptions())]
    lower, upper = problem.workspace_lower, problem.workspace_upper
    plans += [rng.uniform(lower, upper, size=problem.variable_shape) for _ in range(6)]
    values = []
    for i, waypoints in enumerate(plans):
        x = waypoints.ravel()
        fixed = robustness_bound(problem, time_limit=60, gap=0.0, x=x)
        assert fixed.optimal, fixed.message
        exact = problem.exact_robustness(x)
        assert fixed.upper_bound == pytest.approx(exact, abs=1e-6), i
        values.append(exact)
    assert len(set(np.round(values, 6))) > 6  # distinct plans, different values


@pytest.mark.slow  # ~50 s on a loaded machine (the planner and the MILP)
def test_the_optimum_bounds_the_planner_and_is_attained(problem):
    bound = robustness_bound(problem, time_limit=120)
    assert bound.optimal and bound.feasible, bound.message
    assert bound.best == pytest.approx(bound.upper_bound, abs=1e-3)  # attained by its plan
    mission = problem.mission
    planned = plan(mission, 0.0, PlannerOptions(selection="sampled"), lambda line: None)
    assert planned.robustness <= bound.upper_bound + 1e-5
    assert planned.robustness > 0


def test_a_spec_beyond_the_limits_gets_a_negative_bound():
    mission = parse_mission(EVERY_OPERATOR, source="every-operator")
    # from (-1, -1) to the far goal corner box in 1 s at 1 m/s per axis: impossible
    far = dataclasses.replace(
        mission,
        spec=parse_mission(
            EVERY_OPERATOR.replace(
                EVERY_OPERATOR[EVERY_OPERATOR.index("spec: >") :],
                "spec: eventually[0,1] (a in goal)\n",
            ),
            source="far",
        ).spec,
    )
    bound = robustness_bound(build_problem(far), time_limit=60)
    assert bound.optimal
    assert bound.upper_bound < 0
    assert bound.best <= bound.upper_bound + 1e-6


def test_milp_bound_script_prints_the_bound_beside_the_plan(tmp_path):
    import subprocess
    import sys
    from pathlib import Path

    script = Path(__file__).resolve().parents[1] / "analysis" / "milp_bound.py"
    path = tmp_path / "every.yaml"
    path.write_text(EVERY_OPERATOR.replace("spec: >", "spec: >\n  eventually[0,5] (a in goal) and"))
    completed = subprocess.run(
        [sys.executable, str(script), "--cases", f"{path}@1", "--time-limit", "60"],
        capture_output=True, text=True, timeout=300, check=True,
    )  # fmt: skip
    rows = [line.split() for line in completed.stdout.splitlines() if line.startswith("every@1")]
    assert len(rows) == 1
    _, samples, binaries, bound, milp_rho, optimal, _, plan_rho, _ = rows[0]
    assert int(samples) == 6 and int(binaries) > 0 and optimal == "yes"
    assert float(plan_rho) <= float(bound) + 1e-4 and float(milp_rho) <= float(bound) + 1e-4
