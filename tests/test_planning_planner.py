"""The Fly-by-Logic planner end to end, checked on the dense (continuous-time) trajectory."""

import dataclasses
import json

import numpy as np
import pytest

from drake_codesign.errors import InputError
from drake_codesign.mission import (
    fbl_multi_mission,
    fbl_reach_avoid,
    load_mission,
    mission_from_data,
)
from drake_codesign.planning import PlannerOptions, plan
from drake_codesign.planning.minjerk import sample_times
from drake_codesign.stl import robustness

DENSITY = 20  # dense samples per sample period for the independent checks


def dense_states(result, spacing):
    """States (n_drones, n, 9) sampled from the Drake trajectories every ``spacing`` s."""
    duration = result.segment_duration * (result.waypoints.shape[1] - 1)
    times = sample_times(duration, spacing)
    states = []
    for name in result.drone_names:
        trajectory = result.trajectories[name]
        states.append(
            np.concatenate([trajectory.derivative(k).vector_values(times).T for k in range(3)], 1)
        )
    return times, np.array(states)


def assert_flyable(result, mission):
    """Limits, workspace and the spec hold on the dense trajectory; figures are consistent."""
    T = result.segment_duration
    n_segments = result.waypoints.shape[1] - 1
    inside = np.concatenate(
        [j * T + T * np.linspace(1e-9, 1 - 1e-9, 401) for j in range(n_segments)]
    )
    limits = mission.limits
    for name in result.drone_names:
        trajectory = result.trajectories[name]
        for k, bound in ((1, limits.velocity), (2, limits.acceleration), (3, limits.jerk)):
            peak = np.max(np.abs(trajectory.derivative(k).vector_values(inside)))
            assert peak <= bound * (1 + 1e-9), f"{name}: |d^{k}p| = {peak} > {bound}"
    assert np.all(result.waypoints >= mission.workspace.lower - 1e-9)
    assert np.all(result.waypoints <= mission.workspace.upper + 1e-9)
    # the sampled states are the Drake trajectories at the sample times
    _, sampled = dense_states(result, result.sample_period)
    np.testing.assert_allclose(sampled, result.states, atol=1e-9)
    exact = robustness(
        mission.spec, sampled, mission.drone_names, mission.regions, result.sample_period
    )
    assert exact == pytest.approx(result.robustness, abs=1e-9)
    assert result.smooth_robustness - result.robustness <= result.epsilon + 1e-12
    spacing = result.sample_period / DENSITY
    _, dense = dense_states(result, spacing)
    dense_value = robustness(mission.spec, dense, mission.drone_names, mission.regions, spacing)
    assert dense_value >= result.robustness_continuous - 1e-12
    assert dense_value > 0.0
    assert result.robustness_continuous > 0.0


@pytest.mark.parametrize("n_drones", [1, 2])
def test_fbl_reach_avoid_plans_with_positive_robustness(n_drones):
    mission = fbl_reach_avoid(n_drones)
    result = plan(mission)
    assert result.robustness > 0.0
    assert_flyable(result, mission)
    assert result.start in {s.name for s in result.starts}
    assert result.solver == "snopt"
    assert result.iterations > 0 and result.solve_time_s > 0
    fields = result.report_fields()
    json.dumps(fields, allow_nan=False)
    assert fields["planned_robustness"] == result.robustness
    trace = result.to_trace()
    assert trace.states.shape == result.states.shape
    assert trace.drone_names == mission.drone_names


def test_margin_is_met_with_a_margin_constraint():
    mission = fbl_reach_avoid(1)
    result = plan(mission, margin=0.1)
    assert result.margin == 0.1
    assert result.margin_met and result.robustness > 0.1
    assert_flyable(result, mission)


def test_ipopt_is_a_working_alternative():
    mission = fbl_reach_avoid(1)
    result = plan(mission, options=PlannerOptions(solver="ipopt", max_iterations=200))
    assert result.solver == "ipopt"
    assert result.robustness > 0.0


def either_or_mission():
    """stlpy's EitherOr in miniature: visit region a or b, then the goal; avoid the wall."""
    return mission_from_data(
        {
            "name": "either-or",
            "drones": {"uav1": {"start": [0.0, 0.0, 1.0]}},
            "regions": {
                "a": {"lower": [1.5, -2.5, 0.5], "upper": [2.5, -1.5, 1.5]},
                "b": {"lower": [1.5, 1.5, 0.5], "upper": [2.5, 2.5, 1.5]},
                "goal": {"lower": [3.5, -0.5, 0.5], "upper": [4.5, 0.5, 1.5]},
                "wall": {"lower": [1.0, -1.0, 0.0], "upper": [3.0, 1.0, 2.0]},
            },
            "workspace": {"lower": [-1, -3, 0.5], "upper": [5, 3, 1.5]},
            "limits": {"velocity": 1.0, "acceleration": 1.0, "jerk": 5.0},
            "horizon": 10.0,
            "spec": "(eventually[0,5] always[0,1] uav1 in a"
            " or eventually[0,5] always[0,1] uav1 in b)"
            " and eventually[7,9] always[0,1] uav1 in goal and always[0,10] not uav1 in wall",
        },
        "either-or",
    )


