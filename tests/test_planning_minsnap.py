"""The min-snap spline family (planning.shapes): shape, maps, exact limits, mission field, plan."""

from __future__ import annotations

import json
from fractions import Fraction

import numpy as np
import pytest

from drake_codesign.cli.main import main
from drake_codesign.errors import InputError
from drake_codesign.mission import DEFAULT_MIN_SNAP_SNAP, parse_mission
from drake_codesign.planning import plan
from drake_codesign.planning.constraints import (
    displacement_bound,
    kinematic_constraints,
    max_violation,
)
from drake_codesign.planning.continuous import continuous_lower_bound, signal_rates
from drake_codesign.planning.minjerk import (
    build_trajectory_map,
    min_jerk_trajectory,
    sample_times,
    spline_trajectory,
    waypoint_velocities,
)
from drake_codesign.planning.shapes import MIN_JERK, MIN_SNAP, peak_magnitude, segment_shape
from drake_codesign.stl import parse, robustness

SHAPES = [MIN_JERK, MIN_SNAP]
PHASES = np.linspace(0.0, 1.0, 200_001)


def poly(shape, order):
    return np.polynomial.polynomial.Polynomial(shape.coefficients).deriv(order)


def random_plan(rng, n_drones, n_segments, scale=0.5):
    waypoints = np.cumsum(rng.normal(scale=scale, size=(n_drones, n_segments + 1, 3)), axis=1)
    return waypoints, rng.normal(scale=0.3, size=(n_drones, 3))


def test_min_snap_shape_meets_its_boundary_conditions():
    h = MIN_SNAP.coefficients
    assert MIN_SNAP.degree == 7
    for order in range(4):  # h, h', h'', h''' vanish at s = 0
        assert poly(MIN_SNAP, order)(0.0) == pytest.approx(0.0, abs=1e-12)
    assert np.polynomial.polynomial.polyval(1.0, h) == pytest.approx(1.0, abs=1e-12)
    for order in (2, 3, 6):  # a = j = 0 at the end; natural condition of a free end velocity
        assert poly(MIN_SNAP, order)(1.0) == pytest.approx(0.0, abs=1e-10)
    assert poly(MIN_SNAP, 1)(1.0) == pytest.approx(MIN_SNAP.end_velocity_gain, abs=1e-12)


def test_the_free_end_velocity_minimizes_the_snap_integral():
    """Among degree-7 segments with the same fixed conditions and any end velocity w, the
    shape's own w = h'(1) has the least integral of squared snap (natural condition)."""

    def segment(w):
        # conditions at 0: h = h' = h'' = h''' = 0; at 1: h = 1, h' = w, h'' = h''' = 0
        rows = []
        for order, s in [(0, 0), (1, 0), (2, 0), (3, 0), (0, 1), (1, 1), (2, 1), (3, 1)]:
            basis = np.eye(8)
            rows.append([np.polynomial.polynomial.Polynomial(b).deriv(order)(s) for b in basis])
        rhs = np.array([0, 0, 0, 0, 1, w, 0, 0], dtype=float)
        return np.linalg.solve(np.array(rows), rhs)

    def snap_cost(coefficients):
        snap = np.polynomial.polynomial.Polynomial(coefficients).deriv(4)
        return float((snap**2).integ()(1.0))

    gain = MIN_SNAP.end_velocity_gain
    np.testing.assert_allclose(segment(gain), MIN_SNAP.coefficients, atol=1e-10)
    best = snap_cost(segment(gain))
    for w in (gain - 0.1, gain - 1e-3, gain + 1e-3, gain + 0.1, 0.0, 3.0):
        assert snap_cost(segment(w)) > best


