"""Campaign files: validation (one line naming file, key and line; exit 2) and expansion."""

from __future__ import annotations

import math
import textwrap

import pytest

from drake_codesign.campaign.graph import build_graph
from drake_codesign.campaign.spec import SweepPoint, load_campaign, parse_campaign
from drake_codesign.cli.main import main
from drake_codesign.errors import InputError
from drake_codesign.mission import Limits

HOP = textwrap.dedent(
    """
    name: hop
    drones:
      uav1: {start: [0.0, 0.0, 1.0]}
    regions:
      goal: {lower: [0.3, -0.3, 0.7], upper: [0.9, 0.3, 1.3]}
    workspace: {lower: [-1, -1, 0.5], upper: [1.5, 1, 1.5]}
    limits: {velocity: 0.75, acceleration: 1.0, jerk: 5.0}
    spec: eventually[0,2] (uav1 in goal)
    """
)


def _write(folder, name: str, text: str):
    path = folder / name
    path.write_text(textwrap.dedent(text))
    return path


@pytest.fixture
def hop(tmp_path):
    return _write(tmp_path, "hop.yaml", HOP)


def test_full_example_parses_and_expands(tmp_path, hop):
    path = _write(
        tmp_path,
        "c.yaml",
        """
        name: wind-sweep
        missions: [hop.yaml, fbl-reach-avoid]
        controller: auto
        wind: [0.0, 0.3]
        seeds: 3
        sweep:
          - {velocity: 0.75, acceleration: 1.0, jerk: 5.0}
          - {jerk: 4.0}
        """,
    )
    spec = load_campaign(path)
    assert spec.name == "wind-sweep"
    assert [m.name for m in spec.missions] == ["hop", "fbl-reach-avoid"]
    assert spec.winds == (0.0, 0.3) and spec.seeds == (1, 2, 3)
    assert spec.sweep[1] == SweepPoint(jerk=4.0)
    assert spec.n_flights == 2 * 2 * 2 * 3
    graph = build_graph(spec)
    assert len(graph.flights) == spec.n_flights
    assert len({f.key for f in graph.flights}) == spec.n_flights
    # auto picks the calm certificate at wind 0 and the wind-0.3 one at 0.3: one plan per
    # (mission, limits, certificate), shared by the seeds.
    assert len(graph.plans) == 2 * 2 * 2
    # (fbl-reach-avoid plans min-snap since issue 12: calm, its default is flat-rate, the
    # certificate that proves the 100 Hz hold.)
    names = {p.certificate_name for p in graph.plans.values()}
    assert names == {"improved-map0-calm", "flat-map0", "flat-rate-map0-calm-100hz"}
    assert graph.flights[0].limits == Limits(0.75, 1.0, 5.0)
    assert {f.limits.jerk for f in graph.flights} == {5.0, 4.0}
    assert not graph.syntheses


def test_synthesize_makes_one_synthesis_per_settings(tmp_path, hop):
    spec = parse_campaign(
        textwrap.dedent(
            """
            missions: [hop.yaml, fbl-reach-avoid]
            controller: synthesize
            wind: [0.0, 0.3]
            sweep: [{jerk: 5.0}, {jerk: 4.0}]
            """
        ),
        "c.yaml",
        base_dir=tmp_path,
    )
    graph = build_graph(spec)
    # Both missions have the same limits and default preset: the settings, hence the
    # syntheses, are shared; plans are per mission and sweep point.
    assert len(graph.syntheses) == 2
    assert len(graph.plans) == 4
    for job in graph.syntheses.values():
        assert job.settings.wind == 0.3  # the campaign's largest wind
        assert job.settings.velocity == 0.75
    assert {j.settings.jerk for j in graph.syntheses.values()} == {5.0, 4.0}


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("wind: [0.0]", "c.yaml:top level: missing required key 'missions'"),
        ("missions: []", "c.yaml:missions: expected a non-empty list of mission names or files"),
        ("missions: [nope.yaml]", "c.yaml:missions[0]: no such file or built-in mission 'nope."),
        ("missions: [hop.yaml, hop.yaml]", "c.yaml:missions[1]: a mission named 'hop' is already"),
        (
            "missions: [hop.yaml]\nwind: [0.0, -0.3]",
            "c.yaml:wind[1]: must be >= 0, got -0.3 (line 2)",
        ),
        (
            "missions: [hop.yaml]\nwind: [0.1, 0.1]",
            "c.yaml:wind[1]: wind 0.1 is already in the list",
        ),
        ("missions: [hop.yaml]\nwind: fast", "c.yaml:wind: expected a number, got 'fast'"),
        ("missions: [hop.yaml]\nseeds: 0", "c.yaml:seeds: must be >= 1, got 0"),
        # was a MemoryError traceback (the seeds' tuple built before the flight cap)
        ("missions: [hop.yaml]\nseeds: 100000000000", "c.yaml:seeds: 100000000000 seeds is"),
        ("missions: [hop.yaml]\nseeds: [1, 1.5]", "c.yaml:seeds[1]: expected an integer"),
        ("missions: [hop.yaml]\nseeds: [-1]", "c.yaml:seeds[0]: must be >= 0, got -1"),
        ("missions: [hop.yaml]\nsweep: [{jerk: -1}]", "c.yaml:sweep[0].jerk: must be > 0"),
        ("missions: [hop.yaml]\nsweep: [{jerk: 1, spin: 2}]", "c.yaml:sweep[0].spin: unknown key"),
        ("missions: [hop.yaml]\nsweep: [{}]", "c.yaml:sweep[0]: expected at least one of"),
        ("missions: [hop.yaml]\nsweep: [{jerk: 2}, {jerk: 2}]", "c.yaml:sweep[1]: the same limits"),
        ("missions: [hop.yaml]\nmodel: toy", "c.yaml:model: expected one of full, ideal"),
        ("missions: [hop.yaml]\ncontroller: best", "c.yaml:controller: expected auto, synthesize"),
        ("missions: [hop.yaml]\nsynthesis: {wind: 1}", "c.yaml:synthesis: only with 'controller"),
        (
            "missions: [hop.yaml]\ncontroller: synthesize\nsynthesis: {jerk: 3}",
            "c.yaml:synthesis.jerk: the limits come from the missions",
        ),
        (
            "missions: [hop.yaml]\ncontroller: synthesize\nsynthesis: {angle_limit: 2}",
            "c.yaml:synthesis.angle_limit: mission hop: must be below 1 rad",
        ),
        (
            "missions: [hop.yaml]\ncontroller: synthesize\nsweep: [{acceleration: 10}]",
            "c.yaml:sweep[0].acceleration: mission hop: must be below g",
        ),
        ("missions: [hop.yaml]\nspeed: 3", "c.yaml:speed: unknown key 'speed'"),
        ("missions: [hop.yaml", "c.yaml:line 1: not valid YAML"),
        ("- hop.yaml", "c.yaml: expected a YAML mapping"),
    ],
)
def test_bad_campaign_files_are_one_line_exit_2(tmp_path, hop, capsys, text, message):
    path = _write(tmp_path, "c.yaml", text)
    assert main(["campaign", str(path), "--out", str(tmp_path / "out")]) == 2
    error = capsys.readouterr().err.strip()
    assert error.startswith(f"error: {tmp_path}/") or error.startswith("error: c.yaml")
    assert message in error.replace(f"{tmp_path}/", "")
    assert "\n" not in error and "Traceback" not in error
    assert not (tmp_path / "out").exists()


