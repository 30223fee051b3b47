"""Long horizons: the planner's memory estimate, its refusal before allocating, and the
row-block map builds that give the same floats (found by a fuzz test: a 2000 s one-UAV
mission grew to 5.5 GB and was killed)."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
import tracemalloc
from pathlib import Path

import numpy as np
import pytest

from drake_codesign.cli.main import main
from drake_codesign.errors import InputError
from drake_codesign.mission import load_mission, parse_mission
from drake_codesign.planning import memory, minjerk
from drake_codesign.planning.continuous import aligned_grid_spacing
from drake_codesign.planning.minjerk import (
    build_trajectory_map,
    sample_states_at,
    sample_times,
    waypoint_maps,
)
from drake_codesign.planning.planner import plan
from drake_codesign.planning.problem import build_problem
from drake_codesign.planning.shapes import MIN_JERK, MIN_SNAP


def long_mission_text(horizon: float) -> str:
    """One UAV, 1 s segments, 0.05 s samples, a reach-avoid spec over the whole horizon."""
    return textwrap.dedent(f"""\
        drones:
          uav1: {{start: [0.0, 0.0, 2.0]}}
        regions:
          goal: {{lower: [2.0, -1.0, 1.0], upper: [4.0, 1.0, 3.0]}}
          wall: {{lower: [-2.0, 3.0, 0.0], upper: [2.0, 4.0, 4.0]}}
        workspace: {{lower: [-8.0, -8.0, 0.5], upper: [8.0, 8.0, 8.0]}}
        planner: {{segment_duration: 1.0, sample_period: 0.05}}
        horizon: {horizon}
        spec: eventually[0,{horizon}] (uav1 in goal) and always[0,{horizon}] not (uav1 in wall)
        """)


@pytest.mark.parametrize("shape", [MIN_JERK, MIN_SNAP])
def test_row_blocks_give_the_floats_of_one_expression(monkeypatch, shape):
    times = sample_times(30.0, 0.05)
    whole = build_trajectory_map(30, 1.0, times, shape)
    monkeypatch.setattr(minjerk, "BUILD_BLOCK_BYTES", 8 * 32 * 7)  # 7 rows a block
    blocks = build_trajectory_map(30, 1.0, times, shape)
    for name in ("position", "velocity", "acceleration"):
        assert np.array_equal(getattr(whole, name), getattr(blocks, name)), name


def test_sample_states_at_equals_a_built_map():
    rng = np.random.default_rng(3)
    tm = build_trajectory_map(12, 0.8, sample_times(12 * 0.8, 0.05))
    dense = sample_times(12 * 0.8, 0.005)
    waypoints = rng.normal(size=(3, 13, 3))
    start_velocity = rng.normal(size=(3, 3))
    expected = build_trajectory_map(12, 0.8, dense).sample_states(waypoints, start_velocity)
    got = sample_states_at(tm, dense, waypoints, start_velocity)
    assert np.array_equal(got, expected)


def one_expression_maps(n_segments, T, times, shape):
    """The sample maps as built before the row blocks (one expression over all rows; the
    waypoint recursion, moved unchanged into ``waypoint_maps``, is reused)."""
    unit = np.eye(n_segments + 2)
    waypoint_velocity, displacement = waypoint_maps(n_segments, T, shape)
    segment = np.minimum(np.floor(times / T).astype(int), n_segments - 1)
    local_time = times - segment * T
    h, dh, ddh = shape.derivatives(local_time / T, 3)
    v_start = waypoint_velocity[segment]
    dp = displacement[segment]
    position = unit[segment] + local_time[:, None] * v_start + h[:, None] * dp
    velocity = v_start + (dh / T)[:, None] * dp
    acceleration = (ddh / T**2)[:, None] * dp
    return position, velocity, acceleration


@pytest.mark.parametrize("shape", [MIN_JERK, MIN_SNAP])
@pytest.mark.parametrize(("n_segments", "T", "dt"), [(8, 1.0, 0.05), (200, 1.0, 0.05)])
def test_the_maps_are_the_floats_built_before(shape, n_segments, T, dt):
    times = sample_times(n_segments * T, dt)
    tm = build_trajectory_map(n_segments, T, times, shape)
    expected = one_expression_maps(n_segments, T, times, shape)
    assert tm.n_samples * (n_segments + 2) * 8 > minjerk.BUILD_BLOCK_BYTES or n_segments < 100
    for got, want in zip((tm.position, tm.velocity, tm.acceleration), expected, strict=True):
        assert np.array_equal(got, want)


@pytest.mark.parametrize("name", ["reach-avoid", "fbl-multi-mission"])
def test_the_estimate_counts_what_the_planner_builds(name):
    mission = load_mission(name)
    estimate = memory.estimate_plan_memory(mission, 10)
    problem = build_problem(mission)
    tm = problem.trajectory_map
    h = aligned_grid_spacing(mission.spec, problem.sample_period, 10)
    assert estimate.n_segments == tm.n_segments
    assert estimate.samples == tm.n_samples
    assert estimate.dense_samples == sample_times(tm.n_segments * tm.segment_duration, h).size
    assert estimate.n_drones == len(mission.drones)
    assert estimate.bytes < memory.MAX_PLAN_BYTES


def test_the_fuzz_horizon_is_refused_in_one_line_before_allocating():
    mission = parse_mission(long_mission_text(2000.0), "long.yaml")
    tracemalloc.start()
    try:
        with pytest.raises(InputError) as caught:
            plan(mission)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    text = str(caught.value)
    assert text.startswith("long.yaml:horizon: planning 2000 s (2000 segments")
    assert "GB" in text and "\n" not in text
    assert peak < 20e6  # a 2000 s map alone is 640 MB


def test_the_cli_refuses_a_long_horizon_with_exit_2(tmp_path, capsys):
    path = tmp_path / "long.yaml"
    path.write_text(long_mission_text(5000.0))
    capsys.readouterr()
    assert main(["plan", str(path), "--delta", "0", "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith(f"error: {path}:horizon: planning 5000 s"), err
    assert not (tmp_path / "out").exists()


def test_the_limit_is_the_estimate():
    mission = parse_mission(long_mission_text(200.0), "long.yaml")
    estimate = memory.estimate_plan_memory(mission, 10)
    assert memory.check_plan_memory(mission, 10, limit=estimate.bytes) == estimate
    with pytest.raises(InputError, match="needs an estimated"):
        memory.check_plan_memory(mission, 10, limit=estimate.bytes - 1)


# The process's own peak (VmHWM of its address space, kB): getrusage's ru_maxrss survives
# execve on Linux, so under a pytest worker of 500 MB it reported the worker's peak.
MEASURE = """
import json, sys
from drake_codesign.mission import parse_mission
from drake_codesign.planning.planner import plan
mission = parse_mission(sys.stdin.read(), "long.yaml")
plan(mission, progress=lambda line: None)
status = open("/proc/self/status").read().split("VmHWM:")[1]
print(json.dumps(int(status.split()[0]) * 1024))
"""


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="needs Linux's /proc")
def test_a_200_s_plan_stays_within_its_estimate():
    """Peak RSS of a whole process (Python, Drake, SNOPT and the plan) within the estimate."""
    text = long_mission_text(200.0)
    estimate = memory.estimate_plan_memory(parse_mission(text, "long.yaml"), 10)
    done = subprocess.run(
        [sys.executable, "-c", MEASURE], input=text, capture_output=True, text=True, check=True
    )
    assert json.loads(done.stdout.splitlines()[-1]) <= estimate.bytes


def test_run_refuses_a_long_horizon_before_synthesis(tmp_path, capsys):
    path = tmp_path / "long.yaml"
    path.write_text(long_mission_text(5000.0))
    capsys.readouterr()
    argv = ["-q", "run", str(path), "--synthesize", "--out", str(tmp_path / "out")]
    assert main(argv) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith(f"error: {path}:horizon: planning 5000 s"), err
    assert not (tmp_path / "out").exists()
