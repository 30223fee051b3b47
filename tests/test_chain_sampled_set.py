"""The chain checks what a sampled-data certificate's proof assumes (issue 12): its induction
needs the errors the law samples in the sample-time set {V_k <= 1 / c_k} (c_k =
notes.sampled.levels) at every sample instant, the start included; the in-between set
{V <= eta} alone is not enough."""

from __future__ import annotations

import copy
import json
import math
from dataclasses import replace

import numpy as np
import pytest

from drake_codesign import sim
from drake_codesign.cli.main import main
from drake_codesign.control.certificate import Certificate, shipped_certificates
from drake_codesign.control.sample_set import sample_levels, sample_time_ratio
from drake_codesign.errors import InputError
from drake_codesign.pipeline import DroneOutcome, is_sampled_data, sampled_only
from drake_codesign.systems.quadrotor import QuadrotorState
from drake_codesign.systems.rigid_body import set_rigid_body_state

SAMPLED = "flat-rate-map0-calm-100hz"


def _sampled() -> Certificate:
    return Certificate.load(shipped_certificates()[SAMPLED])


def _outcome(sample_ratio: float) -> DroneOutcome:
    return DroneOutcome(0.0, 0.0, 0.0, 0.0, 0, 0, max_V_ratio=0.5, max_yaw_rate=0.0,
                        max_sample_V_ratio=sample_ratio)  # fmt: skip


def test_the_sample_time_set_is_a_tracking_check_of_sampled_data_certificates_only():
    certificate = _sampled()
    assert is_sampled_data(certificate) and sampled_only(certificate)[-1] == "sample_V"
    assert _outcome(0.99).within(certificate)["sample_V"]
    assert not _outcome(1.01).within(certificate)["sample_V"]
    assert not _outcome(math.nan).within(certificate)["sample_V"]  # not recorded: not held
    other = Certificate.load(shipped_certificates()["flat-rate-map0-calm"])
    assert not is_sampled_data(other) and "sample_V" not in _outcome(2.0).within(other)
    assert "sample_V" not in sampled_only(other)


def test_the_ratio_is_c_k_times_each_part_and_finer_than_v():
    certificate = _sampled()
    levels = sample_levels(certificate)
    assert list(levels) == list(certificate.notes["sampled"]["levels"].values())
    assert np.all(levels > 1.0)  # the sample-time set is inside {V <= 1}
    rng = np.random.default_rng(0)
    e = rng.normal(size=(50, 10)) * 1e-3
    parts = np.stack([p(e) for p in certificate.V.parts])
    expected = np.max(levels[:, None] * parts, axis=0)
    np.testing.assert_allclose(sample_time_ratio(certificate, e), expected)
    assert np.all(sample_time_ratio(certificate, e) >= np.asarray(certificate.V(e)))
    assert sample_time_ratio(certificate, np.zeros((1, 10)))[0] == 0.0
    assert sample_time_ratio(Certificate.load(shipped_certificates()["paper"]), e) is None


def test_malformed_levels_are_one_input_error():
    certificate = _sampled()

    def with_levels(levels) -> Certificate:
        notes = copy.deepcopy(certificate.notes)
        notes["sampled"]["levels"] = levels
        return replace(certificate, notes=notes)

    for levels in ({"x": 1.1, "y": -1.0, "z": 1.0}, {"x": 1.1}, [1.1, 1.1, 1.0],
                   {"x": 1.1, "y": math.nan, "z": 1.0}):  # fmt: skip
        with pytest.raises(InputError, match="bad.json:notes.sampled.levels"):
            sample_levels(with_levels(levels), "bad.json")


def _start_ratio() -> float:
    """The start's max_k c_k V_k: halfway between 1 and the z block's level c_z, so outside
    the sample-time set and inside {V <= 1} (V = c_k V_k / c_z for a z error alone)."""
    return (1.0 + float(_sampled().notes["sampled"]["levels"]["z"])) / 2.0


def _z_offset() -> float:
    """The start height error dz with max_k c_k V_k(e3 = dz) = :func:`_start_ratio`."""
    certificate = _sampled()
    e = np.zeros((1, 10))
    e[0, 2] = 1.0
    return math.sqrt(_start_ratio() / float(sample_time_ratio(certificate, e)[0]))


def _offset_start(dz: float):
    """_set_initial_states with every UAV starting dz above its start (at rest, level)."""

    def set_states(fleet, mission, context):
        for drone in (d for d in mission.drones if d.name in fleet.uavs):  # as sim's
            plant = fleet.uavs[drone.name].GetSubsystemByName("plant")
            state = QuadrotorState.Zero()
            state.x, state.y, state.z = drone.start
            state.z += dz
            state.vx, state.vy, state.vz = drone.velocity
            set_rigid_body_state(plant, context, state[:])

    return set_states


def test_a_flight_started_outside_the_sample_time_set_fails_the_chain_with_exit_4(
    tmp_path, monkeypatch, capsys
):
    certificate = _sampled()
    dz = _z_offset()
    e = np.zeros((1, 10))
    e[0, 2] = dz
    assert float(certificate.V(e)[0]) < 1.0  # inside the in-between set: only the new check fails
    monkeypatch.setattr(sim, "_set_initial_states", _offset_start(dz))
    out = tmp_path / "out"
    code = main(["run", "fbl-reach-avoid", "--controller", SAMPLED, "--no-html",
                 "--out", str(out)])  # fmt: skip
    captured = capsys.readouterr()
    assert code == 4
    report = json.loads((out / "report.json").read_text())
    assert report["error_bounds"]["sample_V_ratio"] == 1.0
    assert report["checked_at_samples_only"] == ["velocity", "attitude", "V", "yaw_rate",
                                                 "sample_V"]  # fmt: skip
    for name, checks in report["tracking_checks"].items():
        assert report["max_sample_V_ratio"][name] >= _start_ratio() * (1 - 1e-9) > 1.0
        assert checks["sample_V"] is False
    assert report["chain"]["holds"] is False and report["chain"]["tracking_within_bound"] is False
    assert "uav1 sample_V" in captured.err and "does not hold" in captured.err
    assert "sample-time set max_k c_k V_k (bound 1" in captured.out and "-> FAIL" in captured.out


def test_a_certificate_file_with_malformed_levels_is_refused_before_any_work(tmp_path, capsys):
    data = json.loads(shipped_certificates()[SAMPLED].read_text())
    data["notes"]["sampled"]["levels"]["y"] = -1.0
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    out = tmp_path / "out"
    code = main(["run", "fbl-reach-avoid", "--controller", str(path), "--no-html",
                 "--out", str(out)])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "bad.json:notes.sampled.levels" in err
    assert "Traceback" not in err and not out.exists()