@pytest.mark.parametrize("shape", SHAPES, ids=lambda s: s.name)
def test_peak_factors_are_the_exact_suprema_and_velocity_is_monotone(shape):
    for order in (2, 3, 4):
        dense = float(np.max(np.abs(poly(shape, order)(PHASES))))
        assert shape.peak(order) >= dense * (1 - 1e-12)
        assert shape.peak(order) <= dense * (1 + 1e-9)
        assert shape.peak(order) == pytest.approx(peak_magnitude(shape.coefficients, order))
    assert np.all(poly(shape, 2)(PHASES) >= -1e-12)  # h'' >= 0: v monotone on a segment
    assert 0.0 < shape.end_velocity_gain < 2.0  # the velocity recursion is stable


def test_segment_shape_names():
    assert segment_shape("min-jerk") is MIN_JERK
    assert segment_shape("min-snap") is MIN_SNAP
    with pytest.raises(ValueError, match="min-jerk, min-snap"):
        segment_shape("min-crackle")


def one_sided(trajectory, order, times, side):
    """The ``order``-th derivative just before (side -1) or after (+1) ``times``."""
    return trajectory.derivative(order).vector_values(times + side * 1e-7)


def test_min_snap_is_continuous_through_jerk_at_the_waypoints():
    rng = np.random.default_rng(3)
    T, K = 0.8, 30
    waypoints, velocity = random_plan(rng, 1, K)
    snap = spline_trajectory(waypoints[0], velocity[0], T, MIN_SNAP)
    jerk = min_jerk_trajectory(waypoints[0], velocity[0], T)
    assert snap.getSegmentPolynomialDegree(0) == 7
    breaks = T * np.arange(1, K)
    scale = [np.max(np.abs(snap.derivative(k).vector_values(breaks))) + 1 for k in range(5)]
    for order in range(4):
        step = one_sided(snap, order, breaks, 1) - one_sided(snap, order, breaks, -1)
        # a smooth function moves by ~1e-7 * (next derivative) over the 2e-7 s gap
        assert np.max(np.abs(step)) <= 1e-5 * scale[order + 1], order
    np.testing.assert_allclose(snap.derivative(2).vector_values(breaks), 0.0, atol=1e-9)
    np.testing.assert_allclose(snap.derivative(3).vector_values(breaks), 0.0, atol=1e-9)
    # the test can fail: min-jerk's jerk jumps at the same waypoints
    step = one_sided(jerk, 3, breaks, 1) - one_sided(jerk, 3, breaks, -1)
    assert np.max(np.abs(step)) > 0.1


def test_the_linear_map_reproduces_the_polynomial():
    rng = np.random.default_rng(4)
    T, K = 0.7, 6
    times = np.concatenate([sample_times(K * T, 0.05), rng.uniform(0, K * T, 40)])
    trajectory_map = build_trajectory_map(K, T, times, MIN_SNAP)
    assert trajectory_map.shape is MIN_SNAP
    waypoints, velocity = random_plan(rng, 2, K)
    states = trajectory_map.sample_states(waypoints, velocity)
    for d in range(2):
        trajectory = spline_trajectory(waypoints[d], velocity[d], T, MIN_SNAP)
        for k in range(3):
            expected = trajectory.derivative(k).vector_values(times).T if k else None
            expected = trajectory.vector_values(times).T if k == 0 else expected
            np.testing.assert_allclose(states[d, :, 3 * k : 3 * k + 3], expected, atol=1e-10)
        np.testing.assert_allclose(
            trajectory.derivative(1).vector_values(T * np.arange(K + 1)).T,
            waypoint_velocities(waypoints[d], velocity[d], T, MIN_SNAP),
            atol=1e-10,
        )
        np.testing.assert_allclose(
            trajectory_map.waypoint_velocity @ np.vstack([waypoints[d], velocity[d]]),
            waypoint_velocities(waypoints[d], velocity[d], T, MIN_SNAP),
            atol=1e-12,
        )


