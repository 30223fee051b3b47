"""The synthesize and verify commands: exit codes, files written, bad settings."""

from __future__ import annotations

import json
from dataclasses import replace

import pytest

from drake_codesign.cli import verify as verify_command
from drake_codesign.cli.main import main
from drake_codesign.cli.verify import claim_line
from drake_codesign.control.certificate import Certificate, shipped_certificates
from drake_codesign.control.modes import MODES
from drake_codesign.control.synthesis.assemble import SYNTHESES, is_proof
from drake_codesign.control.synthesis.settings import MODELS, load_settings, settings_from_mapping
from drake_codesign.control.verify import VerifyOptions, verify_certificate
from drake_codesign.errors import InputError


def test_verify_exit_codes(tmp_path, capsys, monkeypatch):
    """The command's exit codes and verdict lines; the sampler's own thoroughness at its
    default sample counts is tests/test_control_verify.py's (here fewer samples, for time)."""
    quick = VerifyOptions(n_boundary=500, n_interior=300, n_adversarial=8, n_optimized=2)
    monkeypatch.setattr(
        verify_command,
        "verify_certificate",
        lambda certificate, **kwargs: verify_certificate(certificate, quick, **kwargs),
    )
    assert main(["verify", str(shipped_certificates()["paper"])]) == 0
    assert "verified" in capsys.readouterr().out
    data = json.loads(shipped_certificates()["paper"].read_text())
    data["eta"] *= 2.0
    broken = tmp_path / "broken.json"
    broken.write_text(json.dumps(data))
    assert main(["verify", str(broken)]) == 1
    assert "NOT VERIFIED" in capsys.readouterr().out
    unreadable = tmp_path / "bad.json"
    unreadable.write_text("{")
    assert main(["verify", str(unreadable)]) == 2
    assert capsys.readouterr().err.startswith(f"error: {unreadable}:")


@pytest.mark.slow
def test_synthesize_writes_a_valid_certificate(tmp_path):
    config = tmp_path / "settings.yaml"
    config.write_text("preset: paper\niterations: 1\n")
    out = tmp_path / "cert.json"
    assert main(["synthesize", "--config", str(config), "--out", str(out)]) == 0
    certificate = Certificate.load(out)
    assert certificate.mode == "paper" and certificate.assumptions.acceleration == 1.0
    assert certificate.proof
    assert main(["verify", str(out)]) == 0


def test_verify_names_the_claim():
    proof = Certificate.load(shipped_certificates()["paper"])
    assert proof.proof and "a proof for the true dynamics" in claim_line(proof)
    numeric = replace(proof, notes={**proof.notes, "proof": False})
    assert "numerically checked only, not a proof" in claim_line(numeric)


@pytest.mark.slow
def test_synthesize_labels_a_hover_model_certificate_not_a_proof(tmp_path, capsys, caplog):
    config = tmp_path / "settings.yaml"
    config.write_text("preset: paper\nmodel: hover\nallowance: 0.25\niterations: 1\n")
    out = tmp_path / "cert.json"
    assert main(["synthesize", "--config", str(config), "--out", str(out)]) == 0
    assert "not a proof" in caplog.text
    certificate = Certificate.load(out)
    assert certificate.notes["proof"] is False and not certificate.proof
    assert main(["verify", str(out)]) == 0
    output = capsys.readouterr().out
    assert "numerically checked only, not a proof" in output
    assert "verified (numerically checked only)" in output


def test_issue_15_2_a_mode_without_preset_takes_its_own_defaults(tmp_path):
    """mode improved, wind 0.6, acceleration 2, jerk 10, no model: the improved preset's
    per-axis model (a proof), not the paper preset's model."""
    config = tmp_path / "settings.yaml"
    config.write_text("mode: improved\nwind: 0.6\nacceleration: 2.0\njerk: 10\n")
    settings = load_settings(config)
    assert settings.model == "axes" and settings.mode == "improved" and is_proof(settings)
    assert settings.wind == 0.6 and settings.acceleration == 2.0 and settings.jerk == 10


def test_issue_15_2_repro_writes_nothing_verify_would_reject(tmp_path, capsys):
    """The issue's exact config: its own (per-axis, proof) model is infeasible at wind 0.6
    in improved mode, so synthesize exits 3 with the reason and writes nothing (it used to
    write a hover-model certificate that verify rejects, with exit 0)."""
    config = tmp_path / "settings.yaml"
    config.write_text("mode: improved\nwind: 0.6\nacceleration: 2.0\njerk: 10\n")
    out = tmp_path / "cert.json"
    assert main(["synthesize", "--config", str(config), "--out", str(out)]) == 3
    assert not out.exists()
    # progress lines (one per step) precede the one error line
    (message,) = [line for line in capsys.readouterr().err.splitlines() if "error" in line]
    assert message.startswith("error: synthesis failed") and "nothing written" in message


def test_a_preset_of_another_mode_is_refused(tmp_path):
    config = tmp_path / "settings.yaml"
    config.write_text("preset: paper\nmode: improved\njerk: 5\n")
    with pytest.raises(InputError, match="mode"):
        load_settings(config)


