"""Verdicts that say no more than was checked (adversarial audit): what a certificate's
proof covers on a flight, and the claim ``verify`` and ``certificates`` print."""

from __future__ import annotations

import json
from dataclasses import replace

import pytest

from drake_codesign.cli import verify as verify_command
from drake_codesign.cli.main import main
from drake_codesign.control.certificate import Certificate, shipped_certificates
from drake_codesign.control.modes import MODES
from drake_codesign.control.proof_scope import proof_scope
from drake_codesign.control.verify import VerifyOptions, verify_certificate
from drake_codesign.errors import InputError

_PERIOD = 0.01  # s, the default flight computer's


@pytest.mark.parametrize("name", sorted(shipped_certificates()))
def test_a_proof_covers_a_rotor_level_flight_only_when_it_proves_the_hold(name):
    """An 8-state certificate flown on the rotor-level stack, or a continuous-time flat-rate
    law flown sampled, is a proof about another model than the one that flew: the claim
    says the flight is checked, not proven, and report.json's proof_covers_flight is false.
    Only a flat-rate certificate with a proven hold covers the rotor-level flight; the
    8-state model flown as itself is flown under the law sampled, so it is not covered
    either."""
    certificate = Certificate.load(shipped_certificates()[name])
    assert certificate.proof is True
    scope = proof_scope(certificate, _PERIOD)
    proves_hold = (
        MODES[certificate.mode].rigid_body and certificate.assumptions.hold_period is not None
    )
    assert scope.covers_flight is proves_hold
    if not proves_hold:
        assert "checked, not proven" in scope.claim
    assert not proof_scope(certificate, _PERIOD, model="ideal").covers_flight


def test_verify_never_calls_a_sampled_certificate_proven(tmp_path, capsys, monkeypatch):
    """The paper certificate with its u_x gains changed by 2% passes the sampling (the SOS
    proof is about the original controller, and verify cannot re-derive it): the verdict
    says the proof is the file's claim, not "verified (proof)"."""
    quick = VerifyOptions(n_boundary=500, n_interior=300, n_adversarial=8, n_optimized=2)
    monkeypatch.setattr(
        verify_command,
        "verify_certificate",
        lambda certificate, **kwargs: verify_certificate(certificate, quick, **kwargs),
    )
    data = json.loads(shipped_certificates()["paper"].read_text())
    for term in data["controller"]["u_x"]:
        term[1] *= 1.02
    edited = tmp_path / "edited.json"
    edited.write_text(json.dumps(data))
    assert main(["-q", "verify", str(edited)]) == 0
    out = capsys.readouterr().out
    assert "verified (proof)" not in out
    assert out.splitlines()[-1] == verify_command.VERIFIED_PROOF
    assert "does not re-derive the proof" in out


def test_certificates_says_which_rigid_body_proofs_cover_the_100_hz_hold(capsys):
    """The listing's footnote said every flat-rate certificate has its 100 Hz sampling
    checked by simulation only, which is false for the -100hz ones (their hold is proven)."""
    assert main(["certificates"]) == 0
    lines = capsys.readouterr().out.splitlines()
    rows = {line.split()[0]: line for line in lines[1:-1]}
    for name, path in shipped_certificates().items():
        hold = Certificate.load(path).assumptions.hold_period
        assert rows[name].endswith(" s hold") is (hold is not None), rows[name]
        if hold is not None:
            assert rows[name].endswith(f"proof (rigid body) + {hold:g} s hold")
    assert "with the 100 Hz sampling checked by simulation" not in lines[-1]


@pytest.mark.parametrize("out", ["folder", "file/cert.json"])
def test_synthesize_refuses_an_unwritable_out_before_synthesizing(
    tmp_path, capsys, monkeypatch, out
):
    """--out naming a folder (or a path below a file) was found only when the synthesized
    certificate was saved: an OSError traceback after minutes of synthesis."""
    (tmp_path / "folder").mkdir()
    (tmp_path / "file").write_text("x")
    config = tmp_path / "settings.yaml"
    config.write_text("preset: paper\n")

    def never(*args, **kwargs):
        raise AssertionError("synthesized before checking --out")

    monkeypatch.setattr("drake_codesign.cli.synthesize.synthesize_verified", never)
    code = main(["-q", "synthesize", "--config", str(config), "--out", str(tmp_path / out)])
    assert code == 2
    err = capsys.readouterr().err
    assert err.startswith("error: --out: ") and err.count("\n") == 1


def test_plan_refuses_an_out_that_is_a_file_before_planning(tmp_path, capsys, monkeypatch):
    """It planned first (seconds to minutes) and refused the folder only when writing."""
    target = tmp_path / "a-file"
    target.write_text("mine\n")

    def never(*args, **kwargs):
        raise AssertionError("planned before checking --out")

    monkeypatch.setattr("drake_codesign.cli.plan.plan", never)
    assert main(["-q", "plan", "reach-avoid", "--delta", "0", "--out", str(target)]) == 2
    assert capsys.readouterr().err == f"error: {target}: output path exists and is not a folder\n"
    assert target.read_text() == "mine\n"


