"""Slow: re-synthesizing every shipped certificate reproduces it."""

from __future__ import annotations

import numpy as np
import pytest

from drake_codesign.control.certificate import Certificate, shipped_certificates
from drake_codesign.control.polynomial import polynomial_parts
from drake_codesign.control.synthesis.assemble import synthesize_certificate
from drake_codesign.control.synthesis.settings import PRESETS

#: Shipped certificates the engine does not reproduce (issue 11), with why they stay
#: (empty: flat-map1's pre-engine z block, a near-miss of the old search, was replaced by
#: the engine's with ``z_objective: volume``, see settings.PRESETS).
NOT_REPRODUCED: dict[str, str] = {}


@pytest.mark.slow
@pytest.mark.parametrize(
    "name",
    [
        pytest.param(n, marks=pytest.mark.xfail(strict=True, reason=NOT_REPRODUCED[n]))
        if n in NOT_REPRODUCED
        else n
        for n in sorted(PRESETS)
    ],
)
def test_resynthesis_matches_the_shipped_certificate(name):
    shipped = Certificate.load(shipped_certificates()[name])
    fresh, _ = synthesize_certificate(PRESETS[name])
    assert fresh.assumptions == shipped.assumptions
    for key in ("delta", "delta_position", "delta_velocity", "delta_attitude"):
        assert getattr(fresh, key) == pytest.approx(getattr(shipped, key), rel=0.02), key
    for new, old in zip(polynomial_parts(fresh.V), polynomial_parts(shipped.V), strict=True):
        np.testing.assert_allclose(new.coefficients, old.coefficients, rtol=0.05, atol=1e-3)