@pytest.mark.parametrize("K", [20, 40])
def test_the_recursion_is_numerically_stable_for_many_segments(K):
    """The float maps agree with the exact rational recursion to 1e-12 (errors do not grow)."""
    rng = np.random.default_rng(K)
    T = Fraction(1)
    gain = Fraction(35, 18)
    p = [Fraction(int(x), 64) for x in rng.integers(-256, 256, K + 1)]
    v = [Fraction(int(rng.integers(-32, 32)), 64)]
    for j in range(K):
        dp = p[j + 1] - p[j] - T * v[j]
        v.append(v[j] + gain * dp / T)
    trajectory_map = build_trajectory_map(K, 1.0, sample_times(K, 0.05), MIN_SNAP)
    z = np.array([float(x) for x in p] + [float(v[0])])
    exact = np.array([float(x) for x in v])
    assert np.max(np.abs(trajectory_map.waypoint_velocity @ z - exact)) <= 1e-12 * max(
        1.0, np.max(np.abs(exact))
    )
    # positions at the waypoints are the waypoints (every 20th sample)
    np.testing.assert_allclose((trajectory_map.position @ z)[::20], z[:-1], atol=1e-11)
    # the columns' sizes stay bounded (|1 - 35/18| < 1): no growth with K
    assert np.max(np.abs(trajectory_map.waypoint_velocity)) <= 2 * MIN_SNAP.end_velocity_gain


def dense_extremes(shape, waypoints, velocity, T):
    """max |v|, |a|, |j|, |snap| over a dense grid inside every segment."""
    trajectory = spline_trajectory(waypoints, velocity, T, shape)
    K = waypoints.shape[0] - 1
    phases = np.clip(np.linspace(0.0, 1.0, 4001), 1e-12, 1 - 1e-12)
    times = np.concatenate([j * T + T * phases for j in range(K)])
    return [
        float(np.max(np.abs(trajectory.derivative(k).vector_values(times)))) for k in (1, 2, 3, 4)
    ]


def boundary_waypoints(rng, shape, K, T, vmax, d_max):
    """Waypoints whose every |dp_j| or |v_j| sits on a limit (the rows are tight)."""
    g = shape.end_velocity_gain
    p = np.zeros((K + 1, 3))
    v = rng.uniform(-vmax, vmax, 3)
    v0 = v.copy()
    for j in range(K):
        low = np.maximum(-d_max, (-vmax - v) * T / g)
        high = np.minimum(d_max, (vmax - v) * T / g)
        dp = np.where(rng.random(3) < 0.5, low, high)
        p[j + 1] = p[j] + T * v + dp
        v = v + g * dp / T
    return p, v0


@pytest.mark.parametrize(
    "shape, T, limits",
    [
        (MIN_SNAP, 1.0, (0.75, 1.0, 5.0, 40.0)),  # snap binds
        (MIN_SNAP, 1.0, (1.0, 2.0, 10.0, None)),  # acceleration binds
        (MIN_SNAP, 0.5, (1.0, 4.0, 5.0, 500.0)),  # jerk binds
        (MIN_JERK, 1.0, (1.0, 1.0, 5.0, 20.0)),  # the snap limit also applies to min-jerk
    ],
    ids=["snap", "acceleration", "jerk", "min-jerk-snap"],
)
def test_exact_limits_hold_on_dense_sampling_and_are_tight(shape, T, limits):
    vmax, amax, jmax, smax = limits
    rng = np.random.default_rng(11)
    K = 5
    trajectory_map = build_trajectory_map(K, T, sample_times(K * T, 0.05), shape)
    rows = kinematic_constraints(trajectory_map, vmax, amax, jmax, smax)
    d_max = displacement_bound(T, amax, jmax, smax, shape)
    worst = np.zeros(4)
    for _ in range(8):
        waypoints, velocity = boundary_waypoints(rng, shape, K, T, vmax, d_max)
        assert max_violation(rows, waypoints[None], velocity[None]) <= 1e-12
        seen = dense_extremes(shape, waypoints, velocity, T)
        bounds = (vmax, amax, jmax, np.inf if smax is None else smax)
        for k in range(4):
            assert seen[k] <= bounds[k] * (1 + 1e-9), k
        worst = np.maximum(worst, seen)
    # tight: the binding derivative reaches its limit (to the dense grid's resolution)
    peaks = [shape.peak_acceleration / T**2, shape.peak_jerk / T**3, shape.peak_snap / T**4]
    assert max(worst[1:] / (np.array(peaks) * d_max)) == pytest.approx(1.0, abs=1e-6)
    assert worst[0] == pytest.approx(vmax, rel=1e-6)


