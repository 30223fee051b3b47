"""Obstacle-aware starts: routes around keep-out boxes (planning.routes) and routed tours."""

from pathlib import Path

import numpy as np
import pytest

from drake_codesign.mission import fbl_reach_avoid, load_mission, mission_from_data
from drake_codesign.planning import PlannerOptions, plan
from drake_codesign.planning.initial_guess import keep_outs
from drake_codesign.planning.minjerk import build_trajectory_map, sample_times
from drake_codesign.planning.planner import initial_starts
from drake_codesign.planning.problem import build_problem
from drake_codesign.planning.routes import KeepOut, RouteMap, polyline_hits, routes
from drake_codesign.stl import parse

BENCHMARKS = Path(__file__).resolve().parents[1] / "analysis" / "stl_benchmarks"


def box(lower, upper):
    return KeepOut(np.array(lower, dtype=float), np.array(upper, dtype=float))


def test_routes_around_a_box_take_both_sides():
    route_map = RouteMap(np.array([0.0, 0.0, 1.0]), np.array([10.0, 10.0, 1.0]))
    obstacle = box([3, 4, 0], [5, 6, 2])
    found = routes(route_map, np.array([1.0, 2.0, 1.0]), np.array([7.5, 8.5, 1.0]), [obstacle], 3)
    assert len(found) == 2
    for route in found:
        assert not polyline_hits(route.points, [obstacle.grown(route.clearance - 1e-9)])
        np.testing.assert_allclose(route.points[[0, -1]], [[1, 2, 1], [7.5, 8.5, 1]])
    # one passes left of the obstacle (x < 3 at y = 5), the other right of it (x > 5)
    sides = sorted(np.interp(5.0, r.points[:, 1], r.points[:, 0]) for r in found)
    assert sides[0] < 3.0 and sides[1] > 5.0


def test_the_way_back_is_the_way_there_reversed_without_a_new_search(monkeypatch):
    route_map = RouteMap(np.array([0.0, 0.0, 1.0]), np.array([10.0, 10.0, 1.0]))
    obstacle = box([3, 4, 0], [5, 6, 2])
    a, b = np.array([1.0, 2.0, 1.0]), np.array([7.5, 8.5, 1.0])
    there = routes(route_map, a, b, [obstacle], 3)
    searched = []
    monkeypatch.setattr(RouteMap, "shortest", lambda *args: searched.append(args))
    back = routes(route_map, b, a, [obstacle], 3)
    assert not searched and len(back) == len(there) == 2
    for way, reverse in zip(there, back, strict=True):
        assert np.array_equal(reverse.points, way.points[::-1])
        assert reverse.clearance == way.clearance
    # another box set is a new search
    routes(route_map, b, a, [obstacle.grown(0.1)], 3)
    assert searched


@pytest.mark.parametrize("upper", [[10.0, 10.0, 3.0], [10.0, 0.4, 10.0], [1.0, 1.0, 1.0]])
def test_free_cell_graph_is_the_canonical_matrix_of_the_free_pairs(upper):
    """The graph built row by row is the matrix ``coo_matrix(...).tocsr()`` makes of every
    free neighbouring pair (26-neighbourhood, once each) at the cells' distance."""
    from scipy.sparse import coo_matrix

    route_map = RouteMap(np.zeros(3), np.array(upper))
    obstacle = box([0.3, 0.1, -1], [0.6, 6, 2])
    free, graph = route_map._graph([obstacle])
    assert np.array_equal(free, ~obstacle.contains(route_map.centres))
    index = np.arange(len(free)).reshape(route_map.shape)
    pairs = []
    for step in np.ndindex(3, 3, 3):
        offset = np.array(step) - 1
        if tuple(offset) <= (0, 0, 0):
            continue
        ends = [
            tuple(
                slice(max(0, s * o), n - max(0, -s * o))
                for o, n in zip(offset, index.shape, strict=True)
            )
            for s in (-1, 1)
        ]
        pairs.append(np.stack([index[ends[0]].ravel(), index[ends[1]].ravel()]))
    i, j = np.concatenate(pairs, axis=1)
    keep = free[i] & free[j]
    i, j = i[keep], j[keep]
    lengths = np.linalg.norm(route_map.centres[i] - route_map.centres[j], axis=1)
    expected = coo_matrix((lengths, (i, j)), shape=graph.shape).tocsr()
    assert np.array_equal(graph.indptr, expected.indptr)
    assert np.array_equal(graph.indices, expected.indices)
    np.testing.assert_allclose(graph.data, expected.data, rtol=1e-15)


def test_a_clear_line_is_one_straight_route_and_a_closing_wall_leaves_none():
    route_map = RouteMap(np.array([0.0, 0.0, 1.0]), np.array([10.0, 10.0, 1.0]))
    a, b = np.array([1.0, 1.0, 1.0]), np.array([9.0, 1.0, 1.0])
    (straight,) = routes(route_map, a, b, [box([3, 4, 0], [5, 6, 2])], 3)
    np.testing.assert_allclose(straight.points, [a, b])
    assert routes(route_map, a, b, [box([4, -1, 0], [5, 11, 2])], 3) == []


