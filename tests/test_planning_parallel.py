"""The planner's starts screened on Dask: the same plan as serially, from the library and
from ``plan --scheduler`` / ``plan --workers``; bad cluster options are one line, exit 2."""

from __future__ import annotations

import json

import numpy as np
import pytest

from drake_codesign.cli.main import main
from drake_codesign.errors import InputError
from drake_codesign.mission import load_mission
from drake_codesign.planning import PlannerOptions, plan
from drake_codesign.trace import read_trace

#: One UAV, 6 s, around a box to the goal: 4 starts (2 routes, 1 random, hover), ~1 s serially.
MISSION = """\
name: around
drones:
  uav1: {start: [-1.25, -1.25, 1.0]}
regions:
  goal:   {lower: [1.0, 1.0, 0.75], upper: [1.5, 1.5, 1.25]}
  unsafe: {lower: [-0.5, -0.5, 0], upper: [0.5, 0.5, 2]}
workspace: {lower: [-2, -2, 0.5], upper: [2, 2, 1.5]}
limits: {velocity: 1.0, acceleration: 1.0, jerk: 5.0}
planner: {segment_duration: 1.0, sample_period: 0.05, smoothing: 50, starts: 2}
horizon: 6.0
spec: eventually[0,6] (uav1 in goal) and always[0,6] not (uav1 in unsafe)
"""


@pytest.fixture(scope="module")
def cluster():
    """A LocalCluster of 2 single-threaded worker processes on loopback, any free port."""
    from distributed import LocalCluster

    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
        scheduler_port=0, dashboard_address="127.0.0.1:0",
    ) as local:  # fmt: skip
        yield local


@pytest.fixture
def mission_file(tmp_path):
    path = tmp_path / "around.yaml"
    path.write_text(MISSION)
    return path


@pytest.mark.parametrize("cuts", [(), (10,)])
def test_two_workers_give_the_serial_plan_bit_for_bit(cluster, mission_file, cuts):
    from distributed import Client

    mission = load_mission(str(mission_file))
    options = PlannerOptions(screening_cuts=cuts)  # (10,): the halving's rounds on Dask too
    serial = plan(mission, 0.0, options, progress=lambda line: None)
    with Client(cluster) as client:
        parallel = plan(mission, 0.0, options, progress=lambda line: None, client=client)
    assert serial.screening == "serial"
    assert parallel.screening == "dask, 2 workers"
    assert len(parallel.starts) == 5
    assert parallel.starts == serial.starts  # every start's robustness, evaluations, status
    assert parallel.start == serial.start
    assert np.array_equal(parallel.waypoints, serial.waypoints)
    assert parallel.robustness == serial.robustness > 0
    assert parallel.robustness_continuous == serial.robustness_continuous


def test_plan_on_a_scheduler_writes_the_serial_plan(cluster, mission_file, tmp_path):
    serial, remote = tmp_path / "serial", tmp_path / "remote"
    assert main(["-q", "plan", str(mission_file), "--delta", "0", "--out", str(serial)]) == 0
    argv = ["-q", "plan", str(mission_file), "--delta", "0", "--out", str(remote)]
    assert main([*argv, "--scheduler", cluster.scheduler_address]) == 0
    report = json.loads((remote / "report.json").read_text())
    assert report["planning"]["screening"] == "dask, 2 workers"
    assert (
        report["planned_robustness"]
        == json.loads((serial / "report.json").read_text())["planned_robustness"]
    )
    a, b = read_trace(serial / "plan.csv"), read_trace(remote / "plan.csv")
    assert np.array_equal(a.states, b.states)


def test_plan_with_local_workers_creates_and_closes_its_cluster(mission_file, tmp_path):
    out = tmp_path / "local"
    argv = ["-q", "plan", str(mission_file), "--delta", "0", "--out", str(out)]
    assert main([*argv, "--workers", "2"]) == 0
    assert json.loads((out / "report.json").read_text())["planning"]["screening"] == (
        "dask, 2 workers"
    )