def test_a_flat_rate_file_without_its_rate_law_names_the_file(tmp_path):
    """The rate law was read only in flight and in verify, named 'certificate', not the file."""
    data = json.loads(shipped_certificates()["flat-rate-map0-calm-100hz"].read_text())
    data["notes"]["rate_law"] = "x"
    path = tmp_path / "no-law.json"
    path.write_text(json.dumps(data))
    with pytest.raises(InputError) as raised:
        Certificate.load(path)
    assert str(raised.value).startswith(f"{path}:notes.rate_law: ")


def test_run_synthesize_never_flies_a_candidate_verify_rejects(tmp_path, capsys, monkeypatch):
    """`synthesize` refused a candidate verify rejects (exit 3), but `run --synthesize` flew
    it unchecked, under its file's proof claim."""
    from types import SimpleNamespace

    import drake_codesign.control.verify as verify_module

    broken = Certificate.load(shipped_certificates()["paper"])
    broken = replace(broken, eta=2.0 * broken.eta)  # its set leaves the delta box
    monkeypatch.setattr(
        "drake_codesign.control.synthesis.assemble.synthesize_certificate",
        lambda settings, progress=None: (broken, SimpleNamespace(wall_time_s=0.0)),
    )
    quick = VerifyOptions(n_boundary=500, n_interior=300, n_adversarial=8, n_optimized=2)
    original = verify_module.verify_certificate
    monkeypatch.setattr(
        verify_module,
        "verify_certificate",
        lambda certificate, **kwargs: original(certificate, quick, **kwargs),
    )
    out = tmp_path / "out"
    assert main(["-q", "run", "reach-avoid", "--synthesize", "--out", str(out)]) == 3
    assert "fails the verify re-check" in capsys.readouterr().err
    assert not out.exists()


def test_a_mission_controller_beyond_its_limits_is_refused_up_front(tmp_path, capsys, monkeypatch):
    """A mission's `controller` key whose certificate does not cover its jerk: run warned that
    the chain's wind link fails (at wind 0, within the assumption), then planned inside the
    output folder's staging and exited 2 there; now one error line before any work."""
    mission = tmp_path / "m.yaml"
    mission.write_text(
        "drones: {uav1: {start: [0, 0, 1]}}\n"
        "regions: {goal: {lower: [0.5, -0.5, 0.5], upper: [1.5, 0.5, 1.5]}}\n"
        "limits: {velocity: 0.75, acceleration: 1.0, jerk: 9.0}\n"
        "controller: improved-map0-calm\n"
        "spec: eventually[0,3] (uav1 in goal)\n"
    )

    def never(*args, **kwargs):
        raise AssertionError("planned with a certificate that does not cover the mission")

    monkeypatch.setattr("drake_codesign.cli.run.run_codesign", never)
    assert main(["-q", "run", str(mission), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err == (
        "error: improved-map0-calm:assumptions.jerk: certificate assumes |jerk| <= 5 per "
        "axis, the mission allows 9\n"
    )
    assert not (tmp_path / "out").exists()


def test_a_new_campaign_never_replaces_a_summary_already_in_its_folder(tmp_path, capsys):
    """Only results.csv was protected: a folder's summary.json, campaign.json or figures
    were silently replaced by a new campaign (without --resume)."""
    campaign = tmp_path / "c.yaml"
    campaign.write_text("missions: [fbl-reach-avoid]\nseeds: 1\n")
    out = tmp_path / "out"
    out.mkdir()
    (out / "summary.json").write_text('{"mine": true}\n')
    assert main(["-q", "campaign", str(campaign), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {out / 'summary.json'}: exists and a new campaign would")
    assert sorted(p.name for p in out.iterdir()) == ["summary.json"]
    assert (out / "summary.json").read_text() == '{"mine": true}\n'


def test_a_certificate_for_another_uav_is_refused_before_planning_naming_its_file(
    tmp_path, capsys, monkeypatch
):
    """A certificate for a 1 kg UAV was found out only in flight, after the plan, and the
    error named 'certificate' instead of the file."""
    data = json.loads(shipped_certificates()["improved-map0-calm"].read_text())
    data["assumptions"]["mass"] = 1.0
    path = tmp_path / "heavy.json"
    path.write_text(json.dumps(data))

    def never(*args, **kwargs):
        raise AssertionError("planned for a certificate of another UAV")

    monkeypatch.setattr("drake_codesign.pipeline.plan_for_certificate", never)
    out = tmp_path / "out"
    assert main(["-q", "run", "fbl-reach-avoid", "--controller", str(path), "--out", str(out)]) == 2
    assert capsys.readouterr().err == (
        f"error: {path}:assumptions.mass: certificate is for mass = 1 kg, the simulated UAV "
        "has 0.5\n"
    )
    assert not out.exists()
