"""``drake-codesign run``: outputs, report fields, and bad input that leaves nothing behind."""

from __future__ import annotations

import json
import os
import stat
import subprocess
import sys

import numpy as np
import pytest

from drake_codesign.cli.main import main
from drake_codesign.control.certificate import Certificate, shipped_certificates
from drake_codesign.trace import read_trace

REPORT_FIELDS = {
    "mission", "delta", "delta_position", "epsilon", "planned_robustness",
    "planned_robustness_continuous", "simulated_robustness", "max_tracking_error",
    "satisfied", "times_s", "solvers", "versions",
}  # fmt: skip


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "out"
    assert main(["-q", "run", "fbl-reach-avoid", "--out", str(out)]) == 0
    return out


def test_run_writes_every_output(run_folder, capsys):
    names = {p.name for p in run_folder.iterdir()}
    assert {"plan.csv", "sim.csv", "sim_dense.csv", "report.json", "replay.html"} <= names
    assert any(n.endswith(".png") for n in names)
    umask = os.umask(0o022)
    os.umask(umask)
    for path in run_folder.iterdir():  # ordinary files, not mkstemp's private 0600
        assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~umask, path.name
    assert not [n for n in os.listdir(run_folder.parent) if ".partial-" in n]


def test_report_has_the_design_fields(run_folder):
    report = json.loads((run_folder / "report.json").read_text())
    assert set(report) >= REPORT_FIELDS
    assert set(report["versions"]) == {"drake", "numpy", "drake_codesign"}
    assert set(report["times_s"]) >= {"synthesis", "planning", "simulation"}
    for errors in report["max_tracking_error"].values():
        assert set(errors) == {"position", "velocity", "attitude"}
        assert errors["position"] <= report["delta_position"]
    assert report["satisfied"] is True
    assert report["chain"]["holds"] is True


def test_report_has_every_group_against_its_bound_and_max_V_ratio(run_folder):
    """Issue 12.1: report.json has max_V_ratio per UAV, every group's bound and check, and
    says which are checked at the dense samples only."""
    report = json.loads((run_folder / "report.json").read_text())
    certificate = Certificate.load(shipped_certificates()[report["certificate"]["name"]])
    assert certificate.mode == "flat-rate"  # its set also assumes |w_z| <= Omega
    omega = certificate.notes["rate_law"]["yaw_rate_limit"]
    # a sampled-data certificate (the default, flat-rate-map0-calm-100hz) also has its
    # sample-time set checked at the control samples
    sampled = {"sample_V"} if "sampled" in certificate.notes else set()
    assert report["error_bounds"] == {
        "position": certificate.delta_position,
        "velocity": certificate.delta_velocity,
        "attitude": certificate.delta_attitude,
        "V_ratio": 1.0,
        "yaw_rate": omega,
        **({"sample_V_ratio": 1.0} if sampled else {}),
    }
    assert (
        set(report["checked_at_samples_only"])
        == {"velocity", "attitude", "V", "yaw_rate"} | sampled
    )
    assert ("max_sample_V_ratio" in report) == bool(sampled)
    for name, errors in report["max_tracking_error"].items():
        assert 0.0 < report["max_V_ratio"][name] <= 1.0
        assert 0.0 < report["max_yaw_rate"][name] <= omega
        if sampled:
            assert 0.0 < report["max_sample_V_ratio"][name] <= 1.0
        checks = report["tracking_checks"][name]
        assert checks == {
            "position": True, "velocity": True, "attitude": True, "V": True, "yaw_rate": True,
            **dict.fromkeys(sampled, True),
        }  # fmt: skip
        assert errors["attitude"] <= certificate.delta_attitude
        assert errors["velocity"] <= certificate.delta_velocity


def test_report_says_what_the_certificate_proof_covers(run_folder):
    """The claim of run's first line is in report.json, with whether the proof is about the
    model that flew: the default flat-rate-map0-calm-100hz proves the 100 Hz hold."""
    report = json.loads((run_folder / "report.json").read_text())
    claim = report["certificate"]
    assert claim["name"] == "flat-rate-map0-calm-100hz"
    assert claim["proof"] is True and claim["proof_covers_flight"] is True
    assert (
        claim["claim"]
        == "proof for the rigid body under the rate law sampled and held for <= 0.01 s"
    )


@pytest.mark.parametrize(
    "trace, field", [("sim_dense.csv", "simulated_robustness"),
                     ("sim.csv", "simulated_robustness_sampled")],
)  # fmt: skip
def test_run_output_checks_with_the_check_command(run_folder, capsys, trace, field):
    capsys.readouterr()
    code = main(["check", "--mission", "fbl-reach-avoid", "--trace", str(run_folder / trace),
                 "--json"])  # fmt: skip
    assert code == 0
    result = json.loads(capsys.readouterr().out)
    report = json.loads((run_folder / "report.json").read_text())
    assert result["robustness"] == pytest.approx(report[field], abs=1e-9)


