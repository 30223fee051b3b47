"""The chain's rotors link (issue 12): a rotor-level certificate's model keeps every
commanded rotor speed inside the rotors' limits on its set (notes.rotor_budget), so a mixer
clamp on its flight means the flight left the model and the chain fails (exit 4); an
8-state certificate's model commands the rates directly, so its clamps are reported and
the link is "not checked" (never "ok")."""

from __future__ import annotations

import json
from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest

from drake_codesign import sim
from drake_codesign.campaign.tasks import CertificateOutcome, PlanOutcome, result_row
from drake_codesign.cli.main import main
from drake_codesign.cli.run import failed_links, summary_table
from drake_codesign.control.certificate import Certificate, shipped_certificates
from drake_codesign.mission import load_mission
from drake_codesign.pipeline import (
    CodesignResult,
    DroneOutcome,
    fly_and_check,
    mission_certificate,
    plan_for_certificate,
    rotor_level,
)
from drake_codesign.report import build_report
from drake_codesign.systems import flight_computer
from drake_codesign.systems.mixer import mix
from drake_codesign.vehicle import DEFAULT_VEHICLE


def _result(name: str, clamps: int, model: str = "full") -> CodesignResult:
    """A result whose every other link holds: only the mixer clamps vary."""
    certificate = Certificate.load(shipped_certificates()[name])
    drones = {"uav1": DroneOutcome(0.0, 0.0, 0.0, 0.0, 0, clamps, max_V_ratio=0.5,
                                   max_yaw_rate=0.0, max_sample_V_ratio=0.5)}  # fmt: skip
    return CodesignResult(
        mission=None, certificate=certificate, certificate_name=name, margin=0.0,
        plan=SimpleNamespace(robustness_continuous=1.0), simulation=SimpleNamespace(model=model),
        simulated_robustness=1.0, simulated_robustness_sampled=1.0, drones=drones, wind=0.0,
        wind_within_assumption=True,
    )  # fmt: skip


def _links(result: CodesignResult) -> dict[str, str]:
    return {link.label: link.status for link in result.chain_links}


def test_the_rotors_link_is_checked_for_rotor_level_certificates_only():
    assert rotor_level(Certificate.load(shipped_certificates()["flat-rate-map0-calm-100hz"]))
    assert not rotor_level(Certificate.load(shipped_certificates()["improved-map0-calm"]))
    calm = _result("flat-rate-map0-calm-100hz", 0)
    assert calm.chain_holds and _links(calm)["rotors"] == "ok"
    clamped = _result("flat-rate-map0-calm-100hz", 3)
    assert not clamped.chain_holds
    assert [k for k, v in _links(clamped).items() if v != "ok"] == ["rotors"]
    assert failed_links(clamped) == [
        "rotor speeds clamped (uav1 3 mixer samples): the flight left the certificate's "
        "rotor-level model"
    ]
    # an 8-state certificate: clamps are reported, the link is not checked (not "ok")
    for clamps in (0, 3):
        eight = _result("improved-map0-calm", clamps)
        assert eight.chain_holds and _links(eight)["rotors"] == "not checked"
        assert failed_links(eight) == [] and eight.rotors_within_limits == (clamps == 0)
    # a rotor-level certificate on the 8-state model: no rotors flown, nothing to check
    ideal = _result("flat-rate-map0-calm", 0, model="ideal")
    assert _links(ideal)["rotors"] == "not checked" and ideal.chain_holds


@pytest.fixture(scope="module")
def planned():
    """fbl-reach-avoid with the certificate run picks (rotor-level), planned once."""
    mission = load_mission("fbl-reach-avoid")
    name, certificate = mission_certificate(mission)
    margin, plan, _ = plan_for_certificate(mission, certificate, name)
    return mission, name, certificate, margin, plan


