"""Smooth robustness: error bounds against the exact robustness, gradient, stability."""

from __future__ import annotations

import numpy as np
import pytest
from test_stl_exact import (
    DRONES,
    REGIONS,
    full_random_states,
    random_formula,
    random_mixed_formula,
    random_states,
)

from drake_codesign import stl
from drake_codesign.errors import InputError
from drake_codesign.mission import fbl_multi_mission, fbl_reach_avoid
from drake_codesign.stl.smooth_atoms import soft_extreme


@pytest.mark.parametrize("smoothing", [2.0, 10.0, 50.0])
def test_smooth_minus_exact_stays_within_the_one_sided_bounds(smoothing):
    rng = np.random.default_rng(int(smoothing))
    for trial in range(150):
        phi = random_mixed_formula(rng, depth=4) if trial % 2 else random_formula(rng, 4, 3, 4)
        n = int(stl.horizon(phi)) + int(rng.integers(1, 12))
        states = full_random_states(rng, n) if trial % 2 else random_states(rng, n)
        smooth = stl.SmoothRobustness(phi, DRONES, REGIONS, n, 1.0, smoothing)
        exact = stl.robustness(phi, states, DRONES, REGIONS, 1.0)
        value = smooth.value(states)
        assert value - exact <= smooth.epsilon_over + 1e-12, phi
        assert exact - value <= smooth.epsilon_under + 1e-12, phi
        assert smooth.epsilon == max(smooth.epsilon_over, smooth.epsilon_under)


def test_bounds_are_reached_by_ties():
    # eventually over 5 equal samples: softmax = max + log(5)/C exactly
    phi = stl.Compare("uav1", "x", ">=", 0.0).eventually(0, 4)
    smooth = stl.SmoothRobustness(phi, DRONES, REGIONS, 5, 1.0, 10.0)
    states = np.zeros((2, 5, 9))
    assert smooth.value(states) == pytest.approx(np.log(5) / 10.0)
    assert smooth.epsilon_over == pytest.approx(np.log(5) / 10.0)
    assert smooth.epsilon_under == 0.0


def test_large_smoothing_converges_to_the_exact_robustness():
    rng = np.random.default_rng(3)
    x, y = stl.Compare("uav1", "x", ">=", 0.0), stl.Compare("uav2", "y", "<=", 0.5)
    phi = (
        stl.In("uav1", "goal").always(0, 3)
        | stl.Distance("uav1", "uav2", ">=", 0.5).eventually(1, 4)
    ) & x.until(y, 0, 2)
    n = 12
    states = full_random_states(rng, n)
    exact = stl.robustness(phi, states, DRONES, REGIONS, 1.0)
    gaps = [
        abs(stl.SmoothRobustness(phi, DRONES, REGIONS, n, 1.0, c).value(states) - exact)
        for c in (1.0, 1e2, 1e4, 1e6)
    ]
    assert gaps[0] > 1e-3
    assert gaps[3] < 1e-5 and gaps == sorted(gaps, reverse=True)


def test_gradient_matches_central_differences():
    rng = np.random.default_rng(5)
    for _ in range(25):
        phi = random_mixed_formula(rng, depth=4)
        n = int(stl.horizon(phi)) + int(rng.integers(1, 6))
        states = full_random_states(rng, n)
        smooth = stl.SmoothRobustness(phi, DRONES, REGIONS, n, 1.0, 3.0)
        value, gradient = smooth.value_and_gradient(states)
        assert value == smooth.value(states)
        assert gradient.shape == states.shape
        step = 1e-6
        for flat in rng.choice(states.size, size=12, replace=False):
            index = np.unravel_index(flat, states.shape)
            up, down = states.copy(), states.copy()
            up[index] += step
            down[index] -= step
            numeric = (smooth.value(up) - smooth.value(down)) / (2 * step)
            assert gradient[index] == pytest.approx(numeric, abs=1e-6), (phi, index)


def test_gradient_of_the_multi_mission_spec_matches_differences_on_its_largest_entries():
    mission = fbl_multi_mission(4)
    n = round(mission.horizon / mission.planner.sample_period) + 1
    rng = np.random.default_rng(0)
    states = rng.normal(scale=2.0, size=(4, n, 9))
    smooth = stl.SmoothRobustness(
        mission.spec,
        mission.drone_names,
        mission.regions,
        n,
        mission.planner.sample_period,
        mission.planner.smoothing,
    )
    _, gradient = smooth.value_and_gradient(states)
    for flat in np.argsort(-np.abs(gradient).ravel())[:10]:
        index = np.unravel_index(flat, states.shape)
        up, down = states.copy(), states.copy()
        up[index] += 1e-6
        down[index] -= 1e-6
        numeric = (smooth.value(up) - smooth.value(down)) / 2e-6
        assert gradient[index] == pytest.approx(numeric, rel=1e-5, abs=1e-8)


