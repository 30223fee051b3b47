"""The sampled-data certificate of the flat-rate law at a 10 ms hold (map0 limits)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from drake_codesign.control.hold_allowance import min_snap_crackle
from drake_codesign.control.rate_axes import law_parameters
from drake_codesign.control.sampled_rate import (
    check_sampled_block,
    effect_box,
    held_errors,
    hold_map,
    synthesize_sampled,
)
from drake_codesign.control.settings import PRESETS

PERIOD = 0.01


@pytest.fixture(scope="module")
def map0():
    base = PRESETS["flat-rate-map0-calm"]
    settings = replace(base, hold_period=PERIOD, crackle=min_snap_crackle(base.snap, 1.0))
    return synthesize_sampled(settings)


def test_hold_map_is_the_matrix_exponential():
    from scipy.linalg import expm

    A = np.array([[0, 1, 0, 0], [0, 0, 9.3, 0], [0, 0, 0, 1], [0, 0, 0, 0.0]])
    B = np.array([[0.0], [0], [0], [1]])
    Ad, Bd = hold_map(A, B, 0.01)
    big = expm(np.block([[A, B], [np.zeros((1, 5))]]) * 0.01)
    assert np.allclose(Ad, big[:4, :4], atol=1e-14)
    assert np.allclose(Bd, big[:4, 4:], atol=1e-14)


def test_map0_has_a_10ms_certificate_and_its_rechecks_pass(map0):
    bounds = map0.error_bounds()
    assert bounds[:3].max() < 0.02  # delta_position of the in-between set, m
    for solution in map0.blocks:
        assert 1.0 <= solution.level < 1.5
        check = check_sampled_block(solution, map0.drift)
        assert check["margin"] >= 0
        assert check["level"] <= solution.level
        limits = dict(solution.block.state_limits)
        for i, bound in limits.items():
            assert solution.extents[i] <= bound  # design bounds hold between samples


def test_a_broken_certificate_fails_the_rechecks(map0):
    x = map0.blocks[0]
    scaled_gain = replace(x, K=1.6 * x.K)
    enlarged = replace(x, P=x.P / 1.5)
    halved = replace(x, level=x.level / 2)
    for broken in (scaled_gain, enlarged, halved):
        check = check_sampled_block(broken, map0.drift)
        assert check["margin"] < 0 or check["level"] > broken.level


def _flights(map0, n, rng):
    """Held flights (n, 21, 10) from points of the sample-time set, references at bounds."""
    s = map0.settings
    h = PERIOD
    e = np.zeros((n, 10))
    for b in map0.blocks:
        u = rng.standard_normal((n, b.block.size))
        u /= np.sqrt(np.einsum("ni,ij,nj->n", u, b.P, u))[:, None]
        on = rng.uniform(size=(n, 1)) < 0.7
        e[:, list(b.block.indices)] = u * np.where(on, 1.0, rng.uniform(0, 1, (n, 1)))
    C = map0.drift.crackle
    keep_a = 1.0 - (s.jerk * h + s.snap * h * h / 2 + C * h**3 / 6) / s.acceleration
    keep_j = 1.0 - (s.snap * h + C * h * h / 2) / s.jerk
    corners = rng.choice([-1.0, 1.0], (n, 3))
    reference = (
        corners * s.acceleration * keep_a,
        rng.choice([-1.0, 1.0], (n, 3)) * s.jerk * keep_j,
        rng.choice([-1.0, 1.0], (n, 3)) * s.snap * (1.0 - C * h / s.snap),
        rng.uniform(-np.pi, np.pi, n),
        rng.choice([-1.0, 1.0, 0.0], n) * law_parameters(s).yaw_rate_limit,
    )
    crackle = rng.choice([-1.0, 1.0], (n, 3)) * C
    return e, reference, held_errors(e, reference, crackle, map0.K, law_parameters(s), h)


def test_one_hold_map_dominates_the_rigid_body_under_the_held_law(map0):
    """e(s) - M(s, gamma_k) e_k stays inside the proven disturbance box at every substep."""
    rng = np.random.default_rng(3)
    e, reference, flights = _flights(map0, 300, rng)
    g = map0.settings.g
    gamma = g + reference[0][:, 2]
    worst_fraction = 0.0
    for b in map0.blocks:
        idx = list(b.block.indices)
        for k in range(1, flights.shape[1]):
            s = PERIOD * k / (flights.shape[1] - 1)
            box = effect_box(b.block, map0.drift, s)
            for i in range(len(e)):
                A, B = b.block.vertex_matrices()[0]
                if b.block.size == 4:
                    A = A.copy()
                    A[1, 2] = gamma[i] if b.block.name == "x" else -gamma[i]
                Ad, Bd = hold_map(A, B, s)
                predicted = (Ad + Bd @ b.K[None, :]) @ e[i, idx]
                residual = np.abs(flights[i, k, idx] - predicted)
                assert np.all(residual <= box), (b.block.name, k, residual, box)
                worst_fraction = max(worst_fraction, float((residual / box).max()))
    assert worst_fraction > 0.05  # the residual is not trivially small against the bound


def test_held_flights_stay_in_the_in_between_set_and_return_to_the_sample_set(map0):
    rng = np.random.default_rng(4)
    e, _reference, flights = _flights(map0, 300, rng)
    for b in map0.blocks:
        idx = list(b.block.indices)
        V = np.einsum("nki,ij,nkj->nk", flights[:, :, idx], b.P, flights[:, :, idx])
        assert V.max() <= b.level
        assert V[:, -1].max() <= 1.0
        assert V[:, 0].max() > 0.99  # flights start on the boundary