def test_a_scheduler_without_workers_is_bad_input(mission_file):
    from distributed import Client, LocalCluster

    mission = load_mission(str(mission_file))
    empty = LocalCluster(n_workers=0, processes=False, dashboard_address="127.0.0.1:0")
    with empty, Client(empty) as client, pytest.raises(InputError, match="no workers"):
        plan(mission, 0.0, progress=lambda line: None, client=client)


@pytest.mark.parametrize("command", ["plan", "run"])
@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--workers", "0"], "error: --workers: expected at least 1 worker, got 0"),
        (["--workers", "-2"], "error: --workers: expected at least 1 worker, got -2"),
        (["--scheduler", "nowhere"], "error: --scheduler: cannot connect to nowhere: "),
        (["--scheduler", "tcp://127.0.0.1:1"], "error: --scheduler: cannot connect to tcp://"),
    ],
)
def test_bad_cluster_options_are_one_line_exit_2_before_any_work(
    command, flags, message, mission_file, tmp_path, capsys, monkeypatch
):
    monkeypatch.setattr("drake_codesign.cluster.CONNECT_TIMEOUT_S", 1)
    out = tmp_path / "out"
    argv = [command, str(mission_file), "--out", str(out), *flags]
    assert main([*argv, "--delta", "0"] if command == "plan" else argv) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(message), lines
    assert not out.exists()


def test_a_client_that_fails_in_distributed_itself_is_one_line_exit_2(
    mission_file, tmp_path, capsys, monkeypatch
):
    """distributed's Client can fail with its own AssertionError (its IO loop did not start
    within 10 s on a busy machine; seen once in CI): still one line, exit 2, no traceback."""

    def failing_client(*args, **kwargs):
        raise AssertionError

    monkeypatch.setattr("distributed.Client", failing_client)
    out = tmp_path / "out"
    assert main(["run", str(mission_file), "--out", str(out), "--scheduler", "tcp://x:1"]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert lines == ["error: --scheduler: cannot connect to tcp://x:1: AssertionError"], lines
    assert not out.exists()


@pytest.mark.parametrize("flags", [["--workers", "2", "--scheduler", "x"], ["--workers", "two"]])
def test_malformed_cluster_flags_are_usage_errors(flags, mission_file, capsys):
    assert main(["plan", str(mission_file), *flags]) == 2
    err = capsys.readouterr().err
    assert err.splitlines()[-1].startswith("error: drake-codesign plan: argument --")
    assert "Traceback" not in err


def test_planner_options_refuse_bad_cluster_settings():
    with pytest.raises(ValueError, match="at least 1"):
        PlannerOptions(workers=0)
    with pytest.raises(ValueError, match="not both"):
        PlannerOptions(workers=2, scheduler="tcp://127.0.0.1:8786")
    assert not PlannerOptions().parallel and PlannerOptions(workers=1).parallel


def test_successive_halving_screens_half_the_starts_past_the_cut(mission_file):
    """With a cut at 10 of 30 iterations the better half of the 5 starts goes on: the
    others stop after one 10-iteration round (fewer evaluations than a full screen)."""
    mission = load_mission(str(mission_file))
    full = plan(mission, 0.0, PlannerOptions(), progress=lambda line: None)
    lines: list[str] = []
    halved = plan(mission, 0.0, PlannerOptions(screening_cuts=(10,)), progress=lines.append)
    assert len(halved.starts) == len(full.starts) == 5
    cut = [s for s, line in zip(halved.starts, lines, strict=False) if "screened out" in line]
    assert len(cut) == 4  # one finalist
    by_name = {s.name: s for s in full.starts}
    shorter = [s for s in cut if s.evaluations < by_name[s.name].evaluations]
    assert len(shorter) >= 2  # the two cut at 10 iterations (the third went on to 30)
    assert halved.robustness > 0
    with pytest.raises(ValueError, match="positive"):
        PlannerOptions(screening_cuts=(0,))
