"""The wind-rate model of the sampled blocks (analysis/research_models/wind_rate.py, issue 12):
the moving set's centre, the exact one-hold map and the disturbance vertices it uses."""

from __future__ import annotations

import numpy as np
import pytest
from research_models.wind_rate import (
    WindRateBlock,
    equilibrium_offset,
    middle_gain,
    pole_gains,
    wind_free_drift,
)
from scipy.linalg import expm

from drake_codesign.control.rate_blocks import rate_blocks
from drake_codesign.control.sampled_checks import box_vertices, hold_map
from drake_codesign.control.synthesis.settings import PRESETS

SETTINGS = PRESETS["flat-rate-map0-wind01-100hz"]


def test_the_offset_of_four_poles_at_minus_lambda_is_6_w_over_lambda_squared():
    x = rate_blocks(SETTINGS)[0]
    for lam in (5.0, 8.0, 12.0):
        G = equilibrium_offset(x, pole_gains(x, [-lam] * 4))
        assert G[0] == pytest.approx(6.0 / lam**2, rel=1e-9)
        assert G[2] == pytest.approx(-1.0 / middle_gain(x), rel=1e-12)
        assert G[1] == pytest.approx(0.0, abs=1e-12) and G[3] == pytest.approx(0.0, abs=1e-12)
        assert pole_gains(x, [-lam] * 4) @ G == pytest.approx(0.0, abs=1e-9)  # no feedback at rest
    z = rate_blocks(SETTINGS)[2]
    Kz = pole_gains(z, [-4.0, -4.0])
    assert Kz @ equilibrium_offset(z, Kz) == pytest.approx(-SETTINGS.mass)  # thrust cancels w


def _held(A, B, K, e0, w0, rate, h):
    """(e(h), w(h)) of de = A e + B K e0 + e_v w, dw = rate (constant): exact (expm)."""
    n = A.shape[0]
    F = np.zeros((n + 2, n + 2))  # state (e, w, 1): dw = rate * 1
    F[:n, :n], F[1, n], F[n, n + 1] = A, 1.0, rate
    F[:n, n + 1] = (B @ K[None, :] @ e0[:, None])[:, 0]
    out = expm(F * h) @ np.concatenate([e0, [w0, 1.0]])
    return out[:n], out[n]


@pytest.mark.parametrize("index", [0, 1, 2])
def test_one_hold_is_exact_and_inside_the_vertex_set(index):
    """From xi_k = e_k - G w_k, one hold at a gain vertex with the feedback held and the
    wind ramping at +-R: xi(h) - M xi_k is r(h) w_k - G om(h) + v(h) with no drift, and lies
    in the box of box vertex + segments the sample-time program uses."""
    block = rate_blocks(SETTINGS)[index]
    K = pole_gains(block, [-6.0, -7.0, -8.0, -9.0][: block.size])
    W, R, h = 0.5, 1.5, 0.01
    wb = WindRateBlock.of(block, K, W, R, wind_free_drift(SETTINGS))
    rng = np.random.default_rng(index)
    for A, B in block.vertex_matrices():
        Ad, Bd = hold_map(A, B, h)
        M = Ad + Bd @ K[None, :]
        vertices = wb.hold_vertices(A, h)
        low, high = (
            np.min([-vertices, vertices], axis=(0, 1)),
            np.max([-vertices, vertices], axis=(0, 1)),
        )
        for _ in range(20):
            xi, w0, rate = (
                rng.normal(size=block.size) * 0.01,
                rng.uniform(-W, W),
                rng.choice([-R, R]),
            )
            e_h, w_h = _held(A, B, K, xi + wb.G * w0, w0, rate, h)
            step = (e_h - wb.G * w_h) - M @ xi
            assert np.all(step >= low - 1e-15) and np.all(step <= high + 1e-15)
            assert w_h == pytest.approx(w0 + rate * h)
        # a constant wind: the step is r(h) w_k exactly (zero at the middle gain)
        e_h, w_h = _held(A, B, K, wb.G * 0.3, 0.3, 0.0, h)
        np.testing.assert_allclose(e_h - wb.G * w_h, wb.offset_rate(A, h) * 0.3, atol=1e-14)
    assert box_vertices(wb.drift_box(h))  # the drift box is well formed
