"""Verdicts that mean exactly what was checked (the verdicts audit): each test failed on
the code before its fix."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import pytest

from drake_codesign.cli.main import main
from drake_codesign.control.certificate import Certificate, shipped_certificates
from drake_codesign.pipeline import wind_failures
from drake_codesign.wind_extremes import WindExtremes

SAMPLED = "flat-rate-map0-calm-100hz"


def _edited(tmp_path, name: str, edit) -> str:
    """A copy of the shipped certificate ``name`` with ``edit(data)`` applied: its path."""
    data = json.loads(Path(shipped_certificates()[name]).read_text())
    edit(data)
    path = tmp_path / f"{name}-edited.json"
    path.write_text(json.dumps(data))
    return str(path)


def _verify(path: str, capsys) -> tuple[int, str]:
    capsys.readouterr()
    code = main(["-q", "verify", str(path)])
    return code, capsys.readouterr().out


def test_verify_checks_a_flat_rate_certificate_against_its_own_rotors(tmp_path, capsys):
    """The budget was recomputed for the default rotors, so a certificate for stronger
    rotors (w_max 1400 rad/s: more torque, the same proof holds) was NOT VERIFIED with
    "notes.rate_law differs"; now it is re-checked for the rotors it states, and says so."""

    def stronger(data):
        data["notes"]["rate_law"]["max_rotor_speed"] = 1400.0

    code, out = _verify(_edited(tmp_path, SAMPLED, stronger), capsys)
    assert code == 0, out
    assert "w_max 1400 rad/s (notes.rate_law)" in out
    assert "differs" not in out


def test_verify_checks_the_thrust_cap_the_certificate_states(tmp_path, capsys):
    """A fixed 9.81 N cap was checked whatever the file said: a certificate whose thrust
    range on its set (up to 5.5 N) exceeds its own 5 N cap was verified."""

    def capped(data):
        data["notes"]["thrust_limit_N"] = 5.0

    code, out = _verify(_edited(tmp_path, SAMPLED, capped), capsys)
    assert code == 1, out
    assert "FAIL rotor budget of the certificate's own vehicle" in out
    assert "thrust cap 5 N" in out and "NOT VERIFIED" in out


def test_verify_of_weaker_rotors_fails_on_its_own_budget_not_on_a_mismatch(tmp_path, capsys):
    """Rotors on a 1.5 m arm give less torque than the set needs: the recomputed budget's
    feedback limit is below the certificate's, a FAIL of the proof re-check itself."""

    def shorter(data):
        data["notes"]["rate_law"]["arm_length"] = 1.5

    code, out = _verify(_edited(tmp_path, SAMPLED, shorter), capsys)
    assert code == 1 and "NOT VERIFIED" in out
    assert "FAIL sampled-data proof" in out and "differs" not in out
    assert "arm 1.5 m" in out


def test_shipped_verify_names_the_vehicle_it_checked(capsys):
    code, out = _verify(shipped_certificates()["paper"], capsys)
    assert code == 0
    assert "vehicle (the certificate's own): m 0.5 kg, Ix 0.2, Iy 0.2 kg m^2, g 9.81" in out


def test_wind_link_names_the_flown_max_when_it_is_what_exceeds():
    """The message named the declared bound ("wind 0.1 m/s^2 beyond the certificate's
    0.1") when the declared bound was within and the flown max beyond."""
    assumptions = replace(
        Certificate.load(shipped_certificates()["flat-rate-map0-wind01-100hz"]).assumptions
    )
    flown = WindExtremes(0.1 + 1e-6, 0.0)
    (line,) = wind_failures(assumptions, 0.1, flown)
    assert line == "flown wind max 0.100001 m/s^2 beyond the certificate's 0.1 (declared 0.1)"
    (line,) = wind_failures(assumptions, 0.3, WindExtremes(0.25, 0.0))
    assert (
        line == "declared wind 0.3 m/s^2 beyond the certificate's 0.1 (flown max 0.25, also beyond)"
    )
    (line,) = wind_failures(assumptions, 0.3, WindExtremes(0.05, 0.0))
    assert line == "declared wind 0.3 m/s^2 beyond the certificate's 0.1 (flown max 0.05)"
    assert wind_failures(assumptions, 0.1, WindExtremes(0.1, 0.0)) == []