def _small_rotors(monkeypatch, max_rotor_speed: float) -> None:
    """The flight computer's mixer with a rotor speed limit below the certificate's, in the
    Python law and in the compiled one (``compiled_law.law_arrays`` holds its limit)."""
    from drake_codesign.systems import compiled_law

    def mixed(wrench, parameters):
        return mix(wrench, replace(parameters, max_rotor_speed=max_rotor_speed))

    arrays = compiled_law.law_arrays

    def compiled_arrays(certificate, parameters, gains):
        return arrays(certificate, replace(parameters, max_rotor_speed=max_rotor_speed), gains)

    monkeypatch.setattr(flight_computer, "mix", mixed)
    monkeypatch.setattr(compiled_law, "law_arrays", compiled_arrays)


def _peak_rotor_speed(result) -> float:
    extra = result.simulation.dense_trace.extra
    return max(float(np.max(v)) for k, v in extra.items() if ".w" in k)


@pytest.mark.parametrize("law", ["python", "compiled"])
def test_a_rotor_level_flight_that_clamps_fails_the_chain_with_exit_4(
    planned, tmp_path, monkeypatch, capsys, law
):
    """With either law flying (``law="auto"`` picks one by the flight's length and by
    whether numba is imported already, so each is forced here)."""
    monkeypatch.setattr(sim, "compiled_law_pays", lambda *args: law == "compiled")
    mission, name, certificate, margin, plan = planned
    assert rotor_level(certificate)
    flown = fly_and_check(mission, certificate, name, margin, plan)
    assert flown.chain_holds and _links(flown)["rotors"] == "ok" and flown.rotors_within_limits
    peak = _peak_rotor_speed(flown)
    assert peak < DEFAULT_VEHICLE.max_rotor_speed
    # rotors a hair weaker than this flight's peak: it clamps there, and only the rotors
    # link fails (the errors stay in the set), so the chain FAILs because of the clamp
    _small_rotors(monkeypatch, 0.999 * peak)
    clamped = fly_and_check(mission, certificate, name, margin, plan)
    assert sum(d.mixer_clamps for d in clamped.drones.values()) > 0
    assert [k for k, v in _links(clamped).items() if v != "ok"] == ["rotors"]
    assert not clamped.chain_holds
    out = tmp_path / "out"
    code = main(["run", "fbl-reach-avoid", "--no-html", "--out", str(out)])
    captured = capsys.readouterr()
    assert code == 4
    assert "rotor speeds clamped" in captured.err and "does not hold" in captured.err
    assert "rotors FAIL" in captured.out and "-> FAIL" in captured.out
    chain = json.loads((out / "report.json").read_text())["chain"]
    assert [k for k, v in chain["links"].items() if v != "ok"] == ["rotors"]
    assert chain["rotors_within_limits"] is False and chain["holds"] is False
    assert summary_table(clamped).count("rotors FAIL") == 1
    # a campaign's results.csv row names the same link, from the same chain_links
    outcome = PlanOutcome(mission, CertificateOutcome(name, certificate), margin, plan)
    row = result_row(clamped, 0.0, 0, 0.0, outcome)
    assert row.failed_links == "rotors" and not row.chain_holds and row.mixer_clamps > 0
    assert build_report(clamped)["chain"]["links"] == chain["links"]


def test_an_8_state_flight_with_clamps_keeps_its_verdict_and_says_rotors_not_checked(
    tmp_path, capsys
):
    """reach-avoid with improved-map0-calm clamps the mixer (20 samples when measured) and
    stays in the certified set: PASS, rotors not checked, the clamps reported."""
    out = tmp_path / "out"
    code = main(["run", "reach-avoid", "--controller", "improved-map0-calm", "--no-html",
                 "--out", str(out)])  # fmt: skip
    table = capsys.readouterr().out
    report = json.loads((out / "report.json").read_text())
    assert sum(report["mixer_clamps"].values()) > 0
    assert code == 0 and report["chain"]["holds"] is True
    assert report["chain"]["links"]["rotors"] == "not checked"
    assert report["chain"]["rotors_within_limits"] is False
    assert set(report["chain"]["links"].values()) == {"ok", "not checked"}
    assert "rotors not checked" in table and "-> PASS" in table
    assert "the improved-mode certificate's model commands the rates directly" in table
