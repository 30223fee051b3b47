"""What a certificate's proof covers of a flight (report.json ``certificate.claim`` and
``proof_covers_flight``; the case-study table's ``proof`` column)."""

from __future__ import annotations

from dataclasses import replace

import pytest

from drake_codesign.control.certificate import Certificate, shipped_certificates
from drake_codesign.control.proof_scope import proof_scope


def _shipped(name: str) -> Certificate:
    return Certificate.load(shipped_certificates()[name])


@pytest.mark.parametrize("name", ["paper", "improved-map0-calm", "flat-map0", "flat-map1"])
def test_an_8_state_certificate_does_not_cover_the_rotor_level_flight(name):
    scope = proof_scope(_shipped(name), 0.01)
    assert (scope.claim, scope.covers_flight) == (
        "proof for the 8-state model; the rotor-level flight is checked, not proven",
        False,
    )
    ideal = proof_scope(_shipped(name), 0.01, model="ideal")  # the law is sampled there too
    assert not ideal.covers_flight
    assert ideal.claim == (
        "proof for the 8-state model in continuous time; flown sampled every 0.01 s, "
        "which is checked, not proven"
    )


def test_a_continuous_time_rate_law_leaves_the_sampling_checked_not_proven():
    scope = proof_scope(_shipped("flat-rate-map0-calm"), 0.01)
    assert not scope.covers_flight
    assert scope.claim.endswith("flown sampled every 0.01 s, which is checked, not proven")


@pytest.mark.parametrize("name", ["flat-rate-map0-calm-100hz", "flat-rate-map1-calm-100hz"])
def test_a_proven_hold_covers_the_rotor_level_flight_only(name):
    certificate = _shipped(name)
    scope = proof_scope(certificate, 0.01)
    assert scope.covers_flight
    assert (
        scope.claim == "proof for the rigid body under the rate law sampled and held for <= 0.01 s"
    )
    assert not proof_scope(certificate, 0.01, model="ideal").covers_flight
    assert not proof_scope(certificate, 0.02).covers_flight  # a hold longer than proven


def test_a_certificate_without_a_proof_covers_nothing():
    certificate = _shipped("flat-rate-map0-calm-100hz")
    unproven = replace(certificate, notes={**certificate.notes, "proof": False})
    scope = proof_scope(unproven, 0.01)
    assert (scope.claim, scope.covers_flight) == ("numerically checked, not a proof", False)