def test_a_violating_plan_is_caught_by_the_rows():
    T, K = 1.0, 4
    trajectory_map = build_trajectory_map(K, T, sample_times(K * T, 0.05), MIN_SNAP)
    rows = kinematic_constraints(trajectory_map, 10.0, 10.0, 100.0, 40.0)
    d_max = displacement_bound(T, 10.0, 100.0, 40.0, MIN_SNAP)
    assert d_max == pytest.approx(40.0 / 140.0)  # the snap limit binds
    waypoints = np.zeros((1, K + 1, 3))
    waypoints[0, 1, 0] = 1.01 * d_max  # dp_0 = 1.01 d_max from rest, then dp_j = 0
    cruise = MIN_SNAP.end_velocity_gain * waypoints[0, 1, 0] / T
    waypoints[0, 2:, 0] = waypoints[0, 1, 0] + cruise * T * np.arange(1, K)
    assert max_violation(rows, waypoints, np.zeros((1, 3))) == pytest.approx(0.01 * d_max)
    seen = dense_extremes(MIN_SNAP, waypoints[0], np.zeros(3), T)
    assert seen[3] > 40.0  # and the flown snap does exceed the limit
    with pytest.raises(ValueError, match="snap limit"):
        kinematic_constraints(trajectory_map, 1.0, 1.0, 5.0, -1.0)


def test_signal_rates_of_min_snap_are_the_exact_suprema():
    rng = np.random.default_rng(5)
    T, K = 0.8, 5
    trajectory_map = build_trajectory_map(K, T, sample_times(K * T, 0.1), MIN_SNAP)
    waypoints, velocity = random_plan(rng, 2, K)
    rates = signal_rates(trajectory_map, waypoints, velocity)
    seen = np.max([dense_extremes(MIN_SNAP, waypoints[d], velocity[d], T) for d in range(2)], 0)
    bounds = (rates.velocity, rates.acceleration, rates.jerk, rates.snap)
    for bound, observed in zip(bounds, seen, strict=True):
        assert observed <= bound * (1 + 1e-9)
        assert observed >= bound * (1 - 1e-4)


def test_the_continuous_bound_resamples_the_same_family():
    rng = np.random.default_rng(6)
    T, K, dt = 1.0, 3, 0.1
    trajectory_map = build_trajectory_map(K, T, sample_times(K * T, dt), MIN_SNAP)
    waypoints, velocity = random_plan(rng, 1, K)
    spec = parse("always[0,3] uav1.x <= 10")
    bound = continuous_lower_bound(spec, ["uav1"], {}, trajectory_map, waypoints, velocity, dt)
    dense = build_trajectory_map(K, T, sample_times(K * T, bound.grid_spacing), MIN_SNAP)
    states = dense.sample_states(waypoints, velocity)
    expected = robustness(spec, states, ["uav1"], {}, bound.grid_spacing)
    assert bound.dense_robustness == pytest.approx(expected, abs=1e-12)
    assert bound.lipschitz == signal_rates(trajectory_map, waypoints, velocity).velocity


