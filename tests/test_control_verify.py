"""verify() passes on the shipped certificates, fails on broken ones; closed-loop checks."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from drake_codesign.control.certificate import Certificate, shipped_certificates
from drake_codesign.control.coordinates import (
    controller_inputs,
    error_derivative,
    error_to_variables,
    evaluate_controller,
)
from drake_codesign.control.dynamics import (
    reference_attitude_rates,
    reference_thrust_attitude,
)
from drake_codesign.control.polynomial import (
    MaxOfPolynomials,
    SparsePolynomial,
    polynomial_parts,
)
from drake_codesign.control.verify import VerifyOptions, verify_certificate

FAST = VerifyOptions(
    n_boundary=1500,
    n_interior=800,
    n_adversarial=16,
    climb_steps=60,
    n_optimized=4,
    optimizer_iterations=40,
)
SAMPLING_ONLY = VerifyOptions(
    n_boundary=1000, n_interior=500, n_adversarial=8, climb_steps=20, n_optimized=0
)
SHIPPED = sorted(shipped_certificates())
#: The certificates of the 8-state model (flat-rate ones are about the rigid body: their
#: closed-loop and hover checks are in test_control_flat_rate.py, test_audit_flat_rate.py).
SHIPPED_8_STATE = [n for n in SHIPPED if not n.startswith("flat-rate-")]


def _load(name: str) -> Certificate:
    return Certificate.load(shipped_certificates()[name])


def test_the_team_certificates_are_shipped():
    expected = {"paper", "flat-map0", "improved-map0-wind025", "improved-map0-calm"}
    assert expected | {"flat-map1", "improved-map1-calm"} <= set(SHIPPED)


@pytest.mark.parametrize(
    "name",
    ["flat-map0", "flat-map1", "improved-map0-wind025", "improved-map0-calm",
     "improved-map1-calm"],
)  # fmt: skip
def test_per_axis_certificates_claim_a_proof(name):
    c = _load(name)
    assert isinstance(c.V, MaxOfPolynomials) and len(c.V.parts) == 3
    assert c.notes["soundness"].startswith("proof for the true trigonometric dynamics")


def test_one_broken_axis_fails():
    """Enlarging the z ellipsoid alone (the other two intact) is caught."""
    c = _load("improved-map0-wind025")
    parts = list(c.V.parts)
    parts[2] = _scaled(parts[2], 0.05)
    report = verify_certificate(replace(c, V=MaxOfPolynomials(tuple(parts))), SAMPLING_ONLY)
    assert not report.passed


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_certificate_verifies(name):
    report = verify_certificate(_load(name), FAST)
    assert report.passed, "\n".join(report.lines())


def _scaled(polynomial: SparsePolynomial, factor: float) -> SparsePolynomial:
    return SparsePolynomial(polynomial.exponents, polynomial.coefficients * factor)


def _broken(certificate: Certificate, how: str) -> Certificate:
    if how == "eta too large":
        return replace(certificate, eta=certificate.eta * 1.5)
    if how == "perturbed V":
        rng = np.random.default_rng(0)
        parts = tuple(
            SparsePolynomial(
                part.exponents,
                part.coefficients * (1.0 + 0.3 * rng.standard_normal(len(part.coefficients))),
            )
            for part in polynomial_parts(certificate.V)
        )
        V = parts[0] if isinstance(certificate.V, SparsePolynomial) else MaxOfPolynomials(parts)
        return replace(certificate, V=V)
    if how == "controller scaled":
        controller = dict(certificate.controller)
        for name in ("u_x", "u_y"):
            controller[name] = _scaled(controller[name], 0.25)
        return replace(certificate, controller=controller)
    raise ValueError(how)


@pytest.mark.parametrize("how", ["eta too large", "perturbed V", "controller scaled"])
@pytest.mark.parametrize("name", ["paper", "improved-map0-calm"])
def test_broken_certificate_fails(name, how):
    report = verify_certificate(_broken(_load(name), how), SAMPLING_ONLY)
    assert not report.passed


def _worst_inputs(certificate, error, a, j):
    z = error_to_variables(certificate, error, a, j)
    return evaluate_controller(certificate, z)


@pytest.mark.parametrize("name", SHIPPED_8_STATE)
def test_closed_loop_with_bang_bang_disturbances_stays_in_the_set(name):
    """RK4 from random set points; the disturbance maximizes dV/dt at every step."""
    c = _load(name)
    assumptions = c.assumptions
    rng = np.random.default_rng(5)
    n, dt, steps = 10, 2e-3, 500
    directions = rng.standard_normal((n, 8))
    pad = np.zeros((n, len(c.variables) - 8))
    radius = np.sqrt(c.eta / np.asarray(c.V(np.hstack([directions, pad]))))
    error = directions * radius[:, None] * rng.uniform(0.3, 1.0, (n, 1))
    a_max, w_max = assumptions.acceleration, assumptions.wind
    frequency = (assumptions.jerk or 0.0) / max(a_max, 1e-9)
    phase = rng.uniform(0, 2 * np.pi, (n, 3))

    def derivative(e, t):
        gradient = c.V.gradient(np.hstack([e, pad]))[:, 3:6]
        if c.mode == "paper":  # the planned acceleration is the worst-case disturbance
            a, j = -a_max * np.sign(gradient), np.zeros((n, 3))
        else:  # a smooth plan within |a| <= a_max, |j| <= j_max; wind is the bang-bang part
            a = a_max * np.sin(frequency * t + phase)
            j = a_max * frequency * np.cos(frequency * t + phase)
        wind = w_max * np.sign(gradient)
        inputs = _worst_inputs(c, e, a, j)
        return error_derivative(c.mode, e, inputs, a, j, wind, assumptions), inputs

    lower, upper = np.asarray(assumptions.input_lower), np.asarray(assumptions.input_upper)
    worst_level = 0.0
    for step in range(steps):
        t = step * dt
        k1, inputs = derivative(error, t)
        assert np.all(inputs >= lower) and np.all(inputs <= upper)
        k2, _ = derivative(error + dt / 2 * k1, t + dt / 2)
        k3, _ = derivative(error + dt / 2 * k2, t + dt / 2)
        k4, _ = derivative(error + dt * k3, t + dt)
        error = error + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        worst_level = max(worst_level, float(np.max(c.V(np.hstack([error, pad])))))
    assert worst_level <= c.eta * (1 + 1e-6)
    assert np.abs(error[:, :3]).max() <= c.delta_position


@pytest.mark.parametrize("name", SHIPPED_8_STATE)
def test_zero_error_on_a_hover_reference_gives_hover_inputs(name):
    c = _load(name)
    state = np.array([1.0, 2.0, 3.0, 0.1, -0.2, 0.3, 0.0, 0.0])
    zero = np.zeros(3)
    inputs = controller_inputs(c, state, state[:3], state[3:6], zero, zero)
    np.testing.assert_allclose(inputs, [c.assumptions.mass * c.assumptions.g, 0, 0], atol=1e-12)


def test_improved_inputs_follow_the_reference_feedforward():
    """On the reference (e = 0) the improved controller outputs f_ref and I * attitude rate."""
    c = _load("improved-map0-calm")
    a, j = np.array([0.7, -0.4, 0.9]), np.array([3.0, 1.0, -2.0])
    f_ref, phi, theta = reference_thrust_attitude(a, c.assumptions)
    phi_rate, theta_rate = reference_attitude_rates(a, j, c.assumptions)
    state = np.array([0.0, 0.0, 1.0, 0.5, 0.0, 0.0, phi, theta])
    inputs = controller_inputs(c, state, state[:3], state[3:6], a, j)
    expected = [f_ref, c.assumptions.Ix * phi_rate, c.assumptions.Iy * theta_rate]
    np.testing.assert_allclose(inputs, expected, atol=1e-12)


def test_a_v_that_is_not_quadratic_is_never_verified():
    """V = V_paper - c e1^4 has the same first crossings along most rays, but {V <= eta} is
    unbounded (the quartic wins far out): ray sampling cannot see that, so verify refuses
    to vouch for any V that is not a homogeneous quadratic (or a max of them)."""
    certificate = _load("paper")
    (part,) = polynomial_parts(certificate.V)
    quartic = np.zeros((1, part.exponents.shape[1]), dtype=int)
    quartic[0, 0] = 4
    V = SparsePolynomial(np.vstack([part.exponents, quartic]), np.append(part.coefficients, -1e-6))
    report = verify_certificate(replace(certificate, V=V), SAMPLING_ONLY)
    assert not report.passed
    (shape,) = [c for c in report.checks if c.name.startswith("set shape")]
    assert not shape.passed
    assert all(c.passed for c in report.checks if c is not shape)  # only this check sees it
    assert verify_certificate(certificate, SAMPLING_ONLY).passed  # the quadratic V passes
