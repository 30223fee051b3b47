"""Two links of the flat-rate chain (issue 12, audit findings): the body yaw rate bound
|w_z| <= Omega the certified set assumes is checked on the flight, and a mission whose
segment breaks (where a min-snap plan's snap jumps) are off the control sample grid is
refused before any work."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from drake_codesign import sim
from drake_codesign.cli.main import main
from drake_codesign.control.certificate import Certificate, shipped_certificates
from drake_codesign.errors import InputError
from drake_codesign.mission import builtin_missions, load_mission
from drake_codesign.pipeline import (
    DroneOutcome,
    RunOptions,
    check_segment_grid,
    control_period,
    yaw_rate_limit,
)
from drake_codesign.systems.quadrotor import QuadrotorState
from drake_codesign.systems.rigid_body import set_rigid_body_state

FLAT_RATE = "flat-rate-map0-calm"


def _flat_rate() -> Certificate:
    return Certificate.load(shipped_certificates()[FLAT_RATE])


def _outcome(yaw_rate: float) -> DroneOutcome:
    return DroneOutcome(0.0, 0.0, 0.0, 0.0, 0, 0, max_V_ratio=0.5, max_yaw_rate=yaw_rate)


def test_the_yaw_rate_is_a_tracking_check_of_flat_rate_certificates_only():
    certificate = _flat_rate()
    omega = yaw_rate_limit(certificate)
    assert omega == certificate.notes["rate_law"]["yaw_rate_limit"] > 0
    assert _outcome(0.5 * omega).within(certificate)["yaw_rate"]
    assert not _outcome(1.01 * omega).within(certificate)["yaw_rate"]
    assert not _outcome(math.nan).within(certificate)["yaw_rate"]  # not recorded: not held
    other = Certificate.load(shipped_certificates()["improved-map0-calm"])
    assert yaw_rate_limit(other) is None and "yaw_rate" not in _outcome(1.0).within(other)


def _spinning_start(omega_factor: float):
    """_set_initial_states with every UAV starting at body yaw rate omega_factor * Omega."""
    omega = yaw_rate_limit(_flat_rate())

    def set_states(fleet, mission, context):
        for drone in (d for d in mission.drones if d.name in fleet.uavs):  # as sim's
            plant = fleet.uavs[drone.name].GetSubsystemByName("plant")
            state = QuadrotorState.Zero()
            state.x, state.y, state.z = drone.start
            state.vx, state.vy, state.vz = drone.velocity
            state.psi_dot = omega_factor * omega  # level: psi_dot is the body yaw rate
            set_rigid_body_state(plant, context, state[:])

    return set_states


def test_a_flight_started_above_the_yaw_rate_bound_fails_the_chain_with_exit_4(
    tmp_path, monkeypatch, capsys
):
    monkeypatch.setattr(sim, "_set_initial_states", _spinning_start(3.0))
    out = tmp_path / "out"
    code = main(["run", "fbl-reach-avoid", "--controller", FLAT_RATE, "--no-html",
                 "--out", str(out)])  # fmt: skip
    captured = capsys.readouterr()
    assert code == 4
    report = json.loads((out / "report.json").read_text())
    omega = yaw_rate_limit(_flat_rate())
    assert report["error_bounds"]["yaw_rate"] == omega
    assert report["checked_at_samples_only"] == ["velocity", "attitude", "V", "yaw_rate"]
    for name, checks in report["tracking_checks"].items():
        assert report["max_yaw_rate"][name] == pytest.approx(3.0 * omega, rel=1e-6)
        assert checks["yaw_rate"] is False
    assert report["chain"]["holds"] is False and report["chain"]["tracking_within_bound"] is False
    assert "uav1 yaw_rate" in captured.err and "does not hold" in captured.err
    table = captured.out
    assert f"body yaw rate |w_z| rad/s (bound {omega:.4f}" in table and "-> FAIL" in table


def test_segment_breaks_off_the_control_grid_are_refused_before_any_work(tmp_path, capsys):
    text = Path(builtin_missions()["fbl-reach-avoid"]).read_text()
    old = "planner: {segment_duration: 1.0, sample_period: 0.05,"
    assert old in text
    mission = tmp_path / "offgrid.yaml"
    # 1.005 s is 201 sample periods of 0.005 s (the mission is valid) but 100.5 control periods
    mission.write_text(
        text.replace(old, "planner: {segment_duration: 1.005, sample_period: 0.005,")
    )
    out = tmp_path / "out"
    code = main(["run", str(mission), "--controller", FLAT_RATE, "--no-html", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and "offgrid.yaml" in err and "planner.segment_duration" in err
    assert "Traceback" not in err and not out.exists()
    # the library call refuses it too (before planning), and only for flat-rate certificates
    loaded = load_mission(str(mission))
    with pytest.raises(InputError, match="control periods"):
        check_segment_grid(loaded, _flat_rate(), control_period(RunOptions()))
    check_segment_grid(loaded, Certificate.load(shipped_certificates()["paper"]), 0.01)
    # on the grid: 1.0 s at 0.01 s, and at the e2e claim test's 500 Hz
    shipped = load_mission("fbl-reach-avoid")
    check_segment_grid(shipped, _flat_rate(), control_period(RunOptions()))
    check_segment_grid(shipped, _flat_rate(), control_period(RunOptions(control_period=0.002)))
    with pytest.raises(InputError):
        check_segment_grid(shipped, _flat_rate(), 0.003)
