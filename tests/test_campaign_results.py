"""results.csv (round trip, cut-off lines), summary.json, figures, and failing tasks as rows,
without a cluster."""

from __future__ import annotations

import dataclasses
import json
import math

import pytest

from drake_codesign.campaign.folder import CampaignFolder
from drake_codesign.campaign.graph import build_graph
from drake_codesign.campaign.results import (
    COLUMNS,
    FlightRow,
    ResultsTable,
    ResultsWriter,
    format_row,
    read_results,
)
from drake_codesign.campaign.runner import _row
from drake_codesign.campaign.spec import parse_campaign
from drake_codesign.campaign.summary import summarize
from drake_codesign.campaign.tasks import (
    CertificateOutcome,
    PlanOutcome,
    flight_task,
    plan_task,
)
from drake_codesign.control.certificate import Certificate, shipped_certificates
from drake_codesign.errors import InputError
from drake_codesign.mission import fbl_reach_avoid


def _row_for(mission="m", wind=0.0, seed=1, held=True, error="", **changes) -> FlightRow:
    row = FlightRow(
        mission=mission, velocity=0.75, acceleration=1.0, jerk=5.0, certificate="c",
        wind=wind, seed=seed, planned_robustness=0.1, planned_robustness_continuous=0.09,
        required_margin=0.03, certified_slack=0.06, simulated_robustness=0.1,
        position_error=0.002, position_error_continuous=0.003, delta_position=0.015,
        velocity_error=0.01, delta_velocity=0.1, attitude_error=0.02, delta_attitude=0.2,
        mixer_clamps=3, saturation_events=0, chain_holds=held and not error,
        failed_links="" if held else "tracking", error=error, wall_s=0.4,
    )  # fmt: skip
    return dataclasses.replace(row, **changes)


def test_rows_round_trip_exactly_and_cut_off_lines_are_dropped(tmp_path):
    path = tmp_path / "results.csv"
    rows = [
        _row_for(seed=1, position_error=0.1 + 0.2),  # not exactly representable in decimal
        _row_for(seed=2, error='flight: SimulationDiverged: a, "quoted"\nsecond line'),
        FlightRow("m", 0.75, 1.0, 5.0, "none", 0.3, 3, error="certificate: none covers"),
    ]
    with ResultsWriter(path) as writer:
        for row in rows:
            writer.write(row)
    back, length = read_results(path)
    assert length == path.stat().st_size
    assert back[0] == rows[0] and back[0].position_error == 0.1 + 0.2
    assert back[1].error.startswith('flight: SimulationDiverged: a, "quoted"')
    assert "\n" not in path.read_text().splitlines()[2]
    assert math.isnan(back[2].planned_robustness) and back[2].mixer_clamps == -1
    assert not back[2].chain_holds and back[2].failed
    # A campaign killed while writing a row leaves a cut-off line: it is not a row, and
    # the writer of the resumed campaign removes it before appending.
    with open(path, "a") as file:
        file.write(format_row(rows[0])[:25])
    back, length = read_results(path)
    assert len(back) == 3 and length < path.stat().st_size
    with ResultsWriter(path, keep_bytes=length) as writer:
        writer.write(_row_for(seed=9))
    back, _ = read_results(path)
    assert [r.seed for r in back] == [1, 2, 3, 9]
    assert path.read_text().splitlines()[0] == ",".join(COLUMNS)


def test_a_damaged_results_file_is_an_input_error(tmp_path):
    path = tmp_path / "results.csv"
    path.write_text("a,b\n")
    with pytest.raises(InputError, match="line 1: not a campaign results.csv"):
        read_results(path)
    path.write_text(",".join(COLUMNS) + "\n" + "m,1,2\n")
    with pytest.raises(InputError, match="line 2: expected 25 fields, got 3"):
        read_results(path)
    path.write_text(",".join(COLUMNS) + "\n" + format_row(_row_for()).replace("true", "yes"))
    with pytest.raises(InputError, match="line 2: bad value: expected true or false"):
        read_results(path)


