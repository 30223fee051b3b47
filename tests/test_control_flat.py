"""Flat mode: its coordinates and the exact linear chains its controller gives, checked
against the true trigonometric 8-state model; its certificates at wind 0.5."""

from __future__ import annotations

from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest

from drake_codesign.control import flat
from drake_codesign.control.axis_blocks import axis_blocks, flat_limits
from drake_codesign.control.certificate import (
    Certificate,
    PlanFacts,
    select_certificate,
    shipped_certificates,
)
from drake_codesign.control.coordinates import (
    controller_variables,
    error_derivative,
    error_to_variables,
    evaluate_controller,
)
from drake_codesign.control.dynamics import state_derivative
from drake_codesign.control.modes import MODES
from drake_codesign.control.polynomial import MaxOfPolynomials, SparsePolynomial
from drake_codesign.control.synthesis.assemble import synthesize_certificate
from drake_codesign.control.synthesis.settings import PRESETS, settings_from_mapping
from drake_codesign.control.verify import VerifyOptions, verify_certificate
from drake_codesign.errors import InputError

SAMPLING_ONLY = VerifyOptions(
    n_boundary=1000, n_interior=500, n_adversarial=8, climb_steps=20, n_optimized=0
)


def _references(rng, n: int, a_max: float, j_max: float):
    return rng.uniform(-a_max, a_max, (n, 3)), rng.uniform(-j_max, j_max, (n, 3))


def test_attitude_and_error_are_inverse():
    rng = np.random.default_rng(0)
    a, _ = _references(rng, 1000, 2.0, 5.0)
    phi, theta = rng.uniform(-0.6, 0.6, (2, 1000))
    e7, e8 = flat.error_from_attitude(phi, theta, a, 9.81)
    back = flat.attitude_from_error(e7, e8, a, 9.81)
    np.testing.assert_allclose(back, (phi, theta), atol=1e-12)


def test_zero_error_is_the_reference_attitude():
    """At e7 = e8 = 0 the thrust direction gives a_ref with the vertical reference thrust."""
    rng = np.random.default_rng(1)
    a, _ = _references(rng, 200, 2.0, 5.0)
    phi, theta = flat.attitude_from_error(np.zeros(200), np.zeros(200), a, 9.81)
    direction = np.stack(
        [np.cos(phi) * np.sin(theta), -np.sin(phi), np.cos(phi) * np.cos(theta)], axis=-1
    )
    gamma = a[:, 2] + 9.81
    acceleration = (gamma / direction[:, 2])[:, None] * direction - [0, 0, 9.81]
    np.testing.assert_allclose(acceleration, a, atol=1e-12)


def test_error_derivative_matches_finite_differences_of_the_true_model():
    """The chain-rule attitude rows and the velocity rows against a central difference of
    the flat error along the true 8-state model and a cubic reference."""
    certificate = _certificate(PRESETS["flat-map0"])
    assumptions = certificate.assumptions
    rng = np.random.default_rng(2)
    h = 1e-6
    for _ in range(30):
        state = np.concatenate([rng.normal(0, 1, 6), rng.uniform(-0.4, 0.4, 2)])
        inputs = np.array([rng.uniform(3, 7), *rng.uniform(-1, 1, 2)])
        wind = rng.uniform(-0.5, 0.5, 3)
        p, v, (a, j) = rng.normal(0, 1, 3), rng.normal(0, 1, 3), _references(rng, 1, 1.0, 5.0)
        a, j = a[0], j[0]
        rate = state_derivative(state, inputs, wind, assumptions)

        def error_at(t, state=state, rate=rate, p=p, v=v, a=a, j=j):
            reference = (p + v * t + a * t * t / 2 + j * t**3 / 6, v + a * t + j * t * t / 2)
            return controller_variables(certificate, state + t * rate, *reference, a + j * t, j)[:8]

        numeric = (error_at(h) - error_at(-h)) / (2 * h)
        exact = error_derivative("flat", error_at(0.0), inputs, a, j, wind, assumptions)
        np.testing.assert_allclose(exact, numeric, rtol=1e-6, atol=1e-6)