def test_errors_inside_a_named_mission_name_that_file(tmp_path, capsys):
    _write(tmp_path, "bad.yaml", HOP.replace("[0.0, 0.0, 1.0]", "[0.0, 1.0]"))
    path = _write(tmp_path, "c.yaml", "missions: [bad.yaml]")
    assert main(["campaign", str(path)]) == 2
    error = capsys.readouterr().err.strip()
    assert error.endswith("bad.yaml:drones.uav1.start: expected 3 numbers, got 2 (line 4)")


def test_bad_options_are_exit_2(tmp_path, hop, capsys, monkeypatch):
    monkeypatch.setattr("drake_codesign.campaign.runner.CONNECT_TIMEOUT_S", 1)
    path = _write(tmp_path, "c.yaml", "missions: [hop.yaml]")
    assert main(["campaign", str(path), "--workers", "0", "--out", str(tmp_path / "o")]) == 2
    assert "--workers: expected at least 1 worker, got 0" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()  # bad options write nothing (was campaign.json)
    assert main(["campaign", str(path), "--workers", "2", "--scheduler", "tcp://x:1"]) == 2
    assert "not allowed with argument" in capsys.readouterr().err
    assert main(["campaign", str(tmp_path / "missing.yaml")]) == 2
    assert "missing.yaml: no such campaign file" in capsys.readouterr().err
    out = tmp_path / "o2"
    assert main(["campaign", str(path), "--out", str(out), "--resume"]) == 2
    assert "nothing to resume: no campaign.json" in capsys.readouterr().err
    refused = main(["campaign", str(path), "--scheduler", "tcp://127.0.0.1:9", "--out", str(out)])
    assert refused == 2
    assert "--scheduler: cannot connect to tcp://127.0.0.1:9" in capsys.readouterr().err
    assert not out.exists()


def test_start_velocity_above_a_sweep_velocity_is_refused(tmp_path):
    moving = "{start: [0.0, 0.0, 1.0], velocity: [0.5, 0, 0]}"
    _write(tmp_path, "fast.yaml", HOP.replace("{start: [0.0, 0.0, 1.0]}", moving))
    with pytest.raises(InputError, match=r"sweep\[0\]: mission hop: uav1's start velocity"):
        parse_campaign("missions: [fast.yaml]\nsweep: [{velocity: 0.4}]", "c.yaml", tmp_path)


def test_flights_fly_the_compiled_law_when_a_workers_share_pays_for_it(tmp_path, hop):
    """A worker's share of UAV-steps at or above sim.COMPILED_LAW_MIN_STEPS: "compiled"
    (numba's fixed cost paid once per worker); a small campaign leaves it to each flight."""
    from drake_codesign.campaign.runner import flight_law
    from drake_codesign.sim import COMPILED_LAW_MIN_STEPS

    path = _write(tmp_path, "c.yaml", "missions: [hop.yaml]\nwind: [0.1]\nseeds: 300\n")
    graph = build_graph(load_campaign(path))
    steps_per_flight = 1 * graph.plans[graph.flights[0].plan].mission.horizon / 0.01
    flights = list(graph.flights)
    share = len(flights) * steps_per_flight
    assert flight_law(graph, flights, 1) == (
        "compiled" if share >= COMPILED_LAW_MIN_STEPS else "auto"
    )
    enough = math.ceil(COMPILED_LAW_MIN_STEPS / steps_per_flight)
    assert enough <= len(flights)
    assert flight_law(graph, flights[:enough], 1) == "compiled"
    assert flight_law(graph, flights[:enough], 2) == "auto"
    assert flight_law(graph, flights[: enough - 1], 1) == "auto"