def _scaled_gains(factor: float):
    def edit(data):
        for output in ("u_x", "u_y"):
            for term in data["controller"][output]:
                term[1] *= factor

    return edit


def test_run_refuses_a_hand_edited_certificate_verify_refutes(tmp_path, capsys):
    """The shipped 100 Hz certificate with its u_x, u_y gains scaled by 0.7 (verify: FAIL
    sampled-data proof) was flown to "chain ... -> PASS" under the claim "proof for the
    rigid body under the rate law sampled and held" (report.json proof_covers_flight
    true); now run re-checks a file that is not a shipped certificate and refuses it."""
    path = _edited(tmp_path, SAMPLED, _scaled_gains(0.7))
    out = tmp_path / "out"
    capsys.readouterr()
    code = main(["-q", "run", "fbl-reach-avoid", "--controller", path, "--no-html",
                 "--out", str(out)])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1, err
    assert err.startswith(f"error: {path}: verify refutes the certificate: FAIL sampled-data")
    assert not out.exists()


def test_a_copy_of_a_shipped_certificate_is_not_rechecked(tmp_path, monkeypatch):
    from drake_codesign.control import recheck

    copy = Certificate.load(_edited(tmp_path, SAMPLED, lambda data: None))
    assert recheck.is_shipped(copy)
    assert not recheck.is_shipped(Certificate.load(_edited(tmp_path, SAMPLED, _scaled_gains(1.02))))
    monkeypatch.setattr("drake_codesign.control.verify.verify_certificate", None)
    recheck.refuse_refuted(copy, "copy.json")  # no verify call: it would raise TypeError


@pytest.mark.parametrize(
    ("place", "value"),
    [("angle_limit", float("nan")), ("thrust_deviation_N", "0.1"), ("rate_limit_per_s", -1.0)],
)
def test_verify_refuses_a_bad_design_note_in_one_line(tmp_path, capsys, place, value):
    """A NaN notes.angle_limit made the re-check's eigenvalue solver raise: a traceback
    and exit 1, the code of a refuted certificate; a string was read as a number."""

    def edit(data):
        data["notes"][place] = value

    path = _edited(tmp_path, SAMPLED, edit)
    capsys.readouterr()
    assert main(["verify", path]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"error: {path}:notes.{place}: expected")


@pytest.mark.parametrize("place", ["angle_limit_rad", "thrust_deviation_N"])
def test_verify_refuses_an_infinite_design_note_of_a_per_axis_proof(tmp_path, capsys, place):
    """The 8-state re-check read its notes with a check of its own that let inf through: a
    FAIL (exit 1, "reference tilt plus angle limit reaches 90 degrees") for a file whose
    design bound is no number; it is bad input, as for flat-rate's notes."""

    def edit(data):
        data["notes"][place] = float("inf")

    path = _edited(tmp_path, "improved-map0-calm", edit)
    capsys.readouterr()
    assert main(["-q", "verify", path]) == 2
    err = capsys.readouterr().err
    assert err == f"error: {path}:notes.{place}: expected a finite positive number, got inf\n"


def test_verify_rechecks_a_continuous_flat_rate_proof_not_only_samples(tmp_path, capsys):
    """flat-rate-map1-calm with its position gains (u_x on e2, u_y on e1) x 1.05 passed every
    sampled check and was verified; the per-axis vertex conditions it claims fail."""

    def edit(data):
        for output in ("u_x", "u_y"):
            data["controller"][output][0][1] *= 1.05

    code, out = _verify(_edited(tmp_path, "flat-rate-map1-calm", edit), capsys)
    assert code == 1 and "NOT VERIFIED" in out
    failed = [line for line in out.splitlines() if line.startswith("FAIL")]
    assert len(failed) == 1 and failed[0].startswith("FAIL per-axis proof (numpy re-check")
    code, out = _verify(shipped_certificates()["flat-rate-map1-calm"], capsys)
    assert code == 0 and "ok   per-axis proof (numpy re-check" in out


