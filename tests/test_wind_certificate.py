"""flat-rate-map0-wind01-100hz: wind 0.1 at map0 with the 100 Hz hold proven (issue 12)."""

from __future__ import annotations

import json

import pytest

from drake_codesign.cli.main import main
from drake_codesign.control.certificate import Certificate, shipped_certificates
from drake_codesign.control.synthesis.settings import PRESETS
from drake_codesign.mission import load_mission
from drake_codesign.pipeline import mission_certificate

NAME = "flat-rate-map0-wind01-100hz"


def test_preset_is_what_the_shipped_certificate_claims():
    settings = PRESETS[NAME]
    shipped = Certificate.load(shipped_certificates()[NAME])
    for key in ("acceleration", "jerk", "snap", "wind", "hold_period", "crackle", "mass"):
        assert getattr(shipped.assumptions, key) == getattr(settings.assumptions(), key), key
    assert shipped.assumptions.wind == 0.1 and shipped.assumptions.hold_period == 0.01
    assert shipped.notes["thrust_leak"] == "split" == settings.thrust_leak
    assert shipped.notes["sampled"]["in_between_bound"] == "s-lemma" == settings.in_between_bound
    assert max(shipped.notes["sampled"]["levels"].values()) < 1.01
    # fbl-reach-avoid's plan has robustness 0.076 m; the margin is 2 delta_position
    assert 2 * shipped.delta_position < 0.072


def test_run_picks_it_for_map0_in_wind_up_to_01_only():
    mission = load_mission("fbl-reach-avoid")
    assert mission_certificate(mission, wind=0.1)[0] == NAME
    assert mission_certificate(mission, wind=0.05)[0] == NAME
    assert mission_certificate(mission)[0] == "flat-rate-map0-calm-100hz"  # smaller bound
    # no flat-rate certificate covers wind 0.5 (docs/DESIGN.md): the 8-state one flies
    assert mission_certificate(mission, wind=0.5)[0] == "flat-map0"
    assert mission_certificate(load_mission("fbl-multi-mission"), wind=0.1)[0] != NAME


@pytest.mark.slow
def test_verify_says_proof(capsys):
    from drake_codesign.cli.verify import VERIFIED_PROOF

    assert main(["verify", str(shipped_certificates()[NAME])]) == 0
    assert capsys.readouterr().out.splitlines()[-1] == VERIFIED_PROOF


def test_windy_run_holds_every_bound_without_a_clamp(tmp_path):
    """run fbl-reach-avoid --wind 0.1 --seed 2 (about 15 s): exit 0, chain PASS, every
    group's flown maximum inside its bound, zero mixer clamps, zero saturation events."""
    out = tmp_path / "run"
    assert main(["-q", "run", "fbl-reach-avoid", "--wind", "0.1", "--seed", "2",
                 "--no-html", "--out", str(out)]) == 0  # fmt: skip
    report = json.loads((out / "report.json").read_text())
    assert report["certificate"]["name"] == NAME
    assert report["chain"]["holds"] is True and all(report["chain"].values())
    bounds = report["error_bounds"]
    for drone, errors in report["max_tracking_error"].items():
        for group in ("position", "velocity", "attitude"):
            assert 0.0 < errors[group] <= bounds[group], (drone, group)
        assert report["max_V_ratio"][drone] <= 1.0
        assert report["max_sample_V_ratio"][drone] <= 1.0
        assert report["mixer_clamps"][drone] == 0
        assert report["saturation_events"][drone] == 0
        assert all(report["tracking_checks"][drone].values())


def test_a_bad_thrust_leak_note_is_one_input_error():
    from dataclasses import replace

    from drake_codesign.control.verify_rate import verify_flat_rate
    from drake_codesign.errors import InputError

    shipped = Certificate.load(shipped_certificates()[NAME])
    broken = replace(shipped, notes={**shipped.notes, "thrust_leak": "half"})
    with pytest.raises(InputError, match="notes.thrust_leak"):
        verify_flat_rate(broken, source="c.json")
