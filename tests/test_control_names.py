"""Shipped certificates and presets named by their mode; the old names as aliases; the
mode registry as the one place a mode's behaviour is decided."""

from __future__ import annotations

import logging

import pytest
import yaml

from drake_codesign.control.certificate import RENAMED, Certificate, shipped_certificates
from drake_codesign.control.modes import MODES
from drake_codesign.control.synthesis.settings import PRESETS, settings_from_mapping
from drake_codesign.mission import mission_from_data
from drake_codesign.pipeline import load_certificate


def _mode_of_name(name: str) -> str:
    """The longest mode name that ``name`` is, or starts with followed by '-'."""
    modes = [m for m in MODES if name == m or name.startswith(m + "-")]
    return max(modes, key=len) if modes else ""


@pytest.mark.parametrize("name", sorted(shipped_certificates()))
def test_a_shipped_certificate_is_named_for_its_mode(name):
    certificate = Certificate.load(shipped_certificates()[name])
    assert _mode_of_name(name) == certificate.mode
    if name in PRESETS:
        assert PRESETS[name].mode == certificate.mode


def test_every_preset_is_named_for_its_mode():
    for name, settings in PRESETS.items():
        assert _mode_of_name(name) == settings.mode, name


def test_old_names_load_the_renamed_certificate_with_one_notice(caplog):
    for old, new in RENAMED.items():
        assert old not in shipped_certificates() and new in shipped_certificates()
        caplog.clear()
        with caplog.at_level(logging.WARNING):
            certificate = load_certificate(old)
        expected = Certificate.load(shipped_certificates()[new])
        assert certificate.to_json() == expected.to_json()
        notices = [r.getMessage() for r in caplog.records]
        assert len(notices) == 1 and old in notices[0] and new in notices[0]


def test_an_old_preset_name_gives_the_renamed_preset(caplog):
    with caplog.at_level(logging.WARNING):
        settings = settings_from_mapping({"preset": "improved-map1", "wind": 0.3}, "s.yaml")
    assert settings.mode == "flat" and settings.wind == 0.3
    assert settings.acceleration == PRESETS["flat-map1"].acceleration
    assert len(caplog.records) == 1 and "flat-map1" in caplog.records[0].getMessage()


def test_a_mission_naming_an_old_controller_flies_the_renamed_one(caplog):
    text = """
name: m
controller: improved-map0
drones: {uav1: {start: [0, 0, 1]}}
regions: {goal: {lower: [1, 1, 0.5], upper: [2, 2, 1.5]}}
spec: eventually[0,5] (uav1 in goal)
"""
    with caplog.at_level(logging.WARNING):
        mission = mission_from_data(yaml.safe_load(text), "m.yaml")
    assert mission.controller == "flat-map0"
    assert len(caplog.records) == 1


def test_the_mode_objects_agree_with_their_certificates():
    for name, path in shipped_certificates().items():
        certificate = Certificate.load(path)
        mode = MODES[certificate.mode]
        assert tuple(certificate.variables) == mode.variables, name
        assert (certificate.assumptions.jerk is not None) == mode.feeds_forward, name
        assert (certificate.assumptions.snap is not None) == mode.needs_snap, name