def test_keep_outs_are_negated_atoms_invariant_bounds_and_until_releases():
    regions = {
        "wall": box([1, 1, 0], [2, 2, 2]),
        "door": box([3, 3, 0], [4, 4, 2]),
        "key": box([5, 5, 0], [6, 6, 2]),
        "goal": box([7, 7, 0], [8, 8, 2]),
    }
    phi = parse(
        "always[0,9] not (r in wall) and (not (r in door) until[0,9] r in key)"
        " and (r.z <= 1.5 until[0,9] r in goal) and eventually[0,9] r.x >= 4"
    )
    found = keep_outs(phi, regions)
    assert len(found) == 3  # the eventual x >= 4 is a target, not a bound
    wall, door, ceiling = found
    np.testing.assert_array_equal(wall.box.lower, [1, 1, 0])
    assert wall.released_by == frozenset()
    np.testing.assert_array_equal(door.box.upper, [4, 4, 2])
    assert door.released_by == frozenset({"key"})
    assert ceiling.box.lower[2] == 1.5 and np.isinf(ceiling.box.upper[2])
    assert ceiling.released_by == frozenset({"goal"})


def dense_positions(problem, waypoints, spacing=0.005):
    """Positions (n_drones, n, 3) of the min-jerk splines of ``waypoints`` every ``spacing`` s."""
    tm = problem.trajectory_map
    dense = build_trajectory_map(
        tm.n_segments,
        tm.segment_duration,
        sample_times(tm.n_segments * tm.segment_duration, spacing),
    )
    return dense.sample_states(problem.waypoints(waypoints), problem.start_velocities)[:, :, :3]


@pytest.mark.parametrize(
    "mission",
    [
        fbl_reach_avoid(2),
        load_mission(BENCHMARKS / "stlpy-reach-avoid.yaml"),
        load_mission(BENCHMARKS / "stlpy-narrow-passage.yaml"),
    ],
    ids=lambda m: m.name,
)
def test_tour_starts_never_enter_an_avoid_region(mission):
    """Every tour start's spline, sampled every 5 ms, stays out of every avoid box (the old
    straight tours flew through them: map0's unsafe box, stlpy's obstacles)."""
    problem = build_problem(mission)
    starts = [s for s in initial_starts(problem, PlannerOptions()) if s.name.startswith("tour")]
    assert starts
    avoid = keep_outs(mission.spec, mission.regions)
    assert avoid and all(not a.released_by for a in avoid)
    for start in starts:
        positions = dense_positions(problem, start.waypoints)
        for a in avoid:
            d = mission.drone_names.index(a.drone)
            depth = -a.box.outside_distance(positions[d]).min()
            assert depth <= 1e-9, f"{start.name}: {a.drone} {depth:.3f} m inside an avoid box"


CEILING_UNTIL = {
    "name": "ceiling-until",
    "drones": {"uav1": {"start": [0.0, 0.0, 1.0]}},
    "regions": {
        "obstacle": {"lower": [1.5, -1.0, 0.0], "upper": [2.5, 1.0, 2.0]},
        "box": {"lower": [3.5, -0.5, 0.5], "upper": [4.5, 0.5, 1.5]},
    },
    "workspace": {"lower": [-1, -2, 0.5], "upper": [5, 2, 3]},
    "limits": {"velocity": 1.0, "acceleration": 1.0, "jerk": 5.0},
    "planner": {"segment_duration": 1.0, "sample_period": 0.05, "smoothing": 20},
    "horizon": 10.0,
    "spec": "(uav1.z <= 1.5) until[0,10] (uav1 in box) and always[0,10] not (uav1 in obstacle)",
}


def test_until_with_an_obstacle_between_start_and_target_is_satisfied():
    """Stay below 1.5 m until the box behind the obstacle (which only a flight over 1.5 m
    could cross): the routed tours go around its sides and satisfy the spec without any
    random start (the straight tour, the only one before, ended at -0.475)."""
    mission = mission_from_data(CEILING_UNTIL, "ceiling-until")
    result = plan(mission, options=PlannerOptions(n_random_starts=0), progress=lambda s: None)
    tours = {s.name: s.robustness for s in result.starts if s.name.startswith("tour")}
    assert set(tours) == {"tour 0", "tour 0 route 1"}
    assert min(tours.values()) > 0.0
    assert result.robustness > 0.0 and result.robustness_continuous > 0.0


@pytest.mark.parametrize("period", [0.05, 1.0])
@pytest.mark.parametrize("name", ["reach-avoid", "either-or", "narrow-passage"])
def test_stlpy_benchmarks_are_satisfied(name, period):
    """``plan --delta 0``'s ranking satisfies the stlpy translations that it satisfies in
    analysis/bench_planner.py --set stlpy (the straight tours left reach-avoid at -0.97 m
    at 1 s)."""
    import dataclasses

    mission = load_mission(BENCHMARKS / f"stlpy-{name}.yaml")
    planner = dataclasses.replace(mission.planner, sample_period=period)
    mission = dataclasses.replace(mission, planner=planner)
    result = plan(mission, options=PlannerOptions(selection="sampled"), progress=lambda s: None)
    assert result.robustness > 0.0