def test_soft_extreme_is_stable_for_huge_terms():
    terms = np.array([[1e6, 1e6 - 1.0, -1e300]])
    values, weights = soft_extreme(terms.copy(), 50.0, +1.0)
    assert np.isfinite(values).all() and values[0] == pytest.approx(1e6)
    np.testing.assert_allclose(weights.sum(axis=-1), 1.0)
    values, _ = soft_extreme(-terms.copy(), 50.0, -1.0)
    assert values[0] == pytest.approx(-1e6)


def test_states_of_the_wrong_shape_or_too_short_are_refused():
    phi = stl.In("uav1", "goal").always(0, 5)
    with pytest.raises(InputError, match="shorter than the spec's horizon"):
        stl.SmoothRobustness(phi, DRONES, REGIONS, 5, 1.0, 10.0)
    smooth = stl.SmoothRobustness(phi, DRONES, REGIONS, 6, 1.0, 10.0)
    with pytest.raises(ValueError, match="shape"):
        smooth.value(np.zeros((2, 7, 9)))


def test_a_long_trace_gives_the_value_and_gradient_of_its_horizon_prefix():
    rng = np.random.default_rng(8)
    for _ in range(20):
        phi = random_mixed_formula(rng, depth=4)
        short = int(stl.horizon(phi)) + 1
        states = full_random_states(rng, short + 30)
        long_value, long_gradient = stl.SmoothRobustness(
            phi, DRONES, REGIONS, short + 30, 1.0, 5.0
        ).value_and_gradient(states)
        short_value, short_gradient = stl.SmoothRobustness(
            phi, DRONES, REGIONS, short, 1.0, 5.0
        ).value_and_gradient(states[:, :short])
        assert long_value == pytest.approx(short_value, abs=1e-12)
        np.testing.assert_allclose(long_gradient[:, :short], short_gradient, atol=1e-12)
        assert not long_gradient[:, short:].any()


def test_nested_windows_of_several_operands_are_one_block_with_the_same_value_and_gradient():
    """``eventually always (d in goal)`` per drone, batched, is the soft min of each alone."""
    mission = fbl_reach_avoid(4)
    n, dt, c = 121, mission.planner.sample_period, 50.0
    reaches = [stl.parse(f"eventually[0,5] always[0,1] ({d} in goal)") for d in mission.drone_names]
    mixed = stl.parse("eventually[0,5] always[0,1] (uav1 in goal)")  # another kind in the mix
    operands = reaches + [stl.parse("always[0,2] eventually[1,3] (uav2 in unsafe)"), mixed]
    whole = stl.And(*operands)
    rng = np.random.default_rng(3)
    states = rng.normal(scale=1.5, size=(4, n, 9))

    def smooth(phi):
        return stl.SmoothRobustness(phi, mission.drone_names, mission.regions, n, dt, c)

    value, gradient = smooth(whole).value_and_gradient(states)
    parts = [smooth(phi).value_and_gradient(states) for phi in operands]
    values = np.array([v for v, _ in parts])
    expected, weights = soft_extreme(values.copy(), c, -1.0)
    assert value == pytest.approx(float(expected), abs=1e-12)
    np.testing.assert_allclose(
        gradient, sum(w * g for w, (_, g) in zip(weights, parts, strict=True)), atol=1e-12
    )
    assert smooth(whole).epsilon_under == pytest.approx(
        max(smooth(phi).epsilon_under for phi in operands) + np.log(len(operands)) / c
    )


def test_a_spec_of_positions_only_takes_the_positions_alone_with_the_same_floats():
    mission = fbl_reach_avoid(3)
    n = 121
    states = np.random.default_rng(4).uniform(-1.0, 5.0, size=(3, n, 9))
    smooth = stl.SmoothRobustness(mission.spec, mission.drone_names, mission.regions, n, 0.05, 50.0)
    value, gradient = smooth.value_and_gradient(states)
    positions = states[:, :, :3]
    value_p, gradient_p = smooth.value_and_gradient(positions)
    assert value_p == value == smooth.value(positions)
    assert gradient_p.shape == (3, n, 3)
    assert np.array_equal(gradient_p, gradient[:, :, :3]) and not gradient[:, :, 3:].any()
    speed = stl.SmoothRobustness(
        stl.Compare("uav1", "vx", "<=", 1.0).always(0, 1), DRONES, REGIONS, 4, 1.0, 10.0
    )
    with pytest.raises(ValueError, match=r"\(2, 4, 9\), got \(2, 4, 3\)"):
        speed.value(np.zeros((2, 4, 3)))