def test_sim_csv_is_the_dense_log_at_the_mission_sample_period(run_folder):
    sampled = read_trace(run_folder / "sim.csv")
    dense = read_trace(run_folder / "sim_dense.csv")
    report = json.loads((run_folder / "report.json").read_text())
    assert sampled.sample_period == pytest.approx(0.05)
    assert (
        dense.sample_period == pytest.approx(report["dense_sample_period"]) == pytest.approx(0.01)
    )
    np.testing.assert_allclose(dense.states[:, ::5, 0:6], sampled.states[:, :, 0:6], atol=1e-9)
    for name, bound in report["tracking_error_bound"].items():
        assert report["max_tracking_error"][name]["position"] <= bound <= report["delta_position"]


def _one_line_exit_2(capsys, argv, needle):
    capsys.readouterr()
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1 and needle in err, err


def test_unknown_mission(tmp_path, capsys):
    out = tmp_path / "out"
    _one_line_exit_2(capsys, ["run", "no-such-mission", "--out", str(out)], "no-such-mission")
    assert not out.exists()


def test_broken_mission_file(tmp_path, capsys):
    mission = tmp_path / "broken.yaml"
    mission.write_text("drones: [1, 2\n")
    out = tmp_path / "out"
    _one_line_exit_2(capsys, ["run", str(mission), "--out", str(out)], "broken.yaml")
    assert not out.exists()


def test_certificate_for_weaker_limits_is_refused(tmp_path, capsys):
    certificate = Certificate.load(shipped_certificates()["flat-map0"])
    weaker = tmp_path / "weak.json"
    data = certificate.to_json()
    data["assumptions"]["acceleration"] = 0.5
    weaker.write_text(json.dumps(data))
    out = tmp_path / "out"
    (out).mkdir()
    (out / "keep.txt").write_text("mine")
    argv = ["run", "fbl-reach-avoid", "--controller", str(weaker), "--out", str(out)]
    _one_line_exit_2(capsys, argv, "acceleration")
    assert [p.name for p in out.iterdir()] == ["keep.txt"]


def test_unwritable_output_folder(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    _one_line_exit_2(capsys, ["run", "fbl-reach-avoid", "--out", str(blocker / "out")], "file")
    assert blocker.read_text() == "not a folder"


def test_negative_seed(tmp_path, capsys):
    out = tmp_path / "out"
    argv = ["run", "fbl-reach-avoid", "--wind", "0.1", "--seed", "-1", "--out", str(out)]
    _one_line_exit_2(capsys, argv, "--seed: expected a non-negative integer, got -1")
    assert not out.exists()


def test_quiet_run_prints_nothing_on_stderr(tmp_path):
    """With -q not even Drake's own messages (Meshcat's "listening for connections") appear."""
    result = subprocess.run(
        [sys.executable, "-m", "drake_codesign.cli.main", "-q", "run", "fbl-reach-avoid",
         "--out", str(tmp_path / "out")],
        capture_output=True, text=True, check=False, timeout=300,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert (tmp_path / "out" / "replay.html").is_file()
    assert result.stderr == ""
    assert result.stdout.startswith("mission fbl-reach-avoid")


def test_run_synthesize_resynthesizes_the_default_certificate(tmp_path):
    """--synthesize re-runs the default certificate's preset end to end: for map0 calm the
    sampled-data flat-rate one, a rotor-level certificate whose proof covers the flown stack
    (issue 12: chain PASS, every group inside its bound, zero clamps, zero saturation)."""
    out = tmp_path / "out"
    assert (
        main(["-q", "run", "fbl-reach-avoid", "--synthesize", "--no-html", "--out", str(out)]) == 0
    )
    report = json.loads((out / "report.json").read_text())
    shipped = Certificate.load(shipped_certificates()["flat-rate-map0-calm-100hz"])
    assert report["delta_position"] == pytest.approx(shipped.delta_position, rel=0.02)
    assert report["times_s"]["synthesis"] > 0  # recorded (its speed is analysis/bench_sos.py's)
    assert report["satisfied"]
    assert report["certificate"]["mode"] == "flat-rate"
    assert report["certificate"]["proof_covers_flight"] is True
    assert report["chain"]["holds"] is True
    assert set(report["chain"]["links"].values()) == {"ok"}  # the rotors link included
    assert all(all(checks.values()) for checks in report["tracking_checks"].values())
    assert set(report["mixer_clamps"].values()) == set(report["saturation_events"].values()) == {0}