MISSION = """\
name: snap-one
drones:
  uav1: {start: [0, 0, 1]}
regions:
  goal: {lower: [1.5, -0.25, 0.75], upper: [2.0, 0.25, 1.25]}
workspace: {lower: [-1, -1, 0.5], upper: [3, 1, 1.5]}
limits: {velocity: 1.0, acceleration: 1.0, jerk: 5.0%(snap)s}
planner: {segment_duration: 1.0, sample_period: 0.1, smoothing: 20%(spline)s}
spec: eventually[0,4] always[0,1] (uav1 in goal)
"""


def mission_text(spline="", snap=""):
    return MISSION % {"spline": spline, "snap": snap}


def test_the_mission_field_parses_with_its_default_snap():
    assert parse_mission(mission_text(), "m.yaml").planner.spline == "min-jerk"
    assert parse_mission(mission_text(), "m.yaml").limits.snap is None
    snap = parse_mission(mission_text(", spline: min-snap"), "m.yaml")
    assert snap.planner.spline == "min-snap"
    assert snap.limits.snap == DEFAULT_MIN_SNAP_SNAP
    given = parse_mission(mission_text(", spline: min-snap", ", snap: 25"), "m.yaml")
    assert given.limits.snap == 25.0
    jerk = parse_mission(mission_text("", ", snap: 25"), "m.yaml")
    assert (jerk.planner.spline, jerk.limits.snap) == ("min-jerk", 25.0)


@pytest.mark.parametrize(
    "spline, snap, message",
    [
        (", spline: min-crackle", "", "m.yaml:planner.spline: expected one of min-jerk, min-snap"),
        (", spline: [1]", "", "m.yaml:planner.spline: expected one of min-jerk, min-snap"),
        ("", ", snap: -3", "m.yaml:limits.snap: must be > 0, got -3"),
        ("", ", snap: fast", "m.yaml:limits.snap: expected a number, got 'fast'"),
        ("", ", snap: null", "m.yaml:limits.snap: expected a number, got nothing"),
    ],
)
def test_a_bad_spline_or_snap_is_one_line_naming_file_and_key(spline, snap, message):
    with pytest.raises(InputError) as error:
        parse_mission(mission_text(spline, snap), "m.yaml")
    assert str(error.value).startswith(message), str(error.value)
    assert "\n" not in str(error.value)


def test_plan_cli_refuses_a_bad_spline_with_exit_2(tmp_path, capsys):
    path = tmp_path / "m.yaml"
    path.write_text(mission_text(", spline: minsnap"))
    assert main(["plan", str(path), "--out", str(tmp_path / "out")]) == 2
    errors = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert len(errors) == 1 and "m.yaml:planner.spline" in errors[0], errors
    assert not (tmp_path / "out").exists()


def test_a_min_snap_mission_plans_end_to_end(tmp_path):
    mission = parse_mission(mission_text(", spline: min-snap", ", snap: 30"), "m.yaml")
    result = plan(mission, progress=lambda line: None)
    assert result.spline == "min-snap"
    assert result.robustness > 0.1 and result.robustness_continuous > 0.0
    assert result.robustness_continuous <= result.robustness
    trajectory = result.trajectories["uav1"]
    assert trajectory.getSegmentPolynomialDegree(0) == 7
    seen = dense_extremes(MIN_SNAP, result.waypoints[0], result.start_velocities[0], 1.0)
    for observed, bound in zip(seen, (1.0, 1.0, 5.0, 30.0), strict=True):
        assert observed <= bound * (1 + 1e-6)
    np.testing.assert_allclose(  # the sampled plan is the polynomial's
        result.states[0, :, :3], trajectory.vector_values(result.sample_times).T, atol=1e-9
    )
    # and the CLI writes it, naming the family in report.json
    path = tmp_path / "m.yaml"
    path.write_text(mission_text(", spline: min-snap"))
    out = tmp_path / "out"
    assert main(["-q", "plan", str(path), "--out", str(out)]) == 0
    report = json.loads((out / "report.json").read_text())
    assert report["planning"]["spline"] == "min-snap"
    assert report["planned_robustness"] > 0.1
