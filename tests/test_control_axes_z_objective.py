"""The z block's objective (settings ``z_objective``): its largest set within the x/y blocks'
extents against its smallest position extent."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from drake_codesign.control.synthesis.assemble import certificate_from_axes
from drake_codesign.control.synthesis.axes import recheck, recheck_within, synthesize_axes, z_caps
from drake_codesign.control.synthesis.settings import PRESETS, settings_from_mapping
from drake_codesign.errors import InputError

LARGEST = PRESETS["flat-map1"]
SMALLEST = replace(LARGEST, z_objective="position")


@pytest.fixture(scope="module")
def results():
    return synthesize_axes(LARGEST), synthesize_axes(SMALLEST)


def test_the_largest_z_set_stays_within_the_xy_extents_and_keeps_the_deltas(results):
    largest, smallest = results
    x, y, z = largest.blocks
    caps = z_caps((x, y))
    assert z.objective == "volume" and smallest.blocks[2].objective == "position"
    assert np.all(z.extents <= np.array(caps))
    assert recheck(z.block, z.P, z.K) >= 0 and recheck_within(z.block, z.P, z.K, caps) >= 0
    # x and y are solved as before: the same blocks in both runs
    for new, old in zip(largest.blocks[:2], smallest.blocks[:2], strict=True):
        np.testing.assert_array_equal(new.P, old.P)
    wide, tight = certificate_from_axes(largest), certificate_from_axes(smallest)
    for key in ("delta", "delta_position", "delta_velocity", "delta_attitude"):
        assert getattr(wide, key) == pytest.approx(getattr(tight, key), rel=1e-9), key
    assert wide.notes["axes"]["z"]["objective"] == "volume"
    # the largest set: more volume than the smallest-position one, and a softer gain
    assert np.linalg.det(z.P) < np.linalg.det(smallest.blocks[2].P)
    assert np.abs(z.K).max() < np.abs(smallest.blocks[2].K).max()


def test_recheck_within_refutes_a_set_past_its_caps(results):
    z = results[0].blocks[2]
    at = tuple(z.extents * (1.0 + 1e-6))
    assert recheck_within(z.block, z.P, z.K, at) >= 0
    assert recheck_within(z.block, z.P / 1.01, z.K, at) < 0  # extents grown by 0.5 %
    assert recheck_within(z.block, z.P, z.K, (0.5 * z.extents[0], 1.0)) < 0


@pytest.mark.parametrize(
    "mapping, message",
    [
        ({"preset": "flat-map1", "z_objective": "area"}, "expected one of"),
        ({"preset": "paper", "z_objective": "volume"}, "model axes"),
        ({"preset": "flat-rate-map0-calm", "z_objective": "volume"}, "model axes"),
    ],
)
def test_z_objective_is_refused_where_it_means_nothing(mapping, message):
    with pytest.raises(InputError, match=f"z_objective.*{message}"):
        settings_from_mapping(mapping, "f.yaml")


def test_z_objective_is_a_setting_of_the_axes_modes():
    assert settings_from_mapping({"preset": "flat-map1"}, "f.yaml").z_objective == "volume"
    chosen = settings_from_mapping({"preset": "flat-map0", "z_objective": "volume"}, "f.yaml")
    assert chosen.z_objective == "volume" and PRESETS["flat-map0"].z_objective == "position"