def test_the_controller_makes_every_axis_an_exact_linear_chain():
    """With the flat controller polynomials, the true dynamics are the chains of
    drake_codesign.control.flat: de4 = gamma_v e8 + (k_t/m) tan(theta) + w_x, ...,
    de7 = v_x, de8 = v_y."""
    s = PRESETS["flat-map0"]
    rng = np.random.default_rng(3)
    K = rng.normal(0, 3, (3, 8))
    certificate = replace(
        _certificate(s), controller=MODES["flat"].controller_polynomials(K, s.assumptions())
    )
    a_s = certificate.assumptions
    n = 5000
    error = rng.normal(0, 0.2, (n, 8))
    error[:, 6:] = rng.uniform(-0.3, 0.3, (n, 2))
    a, j = _references(rng, n, 1.0, 5.0)
    wind = rng.uniform(-0.5, 0.5, (n, 3))
    inputs = evaluate_controller(certificate, error_to_variables(certificate, error, a, j))
    derivative = error_derivative("flat", error, inputs, a, j, wind, a_s)
    phi, theta = flat.attitude_from_error(error[:, 6], error[:, 7], a, a_s.g)
    gamma, feedback = a[:, 2] + a_s.g, error @ K.T
    k_t = feedback[:, 0] / a_s.mass
    np.testing.assert_allclose(derivative[:, :3], error[:, 3:6], atol=1e-12)
    expected_x = gamma * error[:, 7] + k_t * np.tan(theta) + wind[:, 0]
    expected_y = -gamma * error[:, 6] - k_t * np.tan(phi) / np.cos(theta) + wind[:, 1]
    np.testing.assert_allclose(derivative[:, 3], expected_x, atol=1e-9)
    np.testing.assert_allclose(derivative[:, 4], expected_y, atol=1e-9)
    np.testing.assert_allclose(derivative[:, 5], k_t + wind[:, 2], atol=1e-9)
    np.testing.assert_allclose(derivative[:, 6:], feedback[:, 1:], atol=1e-9)