def test_a_proof_does_not_cover_a_flight_whose_wind_broke_its_assumption(tmp_path, capsys):
    """report.json said proof_covers_flight true (the case-study table: "proven") for the
    calm 100 Hz certificate flown in wind 0.05, whose proof assumes no wind."""
    from drake_codesign.control.proof_scope import proof_scope

    certificate = Certificate.load(shipped_certificates()[SAMPLED])
    assert proof_scope(certificate, 0.01).covers_flight
    assert not proof_scope(certificate, 0.01, wind_within=False).covers_flight
    out = tmp_path / "out"
    argv = ["-q", "run", "fbl-reach-avoid", "--controller", SAMPLED, "--wind", "0.05",
            "--no-html", "--out", str(out)]  # fmt: skip
    assert main(argv) == 4
    report = json.loads((out / "report.json").read_text())
    assert report["chain"]["links"]["wind"] == "FAIL"
    assert report["certificate"]["proof_covers_flight"] is False
    assert report["certificate"]["claim"].endswith(
        "the flight's wind broke its assumption: not covered"
    )
    assert "not covered" in capsys.readouterr().out


def test_run_exits_3_when_the_plan_only_reaches_the_margin(tmp_path, monkeypatch, capsys):
    """plan exits 3 unless its robustness EXCEEDS the margin (DESIGN.md: rho > delta); run
    exited 3 only when it fell below, so a plan exactly at the margin went on to the chain."""
    import drake_codesign.cli.run as run_command

    real = run_command.run_codesign

    def at_the_margin(*args, **kwargs):
        result = real(*args, **kwargs)
        return replace(result, margin=result.plan.robustness)

    monkeypatch.setattr(run_command, "run_codesign", at_the_margin)
    argv = ["-q", "run", "fbl-reach-avoid", "--no-html", "--out", str(tmp_path / "out")]
    assert main(argv) == 3
    assert "does not exceed the margin" in capsys.readouterr().err


def test_a_campaign_refuses_a_certificate_file_verify_refutes(tmp_path):
    from drake_codesign.campaign.spec import load_campaign
    from drake_codesign.errors import InputError

    edited = _edited(tmp_path, SAMPLED, _scaled_gains(0.7))
    campaign = tmp_path / "campaign.yaml"
    campaign.write_text(f"missions: [fbl-reach-avoid]\ncontroller: {edited}\n")
    with pytest.raises(InputError, match="verify refutes the certificate: FAIL sampled-data"):
        load_campaign(campaign)
    copy = _edited(tmp_path, "flat-map0", lambda data: None)  # a shipped one's content
    campaign.write_text(f"missions: [fbl-reach-avoid]\ncontroller: {copy}\n")
    assert load_campaign(campaign).certificate is not None


def _quick_report(certificate):
    from drake_codesign.control.verify import VerifyOptions, verify_certificate

    quick = VerifyOptions(n_boundary=200, n_interior=50, n_adversarial=4, climb_steps=5,
                          n_optimized=1, optimizer_iterations=5)  # fmt: skip
    return {c.name: c for c in verify_certificate(certificate, quick).checks}


@pytest.mark.parametrize(
    "name",
    ["improved-map0-calm", "improved-map0-wind025", "improved-map1-calm", "flat-map0", "flat-map1"],
)
def test_verify_rechecks_a_shipped_8_state_per_axis_proof(name):
    from drake_codesign.control.verify_axes import NAME

    check = _quick_report(Certificate.load(shipped_certificates()[name]))[NAME]
    assert check.passed and check.evaluations == 3


def test_verify_refutes_an_improved_certificate_whose_feed_forward_was_edited(tmp_path):
    """improved-map0-calm with every u_x coefficient x 1.02 (its feed-forward 0.2
    phi_ref_rate too, which the proof's blocks assume exact) passed every sampled check and
    was verified."""
    from drake_codesign.control.verify_axes import NAME

    def edit(data):
        for term in data["controller"]["u_x"]:
            term[1] *= 1.02

    checks = _quick_report(Certificate.load(_edited(tmp_path, "improved-map0-calm", edit)))
    assert [name for name, check in checks.items() if not check.passed] == [NAME]
    assert "u_x's feed-forward is not 0.2 phi_ref_rate" in checks[NAME].detail


