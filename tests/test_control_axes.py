"""The per-axis model: its bounds against the true dynamics, the synthesis, the file form."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest

from drake_codesign.control.axis_blocks import axis_blocks, recheck, tilt_loss_bound
from drake_codesign.control.certificate import Certificate, certificate_from_json
from drake_codesign.control.coordinates import error_derivative
from drake_codesign.control.dynamics import (
    reference_attitude_rates,
    reference_thrust_attitude,
)
from drake_codesign.control.polynomial import MaxOfPolynomials
from drake_codesign.control.synthesis.assemble import synthesize_certificate
from drake_codesign.control.synthesis.axes import search_axes, synthesize_axes
from drake_codesign.control.synthesis.engine import SynthesisError
from drake_codesign.control.synthesis.lqr_baseline import lqr_axes_baseline
from drake_codesign.control.synthesis.settings import PRESETS
from drake_codesign.errors import InputError

SETTINGS = PRESETS["improved-map0-wind025"]


@pytest.mark.parametrize("beta, alpha", [(0.113, 0.12), (0.25, 0.03), (0.25, 0.3), (0.05, 0.2)])
def test_tilt_loss_bound_covers_dense_sampling_and_is_tight(beta, alpha):
    rng = np.random.default_rng(1)
    p = rng.uniform(-beta, beta, (2, 400_000))
    e = rng.uniform(-alpha, alpha, (2, 400_000))
    # The corners, where the maximum usually is, are sampled too.
    p = np.hstack([p, np.array([[beta, -beta], [beta, beta]])])
    e = np.hstack([e, np.array([[alpha, -alpha], [alpha, -alpha]])])
    sampled = np.abs(np.cos(p[0] + e[0]) * np.cos(p[1] + e[1]) - np.cos(p[0]) * np.cos(p[1]))
    bound = tilt_loss_bound(beta, alpha)
    assert sampled.max() <= bound <= sampled.max() + 1e-3


@pytest.mark.parametrize(
    "preset", ["improved-map0-wind025", "improved-map0-calm", "improved-map1-calm"]
)
def test_block_bounds_contain_the_true_error_dynamics(preset):
    """Random points of the box the blocks assume, random references: every velocity-row
    derivative is gain x state + a term within the disturbance bound, the attitude rows
    are exact."""
    s = PRESETS[preset]
    x, y, z = axis_blocks(s)
    a = s.assumptions()
    rng = np.random.default_rng(2)
    n = 200_000
    error = np.zeros((n, 8))
    error[:, :6] = rng.normal(0, 0.1, (n, 6))
    error[:, 6:] = rng.uniform(-1, 1, (n, 2)) * s.angle_limit
    error[: n // 4, 6:] = np.sign(error[: n // 4, 6:]) * s.angle_limit  # the box's faces
    k = rng.uniform(-1, 1, (n, 3)) * np.array([s.thrust_deviation, 0.5, 0.5])
    a_ref = rng.uniform(-1, 1, (n, 3)) * s.acceleration
    a_ref[: n // 4] = np.sign(a_ref[: n // 4]) * s.acceleration
    j_ref = rng.uniform(-1, 1, (n, 3)) * s.jerk
    wind = rng.choice([-1.0, 1.0], (n, 3)) * s.wind
    f_ref, _, _ = reference_thrust_attitude(a_ref, a)
    phi_rate, theta_rate = reference_attitude_rates(a_ref, j_ref, a)
    inputs = np.stack([f_ref + k[:, 0], s.Ix * phi_rate + k[:, 1], s.Iy * theta_rate + k[:, 2]], 1)
    rate = error_derivative("improved", error, inputs, a_ref, j_ref, wind, a)

    def inside(values, state, block):
        low = np.minimum(block.gains[0] * state, block.gains[1] * state) - block.disturbance
        high = np.maximum(block.gains[0] * state, block.gains[1] * state) + block.disturbance
        return np.all(values >= low - 1e-12) and np.all(values <= high + 1e-12)

    assert inside(rate[:, 3], error[:, 7], x)
    assert inside(rate[:, 4], error[:, 6], y)
    assert inside(rate[:, 5], k[:, 0], z)
    np.testing.assert_allclose(rate[:, 6], k[:, 1] / s.Ix, atol=1e-12)
    np.testing.assert_allclose(rate[:, 7], k[:, 2] / s.Iy, atol=1e-12)
    np.testing.assert_allclose(rate[:, :3], error[:, 3:6], atol=1e-12)


def test_synthesis_gives_three_rechecked_blocks_with_decoupled_gains():
    result = synthesize_axes(SETTINGS)
    assert [b.block.name for b in result.blocks] == ["x", "y", "z"]
    for solution in result.blocks:
        assert recheck(solution.block, solution.P, solution.K) >= 0
        assert solution.margin >= 0
    used = np.abs(result.K) > 0
    assert np.array_equal(np.flatnonzero(used[0]), [2, 5])  # thrust: z block
    assert np.array_equal(np.flatnonzero(used[1]), [1, 4, 6])  # u_x: y block
    assert np.array_equal(np.flatnonzero(used[2]), [0, 3, 7])  # u_y: x block
    bounds = result.error_bounds()
    assert np.all(bounds[6:] <= SETTINGS.angle_limit * (1 + 1e-9))
    assert result.wall_time_s < 60


def test_recheck_refutes_a_scaled_gain():
    result = synthesize_axes(SETTINGS)
    x = result.blocks[0]
    assert recheck(x.block, x.P, 0.2 * x.K) < 0


@pytest.mark.parametrize(
    "P",
    [np.diag([1.0, 1.0, -1.0]), np.zeros((3, 3)), np.full((3, 3), np.nan)],
    ids=["indefinite", "singular", "nan"],
)
def test_recheck_fails_a_matrix_that_is_no_ellipsoid(P):
    """An edited V block (indefinite, singular, NaN) is a failed check (-1), not a
    ValueError from sqrt of a negative (P^-1)_aa or a LinAlgError from inverting it."""
    x_block = axis_blocks(SETTINGS)[0]
    assert recheck(x_block, P, np.array([-1.0, -1.0, -1.0])) == -1.0


def test_infeasible_limits_name_the_axis():
    with pytest.raises(SynthesisError, match="axis"):
        synthesize_axes(replace(SETTINGS, wind=0.6))


def test_certificate_round_trip_keeps_the_max(tmp_path):
    certificate, result = synthesize_certificate(SETTINGS)
    path = tmp_path / "c.json"
    certificate.save(path)
    data = json.loads(path.read_text())
    assert set(data["V"]) == {"max"} and len(data["V"]["max"]) == 3
    loaded = Certificate.load(path)
    assert isinstance(loaded.V, MaxOfPolynomials)
    z = np.random.default_rng(3).normal(0, 0.05, (50, 11))
    np.testing.assert_allclose(loaded.V(z), certificate.V(z))
    assert loaded.delta_position == pytest.approx(certificate.delta_position)
    assert math.isclose(loaded.delta_position, result.error_bounds()[:3].max(), rel_tol=1e-6)


@pytest.mark.parametrize("V", [{"max": []}, {"max": [[[[2] + [0] * 10, "x"]]]}, {"min": []}])
def test_bad_max_form_is_one_input_error(V):
    certificate, _ = synthesize_certificate(SETTINGS)
    data = certificate.to_json()
    data["V"] = V
    with pytest.raises(InputError, match="V"):
        certificate_from_json(data, "c.json")


def test_search_picks_the_smallest_position_bound_and_reports_infeasible_grids():
    grid = ((0.08, 0.12), (0.4, 0.6))
    best, result = search_axes(SETTINGS, *grid)
    bound = result.error_bounds()[:3].max()
    for alpha in grid[0]:
        for kappa in grid[1]:
            try:
                other = synthesize_axes(
                    replace(SETTINGS, angle_limit=alpha, thrust_deviation=kappa)
                )
            except SynthesisError:
                continue
            assert bound <= other.error_bounds()[:3].max() + 1e-12
    assert (best.angle_limit, best.thrust_deviation) in [(a, k) for a in grid[0] for k in grid[1]]
    assert search_axes(replace(SETTINGS, wind=0.6), (0.1,), (0.5,)) is None


@pytest.mark.parametrize(
    "preset", ["improved-map0-wind025", "improved-map0-calm", "improved-map1-calm"]
)
def test_synthesis_beats_the_per_axis_lqr_baseline(preset):
    ours = synthesize_axes(PRESETS[preset]).error_bounds()[:3].max()
    baseline = lqr_axes_baseline(PRESETS[preset])
    assert baseline is None or ours < baseline
