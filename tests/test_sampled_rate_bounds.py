"""The flat-rate model's optional tighter bounds: the thrust leak split and the S-lemma
in-between level (issue 12, wind certificates)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from drake_codesign.control.flat_rate import rotor_budget, thrust_leak
from drake_codesign.control.rate_blocks import law_parameters, rate_blocks
from drake_codesign.control.sampled_checks import _s_lemma_bounds, in_between_level, sampled_drift
from drake_codesign.control.synthesis.settings import PRESETS, settings_from_mapping
from drake_codesign.errors import InputError
from tests.test_sampled_rate import map0  # noqa: F401  (the shipped blocks fixture)


def test_tilt_leak_is_the_bound_the_presets_were_made_with():
    """thrust_leak "tilt" is kappa T / m with the rotor budget's own T, bit for bit (the
    continuous-time presets; the sampled ones use the tighter bounds since issue 12)."""
    for name in ("flat-rate-map0-calm-100hz", "flat-rate-map1-calm-100hz"):
        assert PRESETS[name].thrust_leak == "split"
        assert PRESETS[name].in_between_bound == "s-lemma"
    for name in ("flat-rate-map0-calm", "flat-rate-map1-calm"):
        s = PRESETS[name]
        tilt = rotor_budget(s.acceleration, s.jerk, s.snap, s.angle_limit, s.rate_limit,
                            s.thrust_deviation, law_parameters(s)).tilt  # fmt: skip
        leak, widening = thrust_leak(s.acceleration, s.angle_limit, s.thrust_deviation, s.mass, s.g)
        assert leak == s.thrust_deviation * tilt / s.mass and widening == 0.0
        x = rate_blocks(s)[0]
        assert x.gains == (s.g - s.acceleration, s.g + s.acceleration)


def test_split_leak_bounds_every_admissible_leak():
    """(k_t/m) r_x = (k_t/m) rho_x + (k_t/m) e8: the first part within the disturbance,
    gamma + k_t/m within the widened gain interval, at random admissible values."""
    a, alpha, kappa, m, g = 2.0, 0.2, 0.36, 0.5, 9.81
    leak, widening = thrust_leak(a, alpha, kappa, m, g, "split")
    tilt_leak, _ = thrust_leak(a, alpha, kappa, m, g, "tilt")
    assert leak < tilt_leak and widening == kappa / m
    rng = np.random.default_rng(0)
    n = 20000
    k_t = rng.uniform(-kappa, kappa, n)
    accel = rng.uniform(-a, a, (n, 3))
    gamma = g + accel[:, 2]
    rho_x = accel[:, 0] / gamma
    e8 = rng.uniform(-alpha, alpha, n)
    total = (k_t / m) * (rho_x + e8)
    rest = total - (k_t / m) * e8
    assert np.all(np.abs(rest) <= leak * (1 + 1e-12))
    gain = gamma + k_t / m
    assert np.all((gain >= g - a - widening) & (gain <= g + a + widening))
    s = replace(PRESETS["flat-rate-map1-calm-100hz"], thrust_leak="split")
    x, y, _ = rate_blocks(s)
    w = s.thrust_deviation / s.mass
    assert x.gains == (s.g - s.acceleration - w, s.g + s.acceleration + w)
    assert y.gains == (-(s.g + s.acceleration + w), -(s.g - s.acceleration - w))
    assert sampled_drift(s).max_gain == s.g + s.acceleration + w


def test_the_new_settings_are_validated():
    with pytest.raises(InputError, match="thrust_leak"):
        settings_from_mapping({"preset": "flat-rate-map0-calm", "thrust_leak": "half"}, "f.yaml")
    with pytest.raises(InputError, match="in_between_bound"):
        settings_from_mapping({"preset": "flat-rate-map0-calm", "in_between_bound": "s-lemma"},
                              "f.yaml")  # fmt: skip
    with pytest.raises(InputError, match="thrust_leak"):
        settings_from_mapping({"preset": "flat-map0", "thrust_leak": "split"}, "f.yaml")
    s = settings_from_mapping(
        {"preset": "flat-rate-map0-calm-100hz", "in_between_bound": "s-lemma",
         "thrust_leak": "split"}, "f.yaml")  # fmt: skip
    assert (s.in_between_bound, s.thrust_leak) == ("s-lemma", "split")


def test_s_lemma_bound_is_the_exact_maximum_on_a_circle():
    """In 2-D the maximum of |N y + v|^2 over the unit disk is found by brute force: the
    bound is above it and (the S-lemma is lossless) within 1e-6 of it."""
    rng = np.random.default_rng(1)
    angles = np.linspace(0.0, 2.0 * np.pi, 200001)
    circle = np.stack([np.cos(angles), np.sin(angles)], axis=-1)
    maps = rng.standard_normal((6, 2, 2)) * 0.6 + np.eye(2)
    corners = rng.standard_normal((6, 3, 2)) * 0.2
    bounds = _s_lemma_bounds(maps, corners)
    for j in range(6):
        brute = max(
            float((np.linalg.norm(circle @ maps[j].T + v, axis=-1) ** 2).max()) for v in corners[j]
        )
        assert brute <= bounds[j] <= brute * (1 + 1e-6)
        sigma = np.linalg.norm(maps[j], 2)
        triangle = max((sigma + np.linalg.norm(v)) ** 2 for v in corners[j])
        assert bounds[j] <= triangle * (1 + 1e-12)


def test_s_lemma_bound_holds_in_4d():
    rng = np.random.default_rng(2)
    maps = rng.standard_normal((4, 4, 4)) * 0.3 + np.eye(4)
    corners = rng.standard_normal((4, 8, 4)) * 0.1
    bounds = _s_lemma_bounds(maps, corners)
    y = rng.standard_normal((200000, 4))
    y /= np.linalg.norm(y, axis=-1, keepdims=True)
    for j in range(4):
        sampled = max(float((np.linalg.norm(y @ maps[j].T + v, axis=-1) ** 2).max())
                      for v in corners[j])  # fmt: skip
        assert sampled <= bounds[j]
        assert bounds[j] <= sampled * 1.01  # random points come close to the maximum


def _held_flow_peak(A, held, e0, P, d0, d1, signs, h, steps=400) -> float:
    """max e' P e along de = A e + held + sign(t) (d0 + d1 t) from e0 over [0, h] (RK4;
    the signs switch at the quarters of the hold, on step boundaries)."""
    e, dt, worst = e0.copy(), h / steps, 0.0
    for k in range(steps):
        t = k * dt
        sign = signs[min(int(4 * k / steps), 3)]

        def f(x, tau, sign=sign):
            return A @ x + held + sign * (d0 + d1 * tau)

        k1 = f(e, t)
        k2 = f(e + dt / 2 * k1, t + dt / 2)
        k3 = f(e + dt / 2 * k2, t + dt / 2)
        k4 = f(e + dt * k3, t + dt)
        e = e + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        worst = max(worst, float(e @ P @ e))
    return worst


def test_s_lemma_level_of_the_shipped_blocks_is_tighter_and_holds_on_the_flow(map0):  # noqa: F811
    """The shipped blocks' S-lemma level (the stored one, rounded up) is below the triangle
    bound's, and the exact linear one-hold flow from the sample-time boundary, driven by
    bang-bang disturbances at the drift bound, stays below it at every instant."""
    drift = map0.drift
    h = drift.hold_period
    rng = np.random.default_rng(4)
    for solution in map0.blocks:
        b, P, K = solution.block, solution.P, solution.K
        tight = in_between_level(b, P, K, drift, method="s-lemma")
        assert 1.0 <= tight <= solution.level < in_between_level(b, P, K, drift)
        d0, d1 = drift.rows(b)
        L = np.linalg.cholesky(np.linalg.inv(P))
        worst = 0.0
        for A, B in b.vertex_matrices():
            for _ in range(40):
                u = rng.standard_normal(b.size)
                e0 = L @ (u / np.linalg.norm(u))  # on {e' P e = 1}
                signs = rng.choice([-1.0, 1.0], (4, b.size))  # switches at h/4, h/2, 3h/4
                held = B @ K[None, :] @ e0
                worst = max(worst, _held_flow_peak(A, held, e0, P, d0, d1, signs, h))
        assert 0.9 < worst <= tight  # the flow starts on {V = 1}: the bound is that close
