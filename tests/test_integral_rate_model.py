"""The integral-action model of the sampled blocks (analysis/research_models/integral_rate.py,
issue 12 screening): the exact one-hold map with the discrete integrator against a
fine-step simulation of the same linear block, and the constant-wind equilibrium at zero
position error."""

from __future__ import annotations

import numpy as np
import pytest
from research_models.integral_rate import (
    IntegralChain,
    IntegralRateBlock,
    integral_offset,
    integral_pole_gains,
)
from research_models.wind_rate import middle_gain, wind_free_drift

from drake_codesign.control.rate_blocks import rate_blocks
from drake_codesign.control.synthesis.settings import PRESETS

SETTINGS = PRESETS["flat-rate-map0-wind01-100hz"]
H = 0.01
POLES = {4: [-6.0, -7.0, -8.0, -9.0, -3.0], 2: [-4.0, -5.0, -2.0]}


def _gains(block):
    return integral_pole_gains(block, POLES[block.size])


def _fine_hold(block, gain, K_x, x0, wind, wind_rate, h=H, steps=20000):
    """x(h) by RK4 with ``steps`` steps of the base chain at ``gain`` with the held law
    u = K e_k + K_i z_k, the wind w(s) = wind + wind_rate s in the velocity row, and then
    the integrator's update z + h e1_k: an independent simulation of the same block."""
    n = block.size
    A, B = np.zeros((n, n)), np.zeros(n)
    A[0, 1] = 1.0
    if n == 2:
        B[1] = gain
    else:
        A[1, 2], A[2, 3], B[3] = gain, 1.0, 1.0
    u = float(K_x @ x0)
    e, dt = x0[:n].astype(float).copy(), h / steps

    def f(s, e):
        d = A @ e + B * u
        d[1] += wind + wind_rate * s
        return d

    for i in range(steps):
        s = i * dt
        k1 = f(s, e)
        k2 = f(s + dt / 2, e + dt / 2 * k1)
        k3 = f(s + dt / 2, e + dt / 2 * k2)
        k4 = f(s + dt, e + dt * k3)
        e = e + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return np.append(e, x0[n] + h * x0[0])


@pytest.mark.parametrize("index", [0, 2])
def test_the_one_hold_map_matches_a_fine_step_simulation(index):
    block = rate_blocks(SETTINGS)[index]
    chain, K_x = IntegralChain(block), _gains(block)
    rng = np.random.default_rng(index)
    for gain in block.gains:
        M = chain.one_hold(K_x, gain, H)
        for _ in range(3):
            x0 = rng.normal(size=chain.size) * np.append(np.full(block.size, 0.05), 0.01)
            np.testing.assert_allclose(
                _fine_hold(block, gain, K_x, x0, 0.0, 0.0), M @ x0, rtol=0, atol=1e-12
            )
    # a different integrator (z updated from the hold's end, h e1_{k+1}) is told apart
    x0 = np.append(np.full(block.size, 0.05), 0.01)
    wrong = M.copy()
    wrong[-1] = H * M[0]
    wrong[-1, -1] += 1.0
    assert np.abs(_fine_hold(block, gain, K_x, x0, 0.0, 0.0) - wrong @ x0).max() > 1e-8


@pytest.mark.parametrize("index", [0, 2])
def test_a_constant_wind_rests_at_zero_position_error(index):
    """At the middle gain the fixed point G w of the hold with the wind on is one: the
    fine simulation from G w stays there, its position entry is 0, the law's feedback is
    0 (x/y) or cancels the wind (z: K_x G = -m); many holds from rest converge to it."""
    block = rate_blocks(SETTINGS)[index]
    chain, K_x = IntegralChain(block), _gains(block)
    G = integral_offset(chain, K_x, H)
    w, gamma = 0.4, middle_gain(block)
    assert G[0] == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(_fine_hold(block, gamma, K_x, G * w, w, 0.0), G * w, atol=1e-12)
    if block.size == 4:
        assert G[2] == pytest.approx(-1.0 / gamma, rel=1e-9)
        assert K_x @ G == pytest.approx(0.0, abs=1e-9)
    else:
        assert K_x @ G == pytest.approx(-SETTINGS.mass, rel=1e-9)
    # the discrete loop with the wind on converges to G w from zero errors
    A0, _ = chain.chain(gamma)
    from drake_codesign.control.sampled_checks import hold_map

    _, wind_effect = hold_map(A0, np.eye(chain.size)[1][:, None], H)
    x = np.zeros(chain.size)
    for _ in range(3000):
        x = chain.one_hold(K_x, gamma, H) @ x + wind_effect[:, 0] * w
    np.testing.assert_allclose(x, G * w, atol=1e-9)
    assert abs(x[0]) < 1e-9  # no steady position error (the law without the integral: 6 w / l^2)


def test_the_hold_vertices_contain_a_ramping_winds_step():
    """From xi_k = x_k - G w_k at a gain vertex, with the wind ramping at +-R, the step
    xi(h) - M xi_k lies in the box of the program's vertices (no drift in this simulation)."""
    block = rate_blocks(SETTINGS)[0]
    K_x = _gains(block)
    W, R = 0.5, 1.5
    wb = IntegralRateBlock.of(block, K_x, W, R, wind_free_drift(SETTINGS))
    rng = np.random.default_rng(7)
    for gain, (A, M) in zip(block.gains, wb.closed_maps(H), strict=True):
        vertices = wb.hold_vertices(A, H)
        high = np.abs(vertices).max(axis=0)
        for _ in range(4):
            xi, w0, rate = rng.normal(size=5) * 0.01, rng.uniform(-W, W), rng.choice([-R, R])
            x_h = _fine_hold(block, gain, K_x, xi + wb.G * w0, w0, rate, steps=2000)
            step = (x_h - wb.G * (w0 + rate * H)) - M @ xi
            assert np.all(np.abs(step) <= high + 1e-12)
        assert vertices[:, -1].any()  # the centre's move G om reaches z