@pytest.mark.parametrize("preset", ["flat-map0", "flat-map1"])
def test_leak_and_input_bounds_hold_on_the_box(preset):
    """Random points with |e7|, |e8| <= alpha (faces included), |k_t| <= kappa and the
    ratio-rate feedback at its limits: the tilt terms stay below T and the inputs inside
    their bounds, as flat_limits claims."""
    s = PRESETS[preset]
    limits = flat_limits(s)
    certificate = _certificate(s)
    rng = np.random.default_rng(4)
    n = 200_000
    error = np.zeros((n, 8))
    error[:, 6:] = rng.uniform(-1, 1, (n, 2)) * s.angle_limit
    error[: n // 2, 6:] = np.sign(error[: n // 2, 6:]) * s.angle_limit
    a, j = _references(rng, n, s.acceleration, s.jerk)
    a[: n // 4] = np.sign(a[: n // 4]) * s.acceleration
    j[: n // 4] = np.sign(j[: n // 4]) * s.jerk
    phi, theta = flat.attitude_from_error(error[:, 6], error[:, 7], a, s.g)
    tilt = max(np.abs(np.tan(theta)).max(), np.abs(np.tan(phi) / np.cos(theta)).max())
    assert tilt <= limits["tilt"] + 1e-12
    # Feedback at +-(its limit) in every output: K e = e3 kappa + e7 limit_x + e8 limit_y.
    K = np.zeros((3, 8))
    K[0, 2], K[1, 0], K[2, 1] = s.thrust_deviation, limits["limit_x"], limits["limit_y"]
    error[:, :3] = np.sign(rng.uniform(-1, 1, (n, 3)))
    controlled = replace(
        certificate, controller=MODES["flat"].controller_polynomials(K, s.assumptions())
    )
    inputs = evaluate_controller(controlled, error_to_variables(controlled, error, a, j))
    assert np.all(inputs >= np.asarray(s.input_lower) - 1e-12)
    assert np.all(inputs <= np.asarray(s.input_upper) + 1e-12)
    assert inputs[:, 0].min() >= limits["thrust_low"] - 1e-12
    assert inputs[:, 0].max() <= limits["thrust_high"] + 1e-12


@pytest.mark.parametrize("preset", ["flat-map0", "flat-map1"])
def test_wind_half_certificates_meet_the_target_and_verify(preset):
    """Issue 4's target: delta_position <= 0.05 m at w_max = 0.5, map0 and map1 limits,
    as a proof (the per-axis chains) that verify's sampling does not refute."""
    s = PRESETS[preset]
    assert s.mode == "flat" and s.wind == 0.5
    certificate, _ = synthesize_certificate(s)
    assert certificate.delta_position <= 0.05
    report = verify_certificate(certificate, SAMPLING_ONLY)
    assert report.passed, "\n".join(report.lines())


@pytest.mark.parametrize("how", ["controller scaled", "axis enlarged", "wind bound too large"])
def test_broken_flat_certificates_fail(how):
    s = PRESETS["flat-map0"]
    certificate, result = synthesize_certificate(s)
    if how == "controller scaled":
        controller = {name: _scaled(p, 0.3) if name != "thrust" else p
                      for name, p in certificate.controller.items()}  # fmt: skip
        broken = replace(certificate, controller=controller)
    elif how == "axis enlarged":
        parts = list(certificate.V.parts)
        parts[0] = _scaled(parts[0], 0.3)
        broken = replace(certificate, V=MaxOfPolynomials(tuple(parts)))
    else:  # designed for wind 0.3, claiming 0.5
        broken, _ = synthesize_certificate(replace(s, wind=0.3))
        broken = replace(broken, assumptions=certificate.assumptions)
    assert not verify_certificate(broken, SAMPLING_ONLY).passed


def test_flat_blocks_are_exact_chains_with_the_leak_bound():
    s = PRESETS["flat-map1"]
    x, y, z = axis_blocks(s)
    T = flat.tilt_ratio_bound(s.acceleration, s.g, s.angle_limit)
    assert x.gains == (s.g - s.acceleration, s.g + s.acceleration)
    assert y.gains == (-(s.g + s.acceleration), -(s.g - s.acceleration))
    assert x.disturbance == y.disturbance == pytest.approx(s.wind + s.thrust_deviation * T / s.mass)
    assert z.disturbance == s.wind and x.input_gain == y.input_gain == 1.0


def test_flat_mode_needs_the_per_axis_model():
    with pytest.raises(InputError, match="model"):
        settings_from_mapping({"preset": "flat-map0", "model": "hover"}, "s.yaml")


def test_flat_variables_are_the_documented_ones():
    assert MODES["flat"].variables[8:] == flat.FLAT_EXTRA_VARIABLES
    assert len(MODES["flat"].variables) == 15


def _certificate(s) -> Certificate:
    certificate, _ = synthesize_certificate(s)
    return certificate


def _scaled(polynomial: SparsePolynomial, factor: float) -> SparsePolynomial:
    return SparsePolynomial(polynomial.exponents, polynomial.coefficients * factor)


@pytest.mark.parametrize(
    "acceleration, wind, expected",
    [(1.0, 0.5, "flat-map0"), (2.0, 0.5, "flat-map1"), (2.0, 0.3, "flat-map1"),
     (1.0, 0.0, "improved-map0-calm"), (2.0, 0.0, "improved-map1-calm")],
)  # fmt: skip
def test_the_main_job_picks_the_flat_certificates_in_wind(acceleration, wind, expected):
    limits = SimpleNamespace(velocity=0.75, acceleration=acceleration, jerk=5.0)
    name, _ = select_certificate(limits, PlanFacts(), wind=wind)
    assert name == expected


@pytest.mark.parametrize("name", ["flat-map0", "flat-map1"])
def test_flat_certificates_claim_their_jerk_bound_and_fail_beyond_it(name):
    """The feed-forward ratio rates grow with the jerk: the certificate must record the jerk
    it was designed for, refuse a mission beyond it, and fail verify if it claimed more."""
    certificate = Certificate.load(shipped_certificates()[name])
    jerk = PRESETS[name].jerk
    assert certificate.assumptions.jerk == jerk
    limits = SimpleNamespace(velocity=0.75, acceleration=PRESETS[name].acceleration, jerk=2 * jerk)
    assert not certificate.covers(limits, PlanFacts())
    assert verify_certificate(certificate, SAMPLING_ONLY).passed
    claims_more = replace(certificate, assumptions=replace(certificate.assumptions, jerk=20.0))
    assert not verify_certificate(claims_more, SAMPLING_ONLY).passed
