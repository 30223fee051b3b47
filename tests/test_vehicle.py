"""One set of vehicle constants: the plant, the synthesis, the assumptions and the rate law
share QuadrotorConstants."""

from __future__ import annotations

from dataclasses import fields, replace

import pytest

from drake_codesign.control.certificate import Assumptions, Certificate, shipped_certificates
from drake_codesign.control.flat_rate import RateLawParameters, law_from_certificate
from drake_codesign.control.synthesis.settings import SynthesisSettings
from drake_codesign.errors import InputError
from drake_codesign.systems.attitude_loop import RateLaw
from drake_codesign.systems.parameters import QuadrotorParameters
from drake_codesign.vehicle import DEFAULT_VEHICLE, QuadrotorConstants


def test_every_default_is_the_vehicle_constant():
    assert QuadrotorParameters() == DEFAULT_VEHICLE
    law = RateLawParameters()
    assert isinstance(law, QuadrotorConstants)
    for field in fields(QuadrotorConstants):
        assert getattr(law, field.name) == getattr(DEFAULT_VEHICLE, field.name)
    for defaults in (SynthesisSettings(), Assumptions(None, 1.0, None, (0, -1, -1), (9.81, 1, 1))):
        for name in ("mass", "Ix", "Iy", "g"):
            assert getattr(defaults, name) == getattr(DEFAULT_VEHICLE, name)


def test_the_rate_law_json_keeps_its_keys():
    keys = list(RateLawParameters().to_json())
    assert keys[:9] == [f.name for f in fields(QuadrotorConstants)]
    assert keys[9:] == ["yaw_angle_gain", "yaw_rate_gain", "yaw_rate_limit"]
    certificate = Certificate.load(shipped_certificates()["flat-rate-map0-calm"])
    assert law_from_certificate(certificate, "c") == RateLawParameters()


@pytest.mark.parametrize("name", [f.name for f in fields(QuadrotorConstants)])
def test_a_rate_law_for_another_vehicle_is_refused(name):
    certificate = Certificate.load(shipped_certificates()["flat-rate-map0-calm"])
    other = replace(DEFAULT_VEHICLE, **{name: getattr(DEFAULT_VEHICLE, name) * 1.5})
    with pytest.raises(InputError, match=f"notes.rate_law.{name}"):
        RateLaw(certificate, other)
