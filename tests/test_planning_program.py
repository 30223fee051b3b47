"""The reused MathematicalProgram: the same solutions as a program rebuilt per solve."""

import numpy as np
import pytest

from drake_codesign.mission import fbl_reach_avoid
from drake_codesign.planning import PlannerOptions, plan, planner
from drake_codesign.planning.planner import LIMIT_TIGHTENING, initial_starts, solve_stage
from drake_codesign.planning.problem import RobustnessFunction, build_problem
from drake_codesign.planning.program import WaypointProgram


def test_one_program_reused_across_stages_and_starts_solves_as_a_rebuilt_one():
    problem = build_problem(fbl_reach_avoid(2))
    options = PlannerOptions()
    starts = initial_starts(problem, options)[:2]
    functions = [RobustnessFunction(problem, c) for c in (50.0, 200.0)]
    program = WaypointProgram(problem, LIMIT_TIGHTENING)
    # unconstrained, constrained, unconstrained again: the objective and the margin
    # both follow the stage; each solve is compared with a freshly built program
    stages = [(functions[0], None), (functions[1], functions[1].epsilon_over), (functions[1], None)]
    for start in starts:
        x = start.waypoints.ravel()
        for function, required in stages:
            reused = solve_stage(problem, function, x, required, options, 100, program)
            rebuilt = solve_stage(problem, function, x, required, options, 100)
            assert reused is not None and rebuilt is not None
            np.testing.assert_allclose(reused.x, rebuilt.x, atol=1e-9)
            assert reused.robustness == pytest.approx(rebuilt.robustness, abs=1e-9)
            assert reused.status == rebuilt.status
            if required is not None:
                assert reused.smooth >= required - 1e-6
            x = reused.x
    assert program.builds == 2  # one without, one with the margin constraint


def test_the_margin_on_demand_plans_as_well_as_the_margin_always_on():
    mission = fbl_reach_avoid(2)
    on_demand = plan(mission, 0.05, PlannerOptions(margin_on_demand=True))
    always = plan(mission, 0.05, PlannerOptions(margin_on_demand=False))
    assert on_demand.margin_met and always.margin_met
    assert on_demand.robustness >= always.robustness - 1e-3
    assert on_demand.robustness_continuous >= always.robustness_continuous - 1e-3


def test_a_stage_that_misses_the_margin_is_solved_again_with_the_constraint(monkeypatch):
    # a margin above the best robustness (0.25 m on map0): every last stage misses it
    mission = fbl_reach_avoid(1)
    calls = []
    original = planner.solve_stage

    def recording(problem, function, x0, required, *args, **kwargs):
        stage = original(problem, function, x0, required, *args, **kwargs)
        calls.append((required, None if stage is None else stage.smooth))
        return stage

    monkeypatch.setattr(planner, "solve_stage", recording)
    result = plan(mission, 0.3, PlannerOptions(margin_on_demand=True, max_smoothing_factor=4.0))
    assert not result.margin_met
    # the finalist's last stage: first without the constraint, missing it; then with it
    constrained = [i for i, (required, _) in enumerate(calls) if required is not None]
    assert constrained, calls
    first = constrained[0]
    assert calls[first - 1][0] is None and calls[first - 1][1] < calls[first][0]


def test_a_stage_whose_exact_figures_exceed_the_margin_is_not_solved_again(monkeypatch):
    # map0 with 2 UAVs at a margin of 0.05 m: the last stage's smooth robustness is
    # below epsilon_over + margin, but its sampled robustness and its continuous bound
    # (0.07 m) both exceed the margin: the constrained second solve is skipped
    mission, margin = fbl_reach_avoid(2), 0.05
    calls = []
    original = planner.solve_stage

    def recording(problem, function, x0, required, *args, **kwargs):
        stage = original(problem, function, x0, required, *args, **kwargs)
        calls.append((function.epsilon_over, required, stage))
        return stage

    monkeypatch.setattr(planner, "solve_stage", recording)
    result = plan(mission, margin, PlannerOptions(margin_on_demand=True))
    assert result.margin_met
    finals = [stage for _, required, stage in calls if required is None and stage is not None]
    missed = [s for s in finals if s.smooth < s.epsilon + margin and s.score > margin]
    assert missed, "no stage exercised the skip"
    assert all(required is None for _, required, _ in calls)