FLAT_ROLL_GAIN_E7 = [0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 1, 0]
"""The exponents of flat mode's u_x term ``Ix v_x[e7] roll_gain e7`` (v_x's gain on e7)."""


def _scaled_term(output: str, exponents: list[int], factor: float):
    def edit(data):
        (term,) = [term for term in data["controller"][output] if term[0] == exponents]
        term[1] *= factor

    return edit


@pytest.mark.parametrize("name", ["flat-map0", "flat-map1"])
def test_verify_refutes_a_flat_certificate_whose_gain_was_edited(tmp_path, name):
    """flat-map0 / flat-map1 with v_x's gain on e7 x 1.05 (one coefficient of u_x; the
    controller keeps flat mode's form) passed every sampled check and was verified (also
    with verify's default sample counts); the y block's vertex conditions fail (margin
    -0.81 / -0.45). The smallest single-gain edits that break them: 0.13% (flat-map0),
    4e-6 (flat-map1)."""
    from drake_codesign.control.verify_axes import NAME

    edited = _edited(tmp_path, name, _scaled_term("u_x", FLAT_ROLL_GAIN_E7, 1.05))
    checks = _quick_report(Certificate.load(edited))
    assert [name for name, check in checks.items() if not check.passed] == [NAME]
    assert checks[NAME].detail.split(", ")[1].startswith("y -")


def test_verify_refutes_a_flat_controller_not_of_the_linearizing_form(tmp_path):
    """u_y's v_y gain on e8 x 1.05 without its coupling term in u_x (-Ix v_y coupling
    cos2_theta), and u_x's feed-forward x 1.02: the blocks' exact chains assume both."""
    from drake_codesign.control.verify_axes import NAME

    cos2_e8 = [0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0]
    feed_forward = [0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 1, 0]  # roll_gain rate_y
    for edit, why in [
        (_scaled_term("u_y", cos2_e8, 1.05), "u_x's term e8 cos2_theta coupling is 5.09818, "),
        (_scaled_term("u_x", feed_forward, 1.02), "u_x's feed-forward is not -0.2 rate_y "),
    ]:
        checks = _quick_report(Certificate.load(_edited(tmp_path, "flat-map0", edit)))
        assert not checks[NAME].passed and checks[NAME].detail.startswith(why), checks[NAME]


def test_verify_refutes_a_per_axis_certificate_with_a_gain_between_axes(tmp_path):
    """The blocks have no feedback between axes, and the re-check read only each block's
    own gains: improved-map0-calm with u_y (the x block's command) given a gain 1 N m/m on
    e2 (the y axis) passed every check, the numpy re-check too (margin 3e-6), and was
    verified. Flat mode's form of the same edit is refuted as well."""
    from drake_codesign.control.modes import MODES
    from drake_codesign.control.verify_axes import NAME

    def cross_gain(data):
        (term,) = [t for t in data["controller"]["u_y"] if t[0][:8] == [0, 1, 0, 0, 0, 0, 0, 0]]
        term[1] = 1.0

    check = _quick_report(Certificate.load(_edited(tmp_path, "improved-map0-calm", cross_gain)))
    assert not check[NAME].passed and check[NAME].detail.startswith("u_y has a gain 1 on e2")
    from drake_codesign.control.verify_axes import feedback

    flat = Certificate.load(shipped_certificates()["flat-map1"])
    K, _ = feedback(flat)
    K[2, 1] = 0.5
    flat = replace(flat, controller=MODES["flat"].controller_polynomials(K, flat.assumptions))
    check = _quick_report(flat)
    assert not check[NAME].passed and check[NAME].detail.startswith("u_y has a gain 0.5 on e2")


