"""Smoke test of analysis/bench_planner.py (one small case, one repeat, with the baseline)."""

import subprocess
import sys
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "analysis" / "bench_planner.py"


def test_bench_planner_prints_a_table_with_the_baseline():
    completed = subprocess.run(
        [sys.executable, str(SCRIPT), "--cases", "map0:1", "--repeats", "1"],
        capture_output=True,
        text=True,
        timeout=300,
        check=True,
    )
    rows = [line.split() for line in completed.stdout.splitlines() if line.startswith("map0:1")]
    assert len(rows) == 1
    case, ours_s, ours_rho, ours_cont, base_s, base_rho, base_cont, speedup = rows[0][:8]
    single_s, single_rho, single_cont, fraction, ours_cpu, cpu_fraction = rows[0][8:]
    assert float(ours_cpu) > 0 and float(cpu_fraction) > 0
    assert float(ours_s) > 0 and float(base_s) > 0 and float(single_s) > 0
    assert min(float(ours_rho), float(ours_cont), float(base_rho), float(base_cont)) > 0
    assert min(float(single_rho), float(single_cont)) > 0
    assert speedup.endswith("x")
    assert float(fraction) == pytest.approx(float(ours_s) / float(single_s), abs=0.01)


def test_bench_planner_single_only_skips_the_multi_start_baseline():
    completed = subprocess.run(
        [sys.executable, str(SCRIPT), "--cases", "map0:1", "--repeats", "1", "--single-only"],
        capture_output=True,
        text=True,
        timeout=300,
        check=True,
    )
    rows = [line.split() for line in completed.stdout.splitlines() if line.startswith("map0:1")]
    assert len(rows) == 1 and rows[0][4:8] == ["-"] * 4
    ours_s, single_s, fraction = float(rows[0][1]), float(rows[0][8]), float(rows[0][11])
    assert fraction == pytest.approx(ours_s / single_s, abs=0.01)


def test_bench_planner_runs_a_mission_file_at_another_sample_period():
    mission = SCRIPT.parent / "stl_benchmarks" / "stlpy-reach-avoid.yaml"
    completed = subprocess.run(
        [sys.executable, str(SCRIPT), "--cases", f"{mission}@1", "--selection", "sampled",
         "--repeats", "1"],
        capture_output=True,
        text=True,
        timeout=300,
        check=True,
    )  # fmt: skip
    rows = [line.split() for line in completed.stdout.splitlines() if line.startswith("reach-")]
    assert len(rows) == 1 and rows[0][0] == "reach-avoid@1"
    assert float(rows[0][2]) > 0 and float(rows[0][5]) > 0  # both satisfy it


def test_bench_planner_compares_the_spline_families_and_flies_them():
    completed = subprocess.run(
        [sys.executable, str(SCRIPT), "--splines", "--cases", "map0:1", "--repeats", "1",
         "--snap-limits", "30", "--fly", "map0:1"],
        capture_output=True,
        text=True,
        timeout=300,
        check=True,
    )  # fmt: skip
    rows = [line.split() for line in completed.stdout.splitlines() if line.startswith("map0:1")]
    assert [(r[1], r[2]) for r in rows] == [
        ("min-jerk", "-"),
        ("min-snap", "40"),
        ("min-snap", "30"),
    ]
    for row in rows:
        seconds, ratio, rho, cont, step, snap, clamps = map(float, row[3:10])
        assert seconds > 0 and ratio > 0 and cont <= rho and clamps >= 0
        assert row[12] in ("PASS", "FAIL")
    jerk, snap40, snap30 = rows
    assert float(jerk[7]) > 1.0  # min-jerk's jerk jumps at the waypoints
    assert float(snap40[7]) < 1e-3 and float(snap30[7]) < 1e-3  # min-snap's does not
    assert float(snap30[8]) <= 30.0 * (1 + 1e-6)  # the snap limit holds


def test_bench_planner_compares_serial_and_dask_screening():
    completed = subprocess.run(
        [sys.executable, str(SCRIPT), "--parallel", "--cases", "map0:1", "--starts", "2",
         "--repeats", "1", "--workers", "2"],
        capture_output=True,
        text=True,
        timeout=600,
        check=True,
    )  # fmt: skip
    assert "LocalCluster of 2 workers started and warm in" in completed.stdout
    rows = [line.split() for line in completed.stdout.splitlines() if line.startswith("map0:1")]
    assert len(rows) == 1
    case, starts, screened, serial_s, rho, cont, dask_s, dask_rho, dask_cont, ratio, same = rows[0]
    assert int(starts) == 2 and int(screened) >= 4
    assert float(serial_s) > 0 and float(dask_s) > 0
    # the times are printed to 0.01 s and the ratio (to 0.01) from the unrounded times:
    # it lies between the ratios of the printed times' rounding interval ends
    serial, dask = float(serial_s), float(dask_s)
    low, high = (dask - 0.005) / (serial + 0.005), (dask + 0.005) / max(serial - 0.005, 1e-9)
    assert low - 0.005 <= float(ratio) <= high + 0.005
    assert (rho, cont, same) == (dask_rho, dask_cont, "yes") and float(rho) > 0
