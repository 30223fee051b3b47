"""Campaigns on real Dask clusters: a LocalCluster of 2 workers from the CLI, a scheduler
given by address, failing tasks as rows, --resume. Short-horizon missions written here."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from drake_codesign import campaign
from drake_codesign.campaign.results import read_results
from drake_codesign.cli.main import main
from drake_codesign.mission import load_mission
from drake_codesign.pipeline import RunOptions, mission_certificate, run_codesign

ROOT = Path(__file__).resolve().parent.parent

HOP = """
name: {name}
drones:
  uav1: {{start: [0.0, 0.0, 1.0]}}
{extra}regions:
  goal: {{lower: [0.3, -0.3, 0.7], upper: [0.9, 0.9, 1.3]}}
workspace: {{lower: [-1, -1, 0.5], upper: [1.5, 1.5, 1.5]}}
limits: {{velocity: 0.75, acceleration: 1.0, jerk: 5.0}}
spec: eventually[0,{horizon}] (uav1 in goal){spec}
"""


def _missions(folder: Path) -> None:
    """hop: one UAV, 2 s; pair: two UAVs, 2 s; long: one UAV, 40 s (for the kill test)."""
    (folder / "hop.yaml").write_text(HOP.format(name="hop", extra="", horizon=2, spec=""))
    (folder / "pair.yaml").write_text(
        HOP.format(
            name="pair",
            extra="  uav2: {start: [0.0, 0.6, 1.0]}\n",
            horizon=2,
            spec=" and eventually[0,2] (uav2 in goal)",
        )
    )


def _campaign(folder: Path, text: str) -> Path:
    _missions(folder)
    path = folder / "c.yaml"
    path.write_text(textwrap.dedent(text))
    return path


@pytest.fixture(scope="module")
def cluster():
    """A LocalCluster of 2 single-threaded worker processes on loopback, any free port."""
    from distributed import LocalCluster

    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
        scheduler_port=0, dashboard_address=None,
    ) as local:  # fmt: skip
        yield local


def test_cli_local_cluster_of_two_workers(tmp_path, capsys):
    path = _campaign(
        tmp_path,
        """
        name: small
        missions: [hop.yaml, pair.yaml]
        wind: [0.0, 0.3]
        seeds: 2
        """,
    )
    out = tmp_path / "out"
    assert main(["-q", "campaign", str(path), "--workers", "2", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "8 of 8 flights held the chain" in printed
    rows, _ = read_results(out / "results.csv")
    assert len(rows) == 8 and len({r.key for r in rows}) == 8
    assert all(r.chain_holds and not r.error for r in rows)
    assert {(r.mission, r.wind, r.seed) for r in rows} == {
        (m, w, s) for m in ("hop", "pair") for w in (0.0, 0.3) for s in (1, 2)
    }
    # auto: the calm certificate at wind 0, the wind certificate at 0.3 (as `run`).
    assert {r.certificate for r in rows if r.wind == 0.0} == {"improved-map0-calm"}
    assert {r.certificate for r in rows if r.wind == 0.3} == {"flat-map0"}
    # One plan per (mission, limits, certificate): the seeds share its robustness.
    for mission in ("hop", "pair"):
        for wind in (0.0, 0.3):
            plans = {r.planned_robustness for r in rows if (r.mission, r.wind) == (mission, wind)}
            assert len(plans) == 1
    # Seeds of the random wind differ; at wind 0 every seed is the same flight.
    windy = {r.position_error for r in rows if r.mission == "hop" and r.wind == 0.3}
    calm = {r.position_error for r in rows if r.mission == "hop" and r.wind == 0.0}
    assert len(windy) == 2 and len(calm) == 1
    # A row says what `run` says about the same flight.
    mission = load_mission(tmp_path / "pair.yaml")
    name, certificate = mission_certificate(mission, wind=0.3)
    direct = run_codesign(mission, certificate, name, RunOptions(wind=0.3, seed=2))
    row = next(r for r in rows if (r.mission, r.wind, r.seed) == ("pair", 0.3, 2))
    assert row.planned_robustness == direct.plan.robustness
    assert row.simulated_robustness == direct.simulated_robustness
    assert row.position_error_continuous == max(
        d.position_error_bound for d in direct.drones.values()
    )
    assert row.required_margin == direct.margin and row.chain_holds == direct.chain_holds
    summary = json.loads((out / "summary.json").read_text())
    assert summary["flights"] == 8 and summary["chain_hold_rate"] == 1.0
    assert summary["by_mission_and_wind"]["pair"]["0.3"]["flights"] == 2
    assert 0 < summary["worst_error_bound_ratio"]["position"]["ratio"] < 1
    assert (out / "error_bounds.png").is_file() and (out / "chain_hold_rate.png").is_file()
    assert not (out / "codesign.png").exists()  # no sweep
    assert json.loads((out / "campaign.json").read_text())["flights"] == 8


def test_cli_connects_to_a_scheduler_by_address(cluster, tmp_path, capsys):
    path = _campaign(tmp_path, "missions: [hop.yaml]\nwind: 0.3\nseeds: [4, 7]\n")
    out = tmp_path / "out"
    address = cluster.scheduler_address
    assert address.startswith("tcp://127.0.0.1:")
    assert main(["-q", "campaign", str(path), "--scheduler", address, "--out", str(out)]) == 0
    rows, _ = read_results(out / "results.csv")
    assert sorted(r.seed for r in rows) == [4, 7] and all(r.chain_holds for r in rows)
    assert "2 of 2 flights held the chain" in capsys.readouterr().out


def test_failing_tasks_are_rows_and_the_others_finish(cluster, tmp_path, capsys):
    # no shipped certificate covers wind 10 (controller auto: its flight is refused up
    # front, as `run` refuses it) nor acceleration 5 (its plan and flights fail); the rest
    # fly. A flight that fails in the air is a row too (test_campaign_results).
    path = _campaign(
        tmp_path,
        """
        missions: [hop.yaml]
        wind: [0.3, 10.0]
        seeds: 1
        sweep: [{jerk: 5.0}, {acceleration: 5.0}]
        """,
    )
    out = tmp_path / "out"
    address = cluster.scheduler_address
    code = main(["-q", "campaign", str(path), "--scheduler", address, "--out", str(out)])
    assert code == 4  # a failed flight is never a success
    assert "1 of 4 flights held the chain -> FAIL" in capsys.readouterr().out
    rows, _ = read_results(out / "results.csv")
    table = campaign.ResultsTable(tuple(rows))
    assert len(table) == 4
    ok = table.where(acceleration=1.0, wind=0.3)[0]
    assert ok.chain_holds and not ok.error
    windy = table.where(acceleration=1.0, wind=10.0)[0]
    assert windy.error.startswith("certificate: ") and "covers wind 10" in windy.error
    assert not windy.chain_holds
    for row in table.where(acceleration=5.0):
        assert row.error.startswith("certificate: ")
        assert "no shipped certificate covers the mission's limits" in row.error
        assert not row.chain_holds
    summary = json.loads((out / "summary.json").read_text())
    assert (summary["chain_holds"], summary["errors"]) == (1, 3)
    assert summary["best_sweep_point"]["hop"] is None  # a flight failed at every point
    assert (out / "codesign.png").is_file()


def test_resume_flies_only_the_missing_rows(cluster, tmp_path, monkeypatch):
    from distributed import Client

    from drake_codesign.campaign import runner

    path = _campaign(tmp_path, "missions: [hop.yaml]\nwind: [0.0, 0.3]\nseeds: 2\n")
    out = tmp_path / "out"
    with Client(cluster) as client:
        first = campaign.run(path, client, out=out, progress=False)
        assert len(first) == 4
        results = out / "results.csv"
        lines = results.read_text().splitlines(keepends=True)
        # A campaign killed after 1 flight, in the middle of writing the second row.
        results.write_text("".join(lines[:2]) + lines[2][:30])
        kept, _ = read_results(results)
        assert len(kept) == 1
        flown = []
        execute = runner.execute

        def counting(client, graph, flights, *args, **kwargs):
            flown.extend(flights)
            return execute(client, graph, flights, *args, **kwargs)

        monkeypatch.setattr(runner, "execute", counting)
        resumed = campaign.run(path, client, out=out, resume=True, progress=False)
        assert len(flown) == 3
        assert {f.key for f in flown} == {r.key for r in first} - {r.key for r in kept}
        assert len(resumed) == 4 and [r.key for r in resumed] == [r.key for r in first]
        text = results.read_text().splitlines(keepends=True)
        assert text[:2] == lines[:2]  # the finished row is kept as written
        assert len(text) == 5 and len(set(text)) == 5
        flown.clear()
        campaign.run(path, client, out=out, resume=True, progress=False)
        assert flown == []  # nothing left to fly


def test_synthesize_sweep_caches_certificates_by_settings(cluster, tmp_path, monkeypatch):
    from distributed import Client

    from drake_codesign.campaign import runner

    path = _campaign(
        tmp_path,
        """
        missions: [hop.yaml]
        controller: synthesize
        wind: 0.3
        seeds: 1
        sweep: [{acceleration: 1.0}, {acceleration: 0.5}]
        """,
    )
    out = tmp_path / "out"
    with Client(cluster) as client:
        table = campaign.run(path, client, out=out, progress=False)
    assert len(table) == 2 and all(r.chain_holds for r in table), [r.error for r in table]
    names = {r.certificate for r in table}
    assert len(names) == 2 and all(n.startswith("synthesized-flat-map0-") for n in names)
    saved = sorted(p.name for p in (out / "certificates").glob("*.json"))
    assert len(saved) == 4  # two certificates, each with its settings
    # A smaller acceleration bound certifies a tighter tube (the jerk bound used to be swept
    # here, but it does not bind delta_position: jerk 3 and 5 differ by solver noise, 6e-6).
    deltas = {r.acceleration: r.delta_position for r in table}
    assert deltas[0.5] < 0.9 * deltas[1.0]
    summary = json.loads((out / "summary.json").read_text())
    best = max(table, key=lambda r: r.certified_slack)
    assert summary["best_sweep_point"]["hop"]["acceleration"] == best.acceleration
    # Resumed, the certificates come from certificates/ instead of a new synthesis.
    results = out / "results.csv"
    results.write_text(results.read_text().splitlines(keepends=True)[0])
    cached = []
    execute = runner.execute

    def recording(client, graph, flights, certificates=None, *args, **kwargs):
        cached.extend((certificates or {}).values())
        return execute(client, graph, flights, certificates, *args, **kwargs)

    monkeypatch.setattr(runner, "execute", recording)
    with Client(cluster) as client:
        again = campaign.run(path, client, out=out, resume=True, progress=False)
    assert sorted(c.name for c in cached) == sorted(names)
    assert [r.delta_position for r in again] == [r.delta_position for r in table]


@pytest.mark.slow
def test_killed_campaign_resumes_from_the_cli(tmp_path):
    """SIGKILL the console script mid-campaign; --resume completes it with every row once."""
    path = _campaign(tmp_path, "missions: [hop.yaml, pair.yaml]\nwind: [0.1, 0.2, 0.3]\nseeds: 4\n")
    out = tmp_path / "out"
    command = [sys.executable, "-m", "drake_codesign.cli.main", "-q", "campaign", str(path),
               "--workers", "2", "--out", str(out)]  # fmt: skip
    environment = {**os.environ, "PYTHONPATH": str(ROOT)}
    process = subprocess.Popen(command, env=environment, start_new_session=True)
    results = out / "results.csv"
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline:
        if results.exists() and len(results.read_text().splitlines()) >= 4:
            break
        time.sleep(0.2)
    os.killpg(process.pid, signal.SIGKILL)
    process.wait()
    done, _ = read_results(results)
    assert 3 <= len(done) < 24
    completed = subprocess.run([*command, "--resume"], env=environment, timeout=600)
    assert completed.returncode == 0
    rows, _ = read_results(results)
    assert len(rows) == 24 and len({r.key for r in rows}) == 24
    assert rows[: len(done)] == done


@pytest.mark.slow
def test_dask_scheduler_and_worker_processes(tmp_path):
    """`dask scheduler` and `dask worker` started as processes on loopback."""
    path = _campaign(tmp_path, "missions: [hop.yaml]\nwind: 0.3\nseeds: 2\n")
    bin_dir = Path(sys.executable).parent
    environment = {**os.environ, "PYTHONPATH": str(ROOT)}
    scheduler_file = tmp_path / "scheduler.json"
    scheduler = subprocess.Popen(
        [str(bin_dir / "dask"), "scheduler", "--host", "127.0.0.1", "--port", "0",
         "--no-dashboard", "--scheduler-file", str(scheduler_file)],
        env=environment, stderr=subprocess.DEVNULL, start_new_session=True,
    )  # fmt: skip
    worker = None
    try:
        deadline = time.monotonic() + 60
        while not scheduler_file.exists() and time.monotonic() < deadline:
            time.sleep(0.2)
        address = json.loads(scheduler_file.read_text())["address"]
        worker = subprocess.Popen(
            [str(bin_dir / "dask"), "worker", address, "--nthreads", "1", "--no-dashboard"],
            env=environment, stderr=subprocess.DEVNULL, start_new_session=True,
        )  # fmt: skip
        completed = subprocess.run(
            [sys.executable, "-m", "drake_codesign.cli.main", "-q", "campaign", str(path),
             "--scheduler", address, "--out", str(tmp_path / "out")],
            env=environment, capture_output=True, text=True, timeout=600,
        )  # fmt: skip
        assert completed.returncode == 0, completed.stderr[-2000:]
        assert "2 of 2 flights held the chain" in completed.stdout
    finally:
        for process in (worker, scheduler):
            if process is not None:
                os.killpg(process.pid, signal.SIGTERM)
                process.wait(timeout=60)