@pytest.mark.parametrize(
    "text, where",
    [
        ("preset: nope\n", "preset"),
        ("angle_limit: -1\n", "angle_limit"),
        ("colour: red\n", "colour"),
        # were TypeError tracebacks (a list or mapping looked up in the presets or modes)
        ("preset: [paper]\n", "preset"),
        ("preset: {a: 1}\n", "preset"),
        ("mode: [flat]\n", "mode"),
        ("mode: {a: 1}\n", "mode"),
    ],
)
def test_bad_settings_are_one_line_errors(tmp_path, capsys, text, where):
    config = tmp_path / "settings.yaml"
    config.write_text(text)
    assert main(["synthesize", "--config", str(config), "--out", str(tmp_path / "c.json")]) == 2
    message = capsys.readouterr().err.strip()
    assert message.startswith(f"error: {config}:{where}:") and "\n" not in message
    assert not (tmp_path / "c.json").exists()
    with pytest.raises(InputError, match=where):
        load_settings(config)


def test_settings_that_are_not_utf8_are_one_line(tmp_path, capsys):
    """Was a UnicodeDecodeError traceback."""
    config = tmp_path / "settings.yaml"
    config.write_bytes(b"mode: \xff\xfe\n")
    assert main(["synthesize", "--config", str(config), "--out", str(tmp_path / "c.json")]) == 2
    assert capsys.readouterr().err == f"error: {config}:byte 6: not UTF-8 text\n"


@pytest.mark.parametrize("model", ["axes"])
def test_inconsistent_limits_are_one_line_errors(tmp_path, capsys, model):
    """A jerk limit whose feed-forward alone exceeds the rate inputs: exit 2, nothing written."""
    config = tmp_path / "settings.yaml"
    config.write_text(f"preset: improved-map0-calm\nmodel: {model}\njerk: 50\n")
    out = tmp_path / "cert.json"
    assert main(["synthesize", "--config", str(config), "--out", str(out)]) == 2
    # the CLI configures logging on every call: progress lines precede the one error line
    errors = [line for line in capsys.readouterr().err.splitlines() if "error" in line]
    assert len(errors) == 1
    assert errors[0].startswith(f"error: {config}") and "feed-forward" in errors[0]
    assert not out.exists()


@pytest.mark.parametrize("model", ["hover", "taylor"])
def test_improved_mode_has_the_per_axis_model_only(tmp_path, model):
    """The one-ellipsoid improved-mode paths (kept for comparison only) are gone."""
    config = tmp_path / "settings.yaml"
    config.write_text(f"preset: improved-map0-calm\nmodel: {model}\n")
    with pytest.raises(InputError, match="improved mode has the model") as raised:
        load_settings(config)
    assert raised.value.where == "model"


def test_every_model_has_one_synthesis():
    """assemble.SYNTHESES maps every settings model (and every model a mode offers) to its
    synthesis: synthesize_certificate dispatches by that table alone."""
    assert set(SYNTHESES) == set(MODELS)
    assert all(set(mode.models) <= set(MODELS) for mode in MODES.values())


def test_a_setting_of_another_model_is_refused():
    """Degrees belong to model taylor, in_between_bound to sampled: given with another model,
    or carried away from its default by the preset, they are refused, naming the key."""
    with pytest.raises(InputError, match="k_degree: a setting of model taylor only"):
        settings_from_mapping({"preset": "paper", "model": "hover", "k_degree": 1}, "s.yaml")
    carried = {"preset": "flat-rate-map0-wind01-100hz", "model": "axes"}  # s-lemma, sampled
    with pytest.raises(InputError, match="in_between_bound: a setting of model sampled only"):
        settings_from_mapping(carried, "s.yaml")
    assert settings_from_mapping({"preset": "paper", "model": "hover"}, "s.yaml").k_degree == 2


def test_infeasible_synthesis_writes_nothing(tmp_path, capsys):
    """A hover box widened by 2 m/s^2 per axis with |e7|, |e8| <= 0.05: no start is feasible."""
    config = tmp_path / "settings.yaml"
    config.write_text("preset: paper\nmodel: hover\nangle_limit: 0.05\nallowance: 2.0\n")
    out = tmp_path / "cert.json"
    assert main(["synthesize", "--config", str(config), "--out", str(out)]) == 3
    assert "initial step" in capsys.readouterr().err
    assert not out.exists()


def test_the_removed_sector_model_is_refused(tmp_path, capsys):
    """model sector (removed: nothing shipped on it) is one error line naming the file and
    the key, exit 2, nothing written."""
    config = tmp_path / "settings.yaml"
    config.write_text("preset: paper\nmodel: sector\n")
    out = tmp_path / "cert.json"
    assert main(["synthesize", "--config", str(config), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.splitlines() == [f"error: {config}:model: model sector was removed: the "
                                "paper's program, model taylor, is paper mode's proof for the "
                                "true dynamics"]  # fmt: skip
    assert not out.exists()