def test_summary_counts_rates_worst_ratio_and_best_sweep_point(tmp_path):
    rows = [
        _row_for(wind=0.0, seed=1),
        _row_for(wind=0.0, seed=2, position_error_continuous=0.012),
        _row_for(wind=0.3, seed=1, held=False, position_error_continuous=0.02),
        _row_for(wind=0.3, seed=2, error="flight: boom", chain_holds=False),
        _row_for(wind=0.0, seed=1, jerk=10.0, certified_slack=0.08),
        _row_for(wind=0.0, seed=1, jerk=20.0, certified_slack=0.2, held=False),
    ]
    summary = summarize(ResultsTable(tuple(rows)), "c", swept=True)
    assert (summary["flights"], summary["chain_holds"], summary["chain_fails"]) == (6, 3, 2)
    assert summary["errors"] == 1 and summary["errors_by_message"] == {"flight: boom": 1}
    by_wind = summary["by_mission_and_wind"]["m"]
    assert by_wind["0.3"]["chain_hold_rate"] == 0.0 and by_wind["0.3"]["errors"] == 1
    worst = summary["worst_error_bound_ratio"]["position"]
    assert worst["ratio"] == pytest.approx(0.02 / 0.015) and worst["wind"] == 0.3
    # jerk 20 has the largest slack but a chain failed there; jerk 5 failed at wind 0.3.
    best = summary["best_sweep_point"]["m"]
    assert best["jerk"] == 10.0 and best["certified_slack"] == 0.08
    json.dumps(summary, allow_nan=False)

    from drake_codesign.campaign.figures import save_campaign_figures

    written = save_campaign_figures(tmp_path, ResultsTable(tuple(rows)), swept=True)
    assert sorted(p.name for p in written) == [
        "chain_hold_rate.png", "codesign.png", "error_bounds.png",
    ]  # fmt: skip
    assert all(p.stat().st_size > 10_000 for p in written)


def test_table_columns_and_filters():
    table = ResultsTable((_row_for(seed=1), _row_for(seed=2, wind=0.3)))
    assert table.column("seed").tolist() == [1, 2]
    assert table.column("chain_holds").dtype == bool
    assert len(table.where(wind=0.3)) == 1
    with pytest.raises(KeyError):
        table.column("nope")


def test_failed_plan_certificate_and_flight_become_rows():
    mission = fbl_reach_avoid(1)
    nothing = CertificateOutcome("none", None, "certificate: no shipped certificate covers")
    planned = plan_task(mission, nothing)
    row = flight_task(planned, 0.3, 2)
    assert row.error == "certificate: no shipped certificate covers"
    assert (row.mission, row.wind, row.seed, row.chain_holds) == (mission.name, 0.3, 2, False)
    # A certificate that does not cover the limits fails the plan, with the reason.
    paper = Certificate.load(shipped_certificates()["paper"])
    fast = dataclasses.replace(mission, limits=dataclasses.replace(mission.limits, acceleration=3))
    row = flight_task(plan_task(fast, CertificateOutcome("paper", paper)), 0.0, 1)
    assert row.error.startswith("planning: InputError: paper:assumptions.acceleration:")
    assert row.delta_position == paper.delta_position and row.acceleration == 3.0
    # An exception inside the flight is the row's error, with the plan's figures kept.
    broken = PlanOutcome(mission, CertificateOutcome("paper", paper), 0.1, plan="not a plan")
    row = flight_task(broken, 0.0, 1)
    assert row.error.startswith("flight: AttributeError:") and math.isnan(row.planned_robustness)
    assert not row.chain_holds and row.wall_s >= 0


def test_a_task_whose_worker_died_becomes_a_row(tmp_path):
    spec = parse_campaign("missions: [fbl-reach-avoid]\nwind: 0.3", "c.yaml", tmp_path)
    graph = build_graph(spec)

    class DeadFuture:
        def result(self):
            raise RuntimeError("KilledWorker: worker tcp://127.0.0.1:1 died")

    row = _row(DeadFuture(), graph.flights[0], graph)
    assert row.error == "task: RuntimeError: KilledWorker: worker tcp://127.0.0.1:1 died"
    assert row.key == graph.flights[0].key and row.certificate == "flat-map0"


def test_resume_refuses_another_campaigns_folder(tmp_path):
    spec = parse_campaign("missions: [fbl-reach-avoid]\nseeds: 2", "c.yaml", tmp_path)
    CampaignFolder.open(tmp_path / "out", spec, resume=False)
    other = parse_campaign("missions: [fbl-reach-avoid]\nseeds: 3", "c.yaml", tmp_path)
    with pytest.raises(InputError, match="campaign.json:fingerprint: written by another"):
        CampaignFolder.open(tmp_path / "out", other, resume=True)
    assert CampaignFolder.open(tmp_path / "out", spec, resume=True).rows == []


def test_a_cluster_whose_workers_lack_the_package_is_one_line():
    from drake_codesign.campaign.runner import _warm_up_workers

    class Client:
        def run(self, function):
            raise ModuleNotFoundError("No module named 'drake_codesign'")

    with pytest.raises(InputError, match="cannot run drake-codesign: ModuleNotFoundError: No"):
        _warm_up_workers(Client())
