"""The planning problem and its objective (planning.problem): gradients, AutoDiff, checks."""

import dataclasses

import numpy as np
import pytest
from pydrake.autodiffutils import ExtractGradient, ExtractValue, InitializeAutoDiff

from drake_codesign import stl
from drake_codesign.mission import fbl_reach_avoid
from drake_codesign.planning.problem import RobustnessFunction, build_problem


@pytest.fixture(scope="module")
def problem():
    return build_problem(fbl_reach_avoid(2))


def random_point(problem, seed):
    rng = np.random.default_rng(seed)
    hover = np.repeat(problem.start_positions[:, None, :], problem.variable_shape[1], axis=1)
    return (hover + rng.normal(scale=0.3, size=problem.variable_shape)).ravel()


def test_problem_shapes_cover_the_horizon(problem):
    assert problem.variable_shape == (2, 6, 3)
    assert problem.trajectory_map.sample_times[-1] == pytest.approx(6.0)
    assert problem.trajectory_map.n_samples == 121


def test_gradient_matches_central_differences(problem):
    function = RobustnessFunction(problem, 10.0)
    x = random_point(problem, 0)
    value, gradient = function.value_and_gradient(x)
    step = 1e-6
    for i in np.random.default_rng(1).choice(x.size, size=8, replace=False):
        e = np.zeros_like(x)
        e[i] = step
        numeric = (
            function.value_and_gradient(x + e)[0] - function.value_and_gradient(x - e)[0]
        ) / (2 * step)
        assert gradient[i] == pytest.approx(numeric, rel=1e-5, abs=1e-8)
    assert function.value_and_gradient(x)[0] == value


def test_autodiff_outputs_chain_the_analytic_gradient(problem):
    function = RobustnessFunction(problem, 10.0)
    x = random_point(problem, 2)
    value, gradient = function.value_and_gradient(x)
    seed = np.random.default_rng(3).normal(size=(x.size, 5))  # any derivative seed
    x_ad = InitializeAutoDiff(x, seed).ravel()
    cost = function.cost(x_ad)
    assert cost.value() == pytest.approx(-value)
    np.testing.assert_allclose(cost.derivatives(), -gradient @ seed, rtol=1e-12)
    constraint = function.constraint(x_ad)
    np.testing.assert_allclose(ExtractValue(constraint).ravel(), [value])
    np.testing.assert_allclose(ExtractGradient(constraint), [gradient @ seed], rtol=1e-12)
    assert function.cost(x) == pytest.approx(-value)  # float path


def test_autodiff_fast_path_for_the_solvers_identity_seed(problem):
    """Drake's solvers seed with the identity: the gradient is returned as it is; seeds
    that are not the identity on the checked entries take the chained product."""
    function = RobustnessFunction(problem, 10.0)
    x = random_point(problem, 4)
    value, gradient = function.value_and_gradient(x)
    n = x.size
    identity = function.cost(InitializeAutoDiff(x).ravel())
    assert identity.value() == -value
    np.testing.assert_array_equal(identity.derivatives(), -gradient)
    wider = np.hstack([np.eye(n), np.ones((n, 2))])  # more variables than the cost's
    reversed_order = np.eye(n)[::-1]
    for seed in (2.0 * np.eye(n), wider, reversed_order):
        chained = function.cost(InitializeAutoDiff(x, seed).ravel())
        np.testing.assert_allclose(chained.derivatives(), -gradient @ seed, rtol=1e-12)


def test_feasibility_check(problem):
    hover = np.repeat(problem.start_positions[:, None, :], 6, axis=1).ravel()
    assert problem.is_feasible(hover)
    jump = hover.copy()
    jump[0] += 1.0  # 1 m in the first second: beyond |dp| <= 0.33 m
    assert not problem.is_feasible(jump)
    outside = hover.copy()
    outside[2] = 2.5  # z above the workspace
    assert not problem.is_feasible(outside)
    assert not problem.is_feasible(np.full_like(hover, np.nan))


def _full_path(function, problem, x):
    """The objective through all nine sampled signals (what the positions-only path skips)."""
    smooth = problem.smooth_robustness(function.smoothing)
    value, state_gradient = smooth.value_and_gradient(problem.states(x))
    return value, problem.trajectory_map.waypoint_gradient(state_gradient).ravel()


def test_a_spec_of_positions_only_gives_the_full_paths_floats(problem):
    # map0 reads positions alone: velocities and accelerations are not sampled
    function = RobustnessFunction(problem, 50.0)
    assert function._positions_only
    for seed in range(3):
        x = random_point(problem, seed)
        value, gradient = function.value_and_gradient(x)
        expected_value, expected_gradient = _full_path(function, problem, x)
        assert value == expected_value
        np.testing.assert_array_equal(gradient, expected_gradient)


def test_a_spec_with_a_velocity_atom_samples_every_signal():
    mission = fbl_reach_avoid(2)
    spec = mission.spec & stl.Compare("uav1", "vx", "<=", 0.5).always(0, 6)
    problem = build_problem(dataclasses.replace(mission, spec=spec))
    function = RobustnessFunction(problem, 50.0)
    assert not function._positions_only
    x = random_point(problem, 4)
    value, gradient = function.value_and_gradient(x)
    expected_value, expected_gradient = _full_path(function, problem, x)
    assert value == expected_value
    np.testing.assert_array_equal(gradient, expected_gradient)