@pytest.mark.parametrize(
    ("name", "proof"),
    [("flat-rate-map0-calm", "per-axis proof"), (SAMPLED, "sampled-data proof")],
)
def test_verify_refutes_a_flat_rate_certificate_with_a_gain_between_axes(tmp_path, name, proof):
    """flat-rate-map0-calm and its 100 Hz sampled-data form with u_y (v_y, the x chain's
    command) given a gain 5 on e2 (the y axis) passed every check, their numpy proof
    re-checks too (each read only its blocks' own gains), and were verified."""

    def cross_gain(data):
        data["controller"]["u_y"].append([[0, 1] + [0] * 8, 5.0])

    checks = _quick_report(Certificate.load(_edited(tmp_path, name, cross_gain)))
    failed = [check for check in checks.values() if not check.passed]
    assert [check.name.split(" (")[0] for check in failed] == [proof]
    assert "u_y has a gain 5 on e2, which its axis block does not contain" in failed[0].detail


def test_verify_refutes_a_per_axis_certificate_whose_v_is_not_one_part_per_block(tmp_path):
    """A fourth part of V on (e1, e2) (a tighter ellipsoid across the x and y blocks) was
    ignored by the re-check: the set it cuts off is not the product the proof is about."""
    from drake_codesign.control.verify_axes import NAME

    def extra_part(data):
        n = len(data["variables"])
        row = [1, 1] + [0] * (n - 2)
        data["V"]["max"].append([[[2] + [0] * (n - 1), 1e3], [[0, 2] + [0] * (n - 2), 1e3],
                                 [row, 10.0]])  # fmt: skip

    check = _quick_report(Certificate.load(_edited(tmp_path, "flat-map1", extra_part)))[NAME]
    assert not check.passed and check.detail == (
        "V has a part on (e1, e2) that is not one block's ellipsoid"
    )


def test_the_verdict_of_an_8_state_per_axis_proof_says_its_conditions_were_rechecked():
    """verify printed "the file claims a proof, not re-derived here" and "the checks above
    can refute the claim, not prove it" after re-checking the per-axis proof's stated
    conditions in numpy: a pass confirms them (only they are re-checked, not the blocks'
    derivation), a FAIL refutes the proof."""
    from drake_codesign.cli import verify as verify_command

    for name in ("flat-map0", "improved-map0-calm"):
        certificate = Certificate.load(shipped_certificates()[name])
        verdict = verify_command.verdict_line(certificate, True)
        assert verdict == verify_command.VERIFIED_CONDITIONS
        assert "(a FAIL refutes the proof, ok confirms those conditions)" in (
            verify_command.claim_line(certificate)
        )
        assert verify_command.verdict_line(certificate, False) == "NOT VERIFIED"
    for name in ("paper", "flat-rate-map0-calm"):  # paper: sampled only; flat-rate: unchanged
        certificate = Certificate.load(shipped_certificates()[name])
        assert verify_command.verdict_line(certificate, True) == verify_command.VERIFIED_PROOF


def test_verify_refuses_a_nonlinear_flat_rate_controller(tmp_path, capsys):
    """The re-checks read K off the controller at unit errors: a u_x term 5 e2^2 was read
    as a changed gain, and flown as written."""

    def edit(data):
        data["controller"]["u_x"].append([[0, 2, 0, 0, 0, 0, 0, 0, 0, 0], 5.0])

    path = _edited(tmp_path, "flat-rate-map0-calm", edit)
    capsys.readouterr()
    assert main(["verify", path]) == 2
    err = capsys.readouterr().err
    assert err == (
        f"error: {path}:controller.u_x: a flat-rate controller is the linear feedback K e; "
        "a term has degree 2\n"
    )


def test_figure_titles_never_call_a_nan_inside_its_bound():
    """Python's max(0.3, nan) is 0.3: a NaN V/eta was titled 'inside the certified set'."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from drake_codesign.viz.flight_figures import _lyapunov_panel

    figure, ax = plt.subplots()
    t = np.linspace(0.0, 1.0, 5)
    colors = {"uav1": "C0", "uav2": "C1"}
    _lyapunov_panel(ax, t, {"uav1": 0.3 * np.ones(5), "uav2": np.full(5, np.nan)}, 1.0, colors)
    assert ax.get_title().endswith("not measured (NaN)")
    ax.clear()
    _lyapunov_panel(ax, t, {"uav1": 0.3 * np.ones(5), "uav2": 0.5 * np.ones(5)}, 1.0, colors)
    assert ax.get_title() == "V / eta: max 0.5 vs 1 (at the samples): inside the certified set"
    plt.close(figure)