def test_either_or_mission_gets_one_start_per_branch_and_positive_robustness():
    mission = either_or_mission()
    result = plan(mission)
    names = [s.name for s in result.starts]
    assert names[:2] == ["tour 0", "tour 1"]
    assert result.robustness > 0.0
    assert_flyable(result, mission)


def test_unreachable_goal_gives_negative_robustness_not_an_exception():
    data = {
        "name": "too-far",
        "drones": {"uav1": {"start": [0.0, 0.0, 1.0]}},
        "regions": {"goal": {"lower": [9.0, 0, 0.5], "upper": [10.0, 1, 1.5]}},
        "workspace": {"lower": [-1, -1, 0], "upper": [11, 2, 2]},
        "limits": {"velocity": 0.75, "acceleration": 1.0, "jerk": 5.0},
        "spec": "eventually[0,6] uav1 in goal",
    }
    result = plan(mission_from_data(data, "too-far"), margin=0.0)
    # at 0.75 m/s the UAV covers at most 0.75 * 6 = 4.5 m of the 9 m
    assert result.robustness < -4.0
    assert not result.margin_met


def test_bad_inputs_raise_input_error():
    mission = fbl_reach_avoid(1)
    outside = dataclasses.replace(
        mission, drones=(dataclasses.replace(mission.drones[0], start=np.array([0, 0, 3.0])),)
    )
    with pytest.raises(InputError, match="drones.uav1.start: .*outside the workspace"):
        plan(outside)
    fast = dataclasses.replace(
        mission, drones=(dataclasses.replace(mission.drones[0], velocity=np.array([1.0, 0, 0])),)
    )
    with pytest.raises(InputError, match="exceeds the velocity limit"):
        plan(fast)
    short = dataclasses.replace(mission, horizon=4.0)
    with pytest.raises(InputError, match="horizon: the spec looks 6 s ahead"):
        plan(short)
    with pytest.raises(InputError, match="margin"):
        plan(mission, margin=-0.1)


def test_a_start_too_fast_to_stop_inside_the_workspace_is_bad_input():
    mission = fbl_reach_avoid(1)
    drone = dataclasses.replace(
        mission.drones[0], start=np.array([1.95, 0.0, 1.75]), velocity=np.array([0.75, 0, 0])
    )
    with pytest.raises(InputError, match="limits: no waypoints meet the kinematic limits"):
        plan(dataclasses.replace(mission, drones=(drone,)))


@pytest.mark.slow
@pytest.mark.parametrize("n_drones", [4, 8, 16])
def test_fbl_reach_avoid_many_uavs(n_drones):
    mission = fbl_reach_avoid(n_drones)
    result = plan(mission)
    assert result.robustness > 0.0
    assert_flyable(result, mission)


@pytest.mark.slow
@pytest.mark.parametrize("n_drones", [2, 3, 4])
def test_fbl_multi_mission(n_drones):
    mission = fbl_multi_mission(n_drones)
    result = plan(mission)
    assert result.robustness > 0.0
    assert_flyable(result, mission)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["reach-avoid", "multi-mission"])
def test_paper_case_studies(name):
    mission = load_mission(name)
    result = plan(mission)
    assert result.robustness > 0.0
    assert_flyable(result, mission)


def test_snopt_takes_lbfgs_above_the_dense_hessian_size():
    """Above DENSE_HESSIAN_MAX_VARIABLES the L-BFGS option reaches SNOPT: the same 30-iteration
    stage from the same start (map0, 4 UAVs: 72 variables, where SNOPT's own default is dense)
    ends elsewhere than with the dense Hessian, and both end feasible."""
    from drake_codesign.planning.planner import (
        DENSE_HESSIAN_MAX_VARIABLES,
        LIMIT_TIGHTENING,
        _solver,
        initial_starts,
    )
    from drake_codesign.planning.problem import RobustnessFunction, build_problem
    from drake_codesign.planning.program import WaypointProgram

    mission = fbl_reach_avoid(4)
    problem = build_problem(mission)
    x0 = np.asarray(initial_starts(problem, PlannerOptions())[0].waypoints, dtype=float).ravel()
    assert x0.size == 72 > DENSE_HESSIAN_MAX_VARIABLES
    function = RobustnessFunction(problem, float(mission.planner.smoothing))
    program = WaypointProgram(problem, LIMIT_TIGHTENING)
    ends = []
    for variables in (x0.size, DENSE_HESSIAN_MAX_VARIABLES):
        solver, options = _solver("snopt", PlannerOptions(), 30, variables)
        assert ("Hessian limited memory" in options.options["SNOPT"]) == (
            variables > DENSE_HESSIAN_MAX_VARIABLES
        )
        _, x = program.solve(solver, options, function, x0, None)
        assert problem.is_feasible(x)
        ends.append(x)
    assert not np.array_equal(ends[0], ends[1])
